// The independent CDR serializer vemx's bytes are checked against: @foxglove/rosmsg2-serialization's
// MessageWriter and MessageReader with the ROS 2 Humble definitions of @foxglove/rosmsg-msgs-common.
//
//   node cdr_peer.mjs PEER_DIR < requests > answers
//
// PEER_DIR holds node_modules with the pinned packages (cdr_peer_setup.sh installs them). Each line of stdin
// is one JSON request and gets one line of JSON back:
//   {"type": "sensor_msgs/LaserScan", "value": {...}}      -> {"hex": "00010000..."}  (the peer's bytes)
//   {"type": "sensor_msgs/LaserScan", "hex": "00010000..."} -> {"value": {...}, "read_bytes": n}  (the peer's
//       reading, and how many bytes it took, header included)
//   {"distro_diff": ["visualization_msgs/Marker", ...]}     -> {"differ": [...]}      (types whose fields, with
//       those of every type inside them, are not the same in Humble and Jazzy; constants aside)
// Beside Humble's messages it knows the action types of cdr_peer/humble_actions.msgs. A service's request
// or response (SERVICE_TYPES) is on the wire after rmw_cyclonedds_cpp's request header, a uint64 guid and
// an int64 seq in the same CDR stream: its value carries them as "rmw_header": {"guid": "N", "seq": "N"}
// (decimal strings: JSON numbers cannot hold 64 bits), written before the body and read back from there.
//   anything refused                                        -> {"error": "why"}
// Floats JSON cannot carry are strings both ways: "NaN", "Infinity", "-Infinity". A value must give every
// field of its type and no other (MessageWriter would quietly write a default for a missing or misspelt one).
// Uint8 and int8 arrays are JSON arrays of numbers.

import fs from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";
import readline from "node:readline";
import { fileURLToPath } from "node:url";

if (process.argv.length !== 3) {
  process.stderr.write("usage: node cdr_peer.mjs PEER_DIR\n");
  process.exit(2);
}
const require = createRequire(path.join(path.resolve(process.argv[2]), "package.json"));
const { MessageWriter, MessageReader } = require("@foxglove/rosmsg2-serialization");
const { ros2humble, ros2jazzy } = require("@foxglove/rosmsg-msgs-common");
const { parse } = require("@foxglove/rosmsg");

/// Humble's messages and the action types: each "MSG: pkg/Name" section of humble_actions.msgs parsed as ROS 2
/// text (its types resolved by name against the rest).
function withActions() {
  const file = path.join(path.dirname(fileURLToPath(import.meta.url)), "cdr_peer", "humble_actions.msgs");
  const defs = { ...ros2humble };
  for (const section of fs.readFileSync(file, "utf8").split(/^=+$/m).slice(1)) {
    const match = /^\s*MSG: (\S+)\n([\s\S]*)$/.exec(section);
    if (match === null) throw new Error(`humble_actions.msgs: a section without "MSG: name": ${section.slice(0, 40)}`);
    const [parsed] = parse(match[2], { ros2: true, skipTypeFixup: true });
    defs[match[1]] = { name: match[1], definitions: parsed.definitions };
  }
  return defs;
}
const humble = withActions();
const SERVICE_TYPES = new Set([
  "nav2_msgs/NavigateToPose_SendGoal_Request",
  "nav2_msgs/NavigateToPose_SendGoal_Response",
  "nav2_msgs/NavigateToPose_GetResult_Request",
  "nav2_msgs/NavigateToPose_GetResult_Response",
  "action_msgs/CancelGoal_Request",
  "action_msgs/CancelGoal_Response",
]);

