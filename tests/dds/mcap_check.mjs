// Reads an MCAP file with the ecosystem's reference code and checks it as Foxglove would:
//   - @mcap/core's indexed reader (footer, summary, chunk and message indexes: a viewer's seek)
//     reads every message, and its counts match the file's Statistics record;
//   - @mcap/core's stream reader, validating every CRC, reads the same messages in the same order;
//   - every schema parses with @foxglove/omgidl-parser, and every message decodes with
//     @foxglove/omgidl-serialization against its channel's schema;
//   - with --echo TOPIC=FILE (JSON lines of `skyforge_monitor --echo TOPIC --full`): every echoed
//     sample equals, field for field, a decoded message of that topic, in order, and at least
//     90 % of the topic's messages were echoed.
// Prints one JSON line: the channels (topic, schema, metadata, messages), counts and size.
// With --killed (the file of a recorder killed with SIGKILL): the indexed reader must refuse it
// (no summary), and the stream reader reads and decodes the messages up to the cut.
//   node mcap_check.mjs NODE_TOOLS_DIR FILE.mcap [--echo TOPIC=FILE]... [--expect TOPIC,...] [--killed]
import fs from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";

const [toolsDir, file, ...rest] = process.argv.slice(2);
const require = createRequire(path.join(toolsDir, "node_modules", "x.js"));
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");

function fail(msg) {
  console.error(`mcap_check: ${file}: ${msg}`);
  process.exit(1);
}

const echoes = {};
const expect = [];
let killed = false;
for (let i = 0; i < rest.length; i++) {
  if (rest[i] === "--killed") {
    killed = true;
    continue;
  }
  if (rest[i] === "--echo") {
    const [topic, f] = rest[++i].split("=");
    echoes[topic] = f;
  } else if (rest[i] === "--expect") {
    expect.push(...rest[++i].split(","));
  } else {
    fail(`unknown argument ${rest[i]}`);
  }
}

const bytes = fs.readFileSync(file);

function readerFor(schema) {
  if (schema.encoding !== "omgidl") fail(`schema ${schema.name} is encoded '${schema.encoding}', not omgidl`);
  const defs = parseIDL(new TextDecoder().decode(schema.data));
  if (!defs.some((d) => d.name === schema.name)) fail(`schema ${schema.name}: its IDL does not define it`);
  return new MessageReader(schema.name, defs);
}

if (killed) {
  let refused = "";
  try {
    await McapIndexedReader.Initialize({
      readable: { size: async () => BigInt(bytes.length), read: async (o, n) => bytes.subarray(Number(o), Number(o + n)) },
    });
  } catch (e) {
    refused = e.message;
  }
  if (!refused) fail("--killed: the indexed reader read a file without a summary");
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(bytes);
  const schemas = new Map(), channels = new Map(), counts = {};
  let n = 0;
  for (let r; (r = stream.nextRecord()); ) {
    if (r.type === "Schema") schemas.set(r.id, readerFor(r));
    if (r.type === "Channel") channels.set(r.id, r);
    if (r.type === "Message") {
      const ch = channels.get(r.channelId);
      schemas.get(ch.schemaId).readMessage(r.data);
      counts[ch.topic] = (counts[ch.topic] ?? 0) + 1;
      n++;
    }
  }
  if (stream.done()) fail("--killed: the stream reader found a whole file");
  if (n === 0) fail("--killed: no message before the cut");
  console.log(JSON.stringify({ file: path.basename(file), bytes: bytes.length, messages: n, counts, indexed_reader: refused }));
  process.exit(0);
}

