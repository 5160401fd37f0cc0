// The independent MCAP reader and writer vemx's mcap library is checked against: Foxglove's TypeScript
// implementation (@mcap/core's McapIndexedReader, McapStreamReader and McapWriter, @mcap/nodejs's file
// handles, @mcap/support's zstd/lz4/bz2 decompression, @foxglove/wasm-zstd's compression for writing).
//
//   node mcap_peer.mjs PEER_DIR FILE            the file read through its index (McapIndexedReader)
//   node mcap_peer.mjs PEER_DIR FILE --stream   the file read linearly (McapStreamReader, which checks chunk CRCs)
//   node mcap_peer.mjs PEER_DIR --write OUT [--compression zstd|none|unchunked]
//                                               writes a file with McapWriter and describes what it wrote
//
// PEER_DIR holds node_modules with the pinned packages (mcap_peer_setup.sh installs them). Each prints one JSON
// object. Integers that may pass 2^53 (times, counts of the Statistics record) are decimal strings; data are
// hex. "messages_sha256" is the SHA-256 of every message's data concatenated in log-time order (the indexed
// reader's order; the stream reader's messages sorted by log time, channel, sequence, which the tests keep
// unambiguous). A failure prints {"error": "..."} and exits 1.

import { createHash } from "node:crypto";
import { open, readFile } from "node:fs/promises";
import { createRequire } from "node:module";
import path from "node:path";
import zlib from "node:zlib";

const usage = "usage: node mcap_peer.mjs PEER_DIR FILE [--stream] | node mcap_peer.mjs PEER_DIR --write OUT [--compression zstd|none|unchunked]\n";
if (process.argv.length < 4) {
  process.stderr.write(usage);
  process.exit(2);
}
const require = createRequire(path.join(path.resolve(process.argv[2]), "package.json"));
const { McapIndexedReader, McapStreamReader, McapWriter } = require("@mcap/core");
const { FileHandleReadable, FileHandleWritable } = require("@mcap/nodejs");
const { loadDecompressHandlers } = require("@mcap/support");

const hex = (bytes) => Buffer.from(bytes.buffer, bytes.byteOffset, bytes.byteLength).toString("hex");
const sortById = (map) => [...map.values()].sort((a, b) => a.id - b.id);
const mapObject = (map) => Object.fromEntries([...map.entries()].map(([k, v]) => [String(k), String(v)]));

function describeSchemas(schemas) {
  return schemas.map((s) => ({ id: s.id, name: s.name, encoding: s.encoding, data_hex: hex(s.data) }));
}
function describeChannels(channels) {
  return channels.map((c) => ({
    id: c.id,
    topic: c.topic,
    schema_id: c.schemaId,
    message_encoding: c.messageEncoding,
    metadata: mapObject(c.metadata),
  }));
}
function describeStatistics(s) {
  if (s === undefined) return null;
  return {
    message_count: String(s.messageCount),
    schema_count: s.schemaCount,
    channel_count: s.channelCount,
    attachment_count: s.attachmentCount,
    metadata_count: s.metadataCount,
    chunk_count: s.chunkCount,
    message_start_time: String(s.messageStartTime),
    message_end_time: String(s.messageEndTime),
    channel_message_counts: mapObject(s.channelMessageCounts),
  };
}

