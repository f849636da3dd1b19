// The generated skyforge_msgs .msg files against idl/skyforge.idl, each read by an independent
// parser: the IDL by @foxglove/omgidl-parser, the .msg files by @foxglove/rosmsg (ROS 2
// grammar). Every struct has a .msg with the same fields in the same order, each of the ROS 2
// type that has the IDL type's CDR encoding, and the IDL's constants.
//   node ros2_msgs_check.mjs NODE_TOOLS_DIR IDL MSG_DIR
import fs from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";

const [toolsDir, idl, msgDir] = process.argv.slice(2);
const require = createRequire(path.join(toolsDir, "node_modules", "x.js"));
const { parseIDL } = require("@foxglove/omgidl-parser");
const { parse } = require("@foxglove/rosmsg");
const fail = (m) => {
  console.error(`ros2_msgs_check: ${m}`);
  process.exit(1);
};
// IDL type -> ROS 2 type with the same CDR encoding.
const ros = { bool: "bool", uint8: "uint8", int8: "int8", uint16: "uint16", int16: "int16", uint32: "uint32",
  int32: "int32", uint64: "uint64", int64: "int64", float32: "float32", float64: "float64", string: "string" };
const defs = parseIDL(fs.readFileSync(idl, "utf8"));
const structs = defs.filter((d) => d.aggregatedKind === "struct");
const constants = defs.filter((d) => d.aggregatedKind === "module").flatMap((m) => m.definitions.filter((d) => d.isConstant));
const msgs = fs.readdirSync(msgDir).filter((f) => f.endsWith(".msg"));
if (msgs.length !== structs.length) fail(`${msgs.length} .msg files for ${structs.length} IDL structs`);
let fields = 0;
for (const s of structs) {
  const name = s.name.split("::").pop();
  const file = path.join(msgDir, `${name}.msg`);
  if (!fs.existsSync(file)) fail(`no ${name}.msg`);
  const m = parse(fs.readFileSync(file, "utf8"), { ros2: true })[0].definitions;
  const mf = m.filter((d) => !d.isConstant);
  if (mf.length !== s.definitions.length) fail(`${name}: ${mf.length} fields in the .msg, ${s.definitions.length} in the IDL`);
  s.definitions.forEach((f, i) => {
    const want = ros[f.type] ?? fail(`${name}.${f.name}: IDL type ${f.type} has no ROS 2 type here`);
    const g = mf[i];
    if (g.name !== f.name || g.type !== want || Boolean(g.isArray) !== Boolean(f.isArray) || g.arrayLength !== f.arrayLength)
      fail(`${name} field ${i}: .msg ${g.type}${g.isArray ? "[]" : ""} ${g.name}, IDL ${f.type}${f.isArray ? "[]" : ""} ${f.name}`);
    fields++;
  });
  for (const c of constants) {
    const mc = m.find((d) => d.isConstant && d.name === c.name);
    if (!mc || String(mc.value) !== String(c.value)) fail(`${name}: constant ${c.name} missing or not ${c.value}`);
  }
}
console.log(JSON.stringify({ messages: structs.length, fields, constants: constants.map((c) => `${c.name}=${c.value}`) }));