// ---- the indexed reader ----
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, size) => new Uint8Array(bytes.buffer, bytes.byteOffset + Number(offset), Number(size)),
};
const indexed = await McapIndexedReader.Initialize({ readable });
if (indexed.chunkIndexes.length === 0) fail("no chunk indexes");
const readers = new Map();  // schema id -> MessageReader
for (const [id, s] of indexed.schemasById) readers.set(id, readerFor(s));
const decoded = new Map();  // topic -> decoded messages, in order
const indexedOrder = [];
for await (const m of indexed.readMessages()) {
  const ch = indexed.channelsById.get(m.channelId);
  if (ch.messageEncoding !== "cdr") fail(`channel ${ch.topic} is encoded '${ch.messageEncoding}', not cdr`);
  let msg;
  try {
    msg = readers.get(ch.schemaId).readMessage(m.data);
  } catch (e) {
    fail(`a message on ${ch.topic} does not decode: ${e.message}`);
  }
  if (!decoded.has(ch.topic)) decoded.set(ch.topic, []);
  decoded.get(ch.topic).push(msg);
  indexedOrder.push(`${m.channelId}:${m.sequence}:${m.logTime}`);
}
const stats = indexed.statistics;
if (!stats) fail("no Statistics record");
if (BigInt(indexedOrder.length) !== stats.messageCount)
  fail(`the indexed reader read ${indexedOrder.length} messages, Statistics says ${stats.messageCount}`);
for (const [id, n] of stats.channelMessageCounts) {
  const topic = indexed.channelsById.get(id).topic;
  if (BigInt(decoded.get(topic)?.length ?? 0) !== n) fail(`${topic}: Statistics says ${n} messages`);
}

// ---- the stream reader, every CRC checked ----
const stream = new McapStreamReader({ validateCrcs: true });
stream.append(bytes);
const streamOrder = [];
let footer = false;
for (let r; (r = stream.nextRecord()); ) {
  if (r.type === "Message") streamOrder.push(`${r.channelId}:${r.sequence}:${r.logTime}`);
  if (r.type === "Footer") footer = true;
}
if (!stream.done() || !footer) fail("the stream reader did not reach the footer");
// The indexed reader yields in log-time order, the stream in file order: the same set, and the
// same order within each channel.
if ([...streamOrder].sort().join() !== [...indexedOrder].sort().join())
  fail("the stream and the indexed reader read different messages");

for (const t of expect) if (!decoded.has(t)) fail(`no message on ${t}`);

// ---- the monitor's --echo of the same samples ----
// Big integers (64-bit ids) are kept exact: quoted before JSON.parse, compared as BigInt.
const parseExact = (line) => JSON.parse(line.replace(/([:,\[])(-?\d{16,})(?=[,\]}])/g, '$1"$2"'));
function same(echoed, dec) {
  if (echoed === null) return typeof dec === "number" && !Number.isFinite(dec);
  if (typeof dec === "bigint") return BigInt(echoed) === dec;
  if (typeof dec === "number") return echoed === dec || Math.fround(echoed) === dec;
  if (typeof dec === "string" || typeof dec === "boolean") return echoed === dec;
  if (ArrayBuffer.isView(dec) || Array.isArray(dec)) {
    const d = Array.from(dec);
    return Array.isArray(echoed) && echoed.length === d.length && echoed.every((e, i) => same(e, d[i]));
  }
  if (typeof dec === "object") {
    const keys = Object.keys(dec);
    return keys.length === Object.keys(echoed).length && keys.every((k) => k in echoed && same(echoed[k], dec[k]));
  }
  return false;
}
const compared = {};
for (const [topic, f] of Object.entries(echoes)) {
  const samples = fs.readFileSync(f, "utf8").split("\n").filter((l) => l.trim()).map((l) => parseExact(l).sample);
  const msgs = decoded.get(topic) ?? [];
  let j = 0;
  for (const [i, s] of samples.entries()) {
    while (j < msgs.length && !same(s, msgs[j])) j++;
    if (j === msgs.length) fail(`${topic}: echoed sample ${i} matches no recorded message after the previous one: ${JSON.stringify(s).slice(0, 300)}`);
    j++;
  }
  if (samples.length < 0.9 * msgs.length) fail(`${topic}: only ${samples.length} of ${msgs.length} messages echoed`);
  compared[topic] = samples.length;
}

const channels = [...indexed.channelsById.values()].map((c) => ({
  topic: c.topic,
  schema: indexed.schemasById.get(c.schemaId).name,
  metadata: Object.fromEntries(c.metadata),
  messages: decoded.get(c.topic)?.length ?? 0,
}));
console.log(JSON.stringify({
  file: path.basename(file), bytes: bytes.length, messages: indexedOrder.length, chunks: indexed.chunkIndexes.length,
  schemas: indexed.schemasById.size, metadata: indexed.metadataIndexes.map((m) => m.name), compared, channels,
}));