/// What a sequence of messages (in log-time order) says: counts per topic, order, hash, ends, sequences.
function describeMessages(messages, topicOf) {
  const counts = {};
  const sequences = {};
  const hash = createHash("sha256");
  let inOrder = true;
  for (let i = 0; i < messages.length; ++i) {
    const m = messages[i];
    const topic = topicOf(m.channelId);
    counts[topic] = (counts[topic] ?? 0) + 1;
    (sequences[topic] ??= []).push(m.sequence);
    hash.update(m.data);
    if (i > 0 && messages[i - 1].logTime > m.logTime) inOrder = false;
  }
  // Each channel's sequence numbers, sorted, are 0, 1, 2, ...
  const sequencesFromZero = Object.fromEntries(
    Object.entries(sequences).map(([t, s]) => [t, s.sort((a, b) => a - b).every((v, i) => v === i)]),
  );
  const first = messages[0];
  const last = messages[messages.length - 1];
  return {
    message_count: messages.length,
    counts,
    in_order: inOrder,
    sequences_from_zero: sequencesFromZero,
    messages_sha256: hash.digest("hex"),
    first_log_time: first === undefined ? null : String(first.logTime),
    last_log_time: last === undefined ? null : String(last.logTime),
    first_data_hex: first === undefined ? null : hex(first.data),
    last_data_hex: last === undefined ? null : hex(last.data),
  };
}

const byLogTime = (a, b) =>
  a.logTime < b.logTime ? -1 : a.logTime > b.logTime ? 1 : a.channelId - b.channelId || a.sequence - b.sequence;

async function readIndexed(file) {
  const handle = await open(file, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers: await loadDecompressHandlers(),
    });
    const messages = [];
    for await (const m of reader.readMessages({ validateCrcs: true })) messages.push(m);
    const metadata = {};
    for await (const m of reader.readMetadata()) metadata[m.name] = mapObject(m.metadata);
    // The Data End's CRC of every byte before it (McapIndexedReader does not check it): node's own zlib CRC-32.
    let dataSectionCrcOk = null;
    if (reader.dataSectionCrc !== undefined) {
      const bytes = await readFile(file);
      dataSectionCrcOk = zlib.crc32(bytes.subarray(0, Number(reader.dataEndOffset))) === reader.dataSectionCrc;
    }
    const topicOf = (id) => reader.channelsById.get(id)?.topic ?? `#${id}`;
    return {
      indexed: reader.chunkIndexes.length > 0,
      profile: reader.header.profile,
      library: reader.header.library,
      schemas: describeSchemas(sortById(reader.schemasById)),
      channels: describeChannels(sortById(reader.channelsById)),
      statistics: describeStatistics(reader.statistics),
      chunk_count: reader.chunkIndexes.length,
      chunk_compressions: [...new Set(reader.chunkIndexes.map((c) => c.compression))].sort(),
      metadata,
      data_section_crc_ok: dataSectionCrcOk,
      ...describeMessages(messages, topicOf),
    };
  } finally {
    await handle.close();
  }
}

async function readStream(file) {
  const reader = new McapStreamReader({ includeChunks: true, decompressHandlers: await loadDecompressHandlers(), validateCrcs: true });
  reader.append(await readFile(file));
  const schemas = new Map();
  const channels = new Map();
  const messages = [];
  const metadata = {};
  const compressions = new Set();
  let statistics;
  let header;
  let chunkCount = 0;
  for (let record; (record = reader.nextRecord()); ) {
    switch (record.type) {
      case "Header": header = record; break;
      case "Schema": schemas.set(record.id, record); break;
      case "Channel": channels.set(record.id, record); break;
      case "Message": messages.push(record); break;
      case "Chunk": ++chunkCount; compressions.add(record.compression); break;
      case "Metadata": metadata[record.name] = mapObject(record.metadata); break;
      case "Statistics": statistics = record; break;
      default: break;
    }
  }
  if (!reader.done()) throw new Error(`the stream reader did not reach a valid footer (${reader.bytesRemaining()} bytes left)`);
  messages.sort(byLogTime);
  return {
    profile: header?.profile,
    library: header?.library,
    schemas: describeSchemas(sortById(schemas)),
    channels: describeChannels(sortById(channels)),
    statistics: describeStatistics(statistics),
    chunk_count: chunkCount,
    chunk_compressions: [...compressions].sort(),
    metadata,
    ...describeMessages(messages, (id) => channels.get(id)?.topic ?? `#${id}`),
  };
}

