// An independent reader of vemx's recordings, as Foxglove Studio reads them: @mcap/core's indexed reader
// (with @mcap/support's zstd and lz4) finds the messages through the file's summary and indexes, and
// @foxglove/rosmsg parses each channel's ros2msg schema, which @foxglove/rosmsg2-serialization's
// MessageReader decodes every message's CDR against.
//
//   node recording_peer.mjs MCAP_PEER_DIR CDR_PEER_DIR FILE
//
// The two directories hold node_modules with the pinned packages (tests/mcap/mcap_peer_setup.sh and
// tests/ros2_backend/cdr_peer_setup.sh install them). Prints one JSON object:
//   {"profile", "chunks", "channels": {topic: {"schema", "schema_encoding", "message_encoding"}},
//    "counts": {topic: n}, "in_order": bool (log times never decrease), "whole": bool (every message's
//    bytes were exactly the message: the decoder read all of them), "errors": [...],
//    "log_times_s": {topic: [first, last]}, "ssim": [...], "odom_first": {x, y, yaw}, "scan_ranges": n,
//    "image": {width, height, encoding, step, bytes}, "rooms": [...JSON lines...], "map": {width, height,
//    resolution, cells}, "frontier_markers": n of the last array, "tf_static": [child frame ids]}
import { createRequire } from "node:module";
import fs from "node:fs/promises";
import path from "node:path";

if (process.argv.length !== 5) {
  process.stderr.write("usage: node recording_peer.mjs MCAP_PEER_DIR CDR_PEER_DIR FILE\n");
  process.exit(2);
}
const fromMcap = createRequire(path.join(path.resolve(process.argv[2]), "package.json"));
const fromCdr = createRequire(path.join(path.resolve(process.argv[3]), "package.json"));
const { McapIndexedReader } = fromMcap("@mcap/core");
const { FileHandleReadable } = fromMcap("@mcap/nodejs");
const { loadDecompressHandlers } = fromMcap("@mcap/support");
const { MessageReader } = fromCdr("@foxglove/rosmsg2-serialization");
const { parse } = fromCdr("@foxglove/rosmsg");

const handle = await fs.open(process.argv[4], "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers: await loadDecompressHandlers(),
});

const decoders = new Map();
for (const [id, schema] of reader.schemasById) {
  if (schema.encoding !== "ros2msg") continue;
  decoders.set(id, new MessageReader(parse(new TextDecoder().decode(schema.data), { ros2: true })));
}
const out = {
  profile: reader.header.profile,
  chunks: reader.chunkIndexes.length,
  channels: {},
  counts: {},
  in_order: true,
  whole: true,
  errors: [],
  log_times_s: {},
  ssim: [],
  rooms: [],
  tf_static: [],
};
for (const [, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  out.channels[channel.topic] = { schema: schema?.name ?? "", schema_encoding: schema?.encoding ?? "", message_encoding: channel.messageEncoding };
}
const seconds = (ns) => Number(ns / 1000n) / 1e6;
let last = 0n;
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  const topic = channel.topic;
  out.counts[topic] = (out.counts[topic] ?? 0) + 1;
  if (message.logTime < last) out.in_order = false;
  last = message.logTime;
  const times = (out.log_times_s[topic] ??= [seconds(message.logTime), 0]);
  times[1] = seconds(message.logTime);
  const decoder = decoders.get(channel.schemaId);
  let value;
  try {
    value = decoder.readMessage(message.data);
  } catch (e) {
    out.errors.push(`${topic} #${out.counts[topic]}: ${e.message}`);
    continue;
  }
  if (decoder.lastReadByteLength() !== message.data.byteLength) out.whole = false;
  if (topic === "/vemx/ssim") out.ssim.push(value.data);
  if (topic === "/odom" && out.odom_first === undefined) {
    const q = value.pose.pose.orientation;
    out.odom_first = { x: value.pose.pose.position.x, y: value.pose.pose.position.y, yaw: 2 * Math.atan2(q.z, q.w), frame: value.header.frame_id, child: value.child_frame_id };
  }
  if (topic === "/scan") out.scan_ranges = value.ranges.length;
  if (topic === "/camera/image_raw")
    out.image = { width: value.width, height: value.height, encoding: value.encoding, step: value.step, bytes: value.data.length };
  if (topic === "/vemx/rooms") out.rooms.push(JSON.parse(value.data));
  if (topic === "/map") out.map = { width: value.info.width, height: value.info.height, resolution: value.info.resolution, cells: value.data.length };
  if (topic === "/vemx/frontiers") out.frontier_markers = value.markers.length;
  if (topic === "/tf_static") out.tf_static = value.transforms.map((t) => `${t.header.frame_id}->${t.child_frame_id}`);
}
await handle.close();
process.stdout.write(JSON.stringify(out) + "\n");