const FLOATS = new Set(["float32", "float64"]);
const INTEGERS = new Set(["bool", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"]);

function fieldsOf(defs, type) {
  const def = defs[type];
  if (def === undefined) throw new Error(`unknown type ${type}`);
  return def.definitions.filter((f) => f.isConstant !== true);
}

/// The definitions MessageWriter and MessageReader want: the root type's first, then every type inside it.
function definitionsFor(defs, root) {
  const seen = new Set([root]);
  const order = [root];
  for (let i = 0; i < order.length; ++i)
    for (const f of fieldsOf(defs, order[i]))
      if (f.isComplex === true && !seen.has(f.type)) {
        seen.add(f.type);
        order.push(f.type);
      }
  return order.map((t) => defs[t]);
}

function floatFromJson(v, where) {
  if (typeof v === "number") return v;
  if (v === "NaN") return NaN;
  if (v === "Infinity") return Infinity;
  if (v === "-Infinity") return -Infinity;
  throw new Error(`${where}: ${JSON.stringify(v)} is not a float`);
}

function floatToJson(v) {
  if (Number.isNaN(v)) return "NaN";
  if (v === Infinity) return "Infinity";
  if (v === -Infinity) return "-Infinity";
  return v;
}

function primitiveFromJson(type, v, where) {
  if (FLOATS.has(type)) return floatFromJson(v, where);
  if (type === "bool") {
    if (typeof v !== "boolean") throw new Error(`${where}: ${JSON.stringify(v)} is not a bool`);
    return v;
  }
  if (INTEGERS.has(type)) {
    if (!Number.isInteger(v)) throw new Error(`${where}: ${JSON.stringify(v)} is not an integer`);
    return type === "int64" || type === "uint64" ? BigInt(v) : v;
  }
  if (type === "string") {
    if (typeof v !== "string") throw new Error(`${where}: ${JSON.stringify(v)} is not a string`);
    return v;
  }
  if (type === "time" || type === "duration") {
    checkKeys(v, ["sec", "nanosec"], where);
    return { sec: primitiveFromJson("int32", v.sec, `${where}.sec`), nanosec: primitiveFromJson("uint32", v.nanosec, `${where}.nanosec`) };
  }
  throw new Error(`${where}: type ${type} is not supported`);
}

function checkKeys(v, names, where) {
  if (v === null || typeof v !== "object" || Array.isArray(v)) throw new Error(`${where}: not an object`);
  for (const n of names) if (!(n in v)) throw new Error(`${where}.${n}: missing`);
  for (const k of Object.keys(v)) if (!names.includes(k)) throw new Error(`${where}.${k}: no such field`);
}

/// A message for MessageWriter from its JSON, every field checked against the definition.
function fromJson(type, v, where) {
  const fields = fieldsOf(humble, type);
  checkKeys(
    v,
    fields.map((f) => f.name),
    where,
  );
  const out = {};
  for (const f of fields) {
    const at = `${where}.${f.name}`;
    const one = (x, i) => (f.isComplex === true ? fromJson(f.type, x, `${at}[${i}]`) : primitiveFromJson(f.type, x, `${at}[${i}]`));
    if (f.isArray === true) {
      if (!Array.isArray(v[f.name])) throw new Error(`${at}: not an array`);
      if (f.arrayLength !== undefined && v[f.name].length !== f.arrayLength) throw new Error(`${at}: ${v[f.name].length} elements, not ${f.arrayLength}`);
      out[f.name] = v[f.name].map(one);
    } else {
      out[f.name] = f.isComplex === true ? fromJson(f.type, v[f.name], at) : primitiveFromJson(f.type, v[f.name], at);
    }
  }
  return out;
}

/// JSON of a message MessageReader read (typed arrays as arrays, non-finite floats as strings).
function toJson(type, v) {
  const out = {};
  for (const f of fieldsOf(humble, type)) {
    const one = (x) => {
      if (f.isComplex === true) return toJson(f.type, x);
      if (FLOATS.has(f.type)) return floatToJson(x);
      if (typeof x === "bigint") return Number(x);
      if (f.type === "bool") return Boolean(x);
      if (f.type === "time" || f.type === "duration") return { sec: x.sec, nanosec: x.nanosec };
      return x;
    };
    out[f.name] = f.isArray === true ? Array.from(v[f.name], one) : one(v[f.name]);
  }
  return out;
}

function sameFields(type) {
  const a = definitionsFor(ros2humble, type).map((d) => [d.name, d.definitions.filter((f) => f.isConstant !== true)]);
  const b = definitionsFor(ros2jazzy, type).map((d) => [d.name, d.definitions.filter((f) => f.isConstant !== true)]);
  return JSON.stringify(a) === JSON.stringify(b);
}

const writers = new Map();
const readers = new Map();
function writerOf(type) {
  if (!writers.has(type)) writers.set(type, new MessageWriter(definitionsFor(humble, type)));
  return writers.get(type);
}
function readerOf(type) {
  if (!readers.has(type)) readers.set(type, new MessageReader(definitionsFor(humble, type)));
  return readers.get(type);
}

/// The 16 bytes of rmw_cyclonedds_cpp's request header, little-endian as the encapsulation says.
function headerBytes(header, where) {
  checkKeys(header, ["guid", "seq"], where);
  for (const k of ["guid", "seq"]) if (typeof header[k] !== "string") throw new Error(`${where}.${k}: not a decimal string`);
  const b = Buffer.alloc(16);
  b.writeBigUInt64LE(BigInt(header.guid), 0);
  b.writeBigInt64LE(BigInt(header.seq), 8);
  return b;
}

function write(type, value) {
  if (!SERVICE_TYPES.has(type)) return Buffer.from(writerOf(type).writeMessage(fromJson(type, value, type)));
  const { rmw_header, ...body } = value;
  if (rmw_header === undefined) throw new Error(`${type}.rmw_header: missing`);
  const bytes = Buffer.from(writerOf(type).writeMessage(fromJson(type, body, type)));
  // The header follows the encapsulation; the body after it keeps its alignment (16 is a multiple of 8).
  return Buffer.concat([bytes.subarray(0, 4), headerBytes(rmw_header, `${type}.rmw_header`), bytes.subarray(4)]);
}

function read(type, bytes) {
  const reader = readerOf(type);
  if (!SERVICE_TYPES.has(type)) {
    const value = reader.readMessage(bytes);
    return { value: toJson(type, value), read_bytes: reader.lastReadByteLength() };
  }
  if (bytes.length < 20) throw new Error(`${bytes.length} bytes: no room for the request header`);
  if (bytes[1] !== 1) throw new Error("not little-endian CDR");
  const header = { guid: bytes.readBigUInt64LE(4).toString(), seq: bytes.readBigInt64LE(12).toString() };
  const value = toJson(type, reader.readMessage(Buffer.concat([bytes.subarray(0, 4), bytes.subarray(20)])));
  return { value: { rmw_header: header, ...value }, read_bytes: reader.lastReadByteLength() + 16 };
}

function answer(request) {
  if (Array.isArray(request.distro_diff)) return { differ: request.distro_diff.filter((t) => !sameFields(t)) };
  const type = request.type;
  if (typeof type !== "string") throw new Error("a request names its type");
  if ("value" in request) return { hex: write(type, request.value).toString("hex") };
  if (typeof request.hex === "string") return read(type, Buffer.from(request.hex, "hex"));
  throw new Error("a request has a value or hex");
}

const lines = readline.createInterface({ input: process.stdin, crlfDelay: Infinity });
for await (const line of lines) {
  if (line.trim() === "") continue;
  let out;
  try {
    out = answer(JSON.parse(line));
  } catch (e) {
    out = { error: String(e && e.message ? e.message : e) };
  }
  process.stdout.write(JSON.stringify(out) + "\n");
}
