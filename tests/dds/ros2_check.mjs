// A ROS 2 subscriber against a live --ros2 run: @foxglove/ros2's RosNode (a ROS 2 participant
// written in TypeScript on @foxglove/rtps; not `ros2 topic echo`, which no Debian 12 package
// provides) joins the domain, subscribes to ROS 2 topics with the types of the generated
// skyforge_msgs package (the .msg files parsed with @foxglove/rosmsg, the messages decoded with
// @foxglove/rosmsg2-serialization: ROS 2's CDR), and checks each decoded message's fields.
// Prints one JSON line: per topic, the messages and a decoded sample.
//   node ros2_check.mjs NODE_TOOLS_DIR DOMAIN MSG_DIR TOPIC=Type,... [--seconds S]
import fs from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";

const [toolsDir, domain, msgDir, topicsArg, ...rest] = process.argv.slice(2);
const require = createRequire(path.join(toolsDir, "node_modules", "x.js"));
const { RosNode } = require("@foxglove/ros2");
const { getNetworkInterfaces, UdpSocketNode } = require("@foxglove/ros2/nodejs");
const { parse } = require("@foxglove/rosmsg");

let seconds = 30;
for (let i = 0; i < rest.length; i++) if (rest[i] === "--seconds") seconds = Number(rest[++i]);
function fail(msg) {
  console.error(`ros2_check: ${msg}`);
  process.exit(1);
}
const json = (v) => JSON.stringify(v, (k, x) => (typeof x === "bigint" ? x.toString() : x));
setTimeout(() => fail(`no message on every topic within ${seconds} s: ${json(summary())}`), seconds * 1000).unref();

const topics = topicsArg.split(",").map((s) => s.split("="));
const node = new RosNode({
  name: "skyforge_ros2_check",
  domainId: Number(domain),
  udpSocketCreate: UdpSocketNode.Create,
  // Loopback only, where the run's participants are (the skyforge_local profile).
  getNetworkInterfaces: () => getNetworkInterfaces().filter((i) => i.family === "IPv4" && i.address === "127.0.0.1"),
});
await node.start();
const got = {};
const summary = () => Object.fromEntries(topics.map(([t]) => [t, got[t] ?? { messages: 0 }]));
for (const [topic, type] of topics) {
  const text = fs.readFileSync(path.join(msgDir, `${type}.msg`), "utf8");
  const msgDefinition = parse(text, { ros2: true });
  const fields = msgDefinition[0].definitions.filter((d) => !d.isConstant).map((d) => d.name);
  const sub = node.subscribe({ topic, dataType: `skyforge_msgs/msg/${type}`, msgDefinition });
  sub.on("message", (_t, msg) => {
    const missing = fields.filter((f) => !(f in msg));
    if (missing.length) fail(`${topic}: decoded message lacks ${missing.join(", ")}`);
    if (msg.schema_version !== Number(/TYPES_VERSION=(\d+)/.exec(text)[1]))
      fail(`${topic}: schema_version ${msg.schema_version} is not the .msg's TYPES_VERSION: the bytes do not decode`);
    const g = (got[topic] ??= { messages: 0 });
    g.messages++;
    g.sample = Object.fromEntries(Object.entries(msg).filter(([, v]) => typeof v !== "object").slice(0, 8));
    if (topics.every(([t]) => (got[t]?.messages ?? 0) >= 2)) {
      const published = node.getPublishedTopics().filter(([t]) => t.startsWith("/skyforge")).length;
      console.log(json({ node: node.name, published, topics: summary() }));
      node.shutdown().finally(() => process.exit(0));
    }
  });
}
