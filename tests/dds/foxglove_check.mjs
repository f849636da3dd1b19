// A Foxglove client against a live run's monitor (--foxglove), written on the protocol's own
// reference client, @foxglove/ws-protocol's FoxgloveClient (over npm's ws):
//   - connects with subprotocol foxglove.websocket.v1, gets serverInfo and the advertised
//     channels, subscribes to every channel, and decodes what arrives: cdr with
//     @foxglove/omgidl-serialization against the advertised omgidl schema, json by JSON.parse;
//   - the channels named by --expect must each deliver a message within --seconds, and the 3-D
//     channel (foxglove.SceneUpdate) an entity with lines in frame "world";
//   - disconnects, connects again (foxglove.sdk.v1 offered first), unsubscribes and
//     resubscribes one channel and gets a message on it; a client offering no Foxglove
//     subprotocol is refused (HTTP 400).
// Prints one JSON line: serverInfo, the channel list with what each delivered.
//   node foxglove_check.mjs NODE_TOOLS_DIR ws://HOST:PORT --expect a,b,... [--seconds S]
import { createRequire } from "node:module";
import path from "node:path";

const [toolsDir, url, ...rest] = process.argv.slice(2);
const require = createRequire(path.join(toolsDir, "node_modules", "x.js"));
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { WebSocket } = require("ws");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");

let expect = [];
let seconds = 30;
for (let i = 0; i < rest.length; i++) {
  if (rest[i] === "--expect") expect = rest[++i].split(",");
  else if (rest[i] === "--seconds") seconds = Number(rest[++i]);
  else fail(`unknown argument ${rest[i]}`);
}
function fail(msg) {
  console.error(`foxglove_check: ${url}: ${msg}`);
  process.exit(1);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
setTimeout(() => fail(`did not finish within ${seconds + 30} s`), (seconds + 30) * 1000).unref();

function connect(protocols) {
  const client = new FoxgloveClient({ ws: new WebSocket(url, protocols) });
  const state = { client, serverInfo: null, channels: new Map(), errors: [], closed: false };
  client.on("serverInfo", (info) => (state.serverInfo = info));
  client.on("advertise", (chs) => chs.forEach((c) => state.channels.set(c.id, c)));
  client.on("error", (e) => state.errors.push(String(e?.message ?? e)));
  client.on("close", () => (state.closed = true));
  return state;
}
async function until(pred, ms, what) {
  for (const t0 = Date.now(); !pred(); ) {
    if (Date.now() - t0 > ms) fail(`timed out waiting for ${what}`);
    await sleep(20);
  }
}

// ---- the first client: every channel ----
const a = connect([FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
await until(() => a.serverInfo && a.channels.size > 0, 10000, "serverInfo and advertise");
const decoders = new Map();
for (const c of a.channels.values()) {
  if (c.encoding === "cdr") {
    if (c.schemaEncoding !== "omgidl") fail(`${c.topic}: cdr with schema encoding ${c.schemaEncoding}`);
    decoders.set(c.id, new MessageReader(c.schemaName, parseIDL(c.schema)));
  } else if (c.encoding === "json") {
    if (c.schemaEncoding !== "jsonschema") fail(`${c.topic}: json with schema encoding ${c.schemaEncoding}`);
    JSON.parse(c.schema);  // the schema itself is JSON
    decoders.set(c.id, { readMessage: (d) => JSON.parse(new TextDecoder().decode(d)) });
  } else {
    fail(`${c.topic}: unexpected encoding ${c.encoding}`);
  }
}
for (const t of expect) if (![...a.channels.values()].some((c) => c.topic === t)) fail(`no channel ${t} advertised`);
const received = new Map();  // channel id -> {n, last}
const subToChannel = new Map();
a.client.on("message", ({ subscriptionId, data }) => {
  const ch = subToChannel.get(subscriptionId);
  if (ch === undefined) fail(`a message on unknown subscription ${subscriptionId}`);
  let msg;
  try {
    msg = decoders.get(ch).readMessage(data);
  } catch (e) {
    fail(`a message on ${a.channels.get(ch).topic} does not decode: ${e.message}`);
  }
  const r = received.get(ch) ?? { n: 0, last: null };
  r.n++;
  r.last = msg;
  received.set(ch, r);
});
for (const c of a.channels.values()) subToChannel.set(a.client.subscribe(c.id), c.id);
const got = (topic) => [...received.entries()].some(([id, r]) => a.channels.get(id).topic === topic && r.n > 0);
await until(() => expect.every(got), seconds * 1000, `messages on ${expect.filter((t) => !got(t)).join(", ")}`);
const sceneCh = [...a.channels.values()].find((c) => c.schemaName === "foxglove.SceneUpdate");
const scene = sceneCh && received.get(sceneCh.id)?.last;
if (scene) {
  const e = scene.entities?.[0];
  if (!e || e.frame_id !== "world" || !(e.lines?.length > 0) || !(e.lines[0].points?.length > 1))
    fail(`the SceneUpdate has no entity with lines in frame world: ${JSON.stringify(scene).slice(0, 300)}`);
}
a.client.close();
await until(() => a.closed, 5000, "the first client to close");

// ---- a second client: foxglove.sdk.v1 offered first; unsubscribe and subscribe again ----
const b = connect(["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
await until(() => b.serverInfo && b.channels.size > 0, 10000, "the second client's serverInfo");
const again = [...b.channels.values()].find((c) => c.topic === (expect[0] ?? "skyforge/learner_stats"));
let n = 0;
b.client.on("message", () => n++);
const sub = b.client.subscribe(again.id);
b.client.unsubscribe(sub);
await sleep(300);
n = 0;
b.client.subscribe(again.id);
await until(() => n > 0, seconds * 1000, `a message on ${again.topic} after reconnecting`);
const protocol = b.client && b.serverInfo ? "ok" : "";
b.client.close();

// ---- a client without a Foxglove subprotocol is refused ----
const refused = await new Promise((resolve) => {
  const ws = new WebSocket(url, ["not.foxglove"]);
  ws.on("unexpected-response", (_req, res) => resolve(res.statusCode));
  ws.on("open", () => resolve("opened"));
  ws.on("error", () => resolve("error"));
});
if (refused !== 400) fail(`a client without the subprotocol got ${refused}, not HTTP 400`);

console.log(JSON.stringify({
  serverInfo: a.serverInfo,
  reconnect: protocol,
  refused_without_subprotocol: refused,
  channels: [...a.channels.values()].map((c) => ({
    id: c.id, topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, received: received.get(c.id)?.n ?? 0,
  })),
}));
process.exit(0);