/// A file as another recorder would write it: three channels (one without a schema), messages whose log times
/// are out of order between neighbours, small chunks, a metadata record and an attachment.
async function write(out, compression) {
  const zstd = require("@foxglove/wasm-zstd");
  await zstd.isLoaded;
  const handle = await open(out, "w");
  const writer = new McapWriter({
    writable: new FileHandleWritable(handle),
    useChunks: compression !== "unchunked",
    chunkSize: 4096,
    compressChunk: compression === "zstd" ? (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) }) : undefined,
  });
  await writer.start({ profile: "ros2", library: "mcap-peer (@mcap/core)" });
  const text = (s) => new TextEncoder().encode(s);
  const stringSchema = { name: "std_msgs/msg/String", encoding: "ros2msg", data: text("string data\n") };
  const scanSchema = { name: "sensor_msgs/msg/LaserScan", encoding: "ros2msg", data: text("std_msgs/Header header\nfloat32[] ranges\n") };
  const schemaIds = [await writer.registerSchema(stringSchema), await writer.registerSchema(scanSchema)];
  const channelInfo = [
    { schemaId: schemaIds[0], topic: "/chatter", messageEncoding: "cdr", metadata: new Map([["offered_qos_profiles", "- history: 3\n  depth: 0\n"]]) },
    { schemaId: schemaIds[1], topic: "/scan", messageEncoding: "cdr", metadata: new Map() },
    { schemaId: 0, topic: "/notes", messageEncoding: "json", metadata: new Map([["origin", "peer"]]) },
  ];
  const channelIds = [];
  for (const c of channelInfo) channelIds.push(await writer.registerChannel(c));

  const n = 1500;
  const base = 1700000000000000000n;
  const sequence = [0, 0, 0];
  const messages = [];
  for (let i = 0; i < n; ++i) {
    const c = i % 3;
    // 1 ms apart, each moved by -0.8 to +0.8 ms: neighbours swap, no two times are equal.
    const logTime = base + BigInt(i) * 1000000n + BigInt(((i * 37) % 5) - 2) * 400000n;
    const data = new Uint8Array(1 + ((i * 13) % 200)).map((_, k) => (i * 31 + k * 7) & 255);
    const m = { channelId: channelIds[c], sequence: sequence[c]++, logTime, publishTime: logTime - 1000n, data };
    messages.push(m);
    await writer.addMessage(m);
  }
  await writer.addMetadata({ name: "peer", metadata: new Map([["writer", "@mcap/core"], ["messages", String(n)]]) });
  await writer.addAttachment({ name: "notes.txt", logTime: base, createTime: base, mediaType: "text/plain", data: text("an attachment readers skip\n") });
  await writer.end();
  await handle.close();

  const schemas = schemaIds.map((id, k) => ({ id, ...[stringSchema, scanSchema][k] }));
  const channels = channelIds.map((id, k) => ({ id, ...channelInfo[k] }));
  messages.sort(byLogTime);
  return {
    profile: "ros2",
    schemas: describeSchemas(schemas),
    channels: describeChannels(channels),
    metadata: { peer: { writer: "@mcap/core", messages: String(n) } },
    ...describeMessages(messages, (id) => channels.find((c) => c.id === id).topic),
  };
}

try {
  const args = process.argv.slice(3);
  let answer;
  if (args[0] === "--write") {
    const compression = args[2] === "--compression" ? args[3] : "zstd";
    if (args[1] === undefined || !["zstd", "none", "unchunked"].includes(compression)) throw new Error(usage);
    answer = await write(args[1], compression);
  } else if (args[1] === "--stream") {
    answer = await readStream(args[0]);
  } else if (args.length === 1) {
    answer = await readIndexed(args[0]);
  } else {
    throw new Error(usage);
  }
  process.stdout.write(JSON.stringify(answer) + "\n");
} catch (e) {
  process.stdout.write(JSON.stringify({ error: String(e?.stack ?? e) }) + "\n");
  process.exit(1);
}
