// Runs an ONNX model with ONNX Runtime (npm package onnxruntime-node, CPU execution provider) on
// observations, for the export_onnx test.
// Usage: node onnx_ort.js ORT_DIR MODEL OBS_TXT OUT_TXT
//   ORT_DIR: the folder whose node_modules holds onnxruntime-node
//   (deploy/install_onnxruntime_node.sh); OBS_TXT: one observation per line; OUT_TXT: one action
//   per line, each value printed exactly (a float32 widened to a JS number round-trips).
// Prints one line naming the runtime and the model's input and output. Exit status: 0 ok,
// 3 onnxruntime-node cannot be loaded (the test then skips), 1 other errors.
'use strict';
const fs = require('fs');
const path = require('path');

async function main() {
  const [ortDir, modelPath, obsPath, outPath] = process.argv.slice(2);
  if (!outPath) {
    console.error('usage: node onnx_ort.js ORT_DIR MODEL OBS_TXT OUT_TXT');
    return 1;
  }
  let ort;
  try {
    ort = require(path.join(ortDir, 'node_modules', 'onnxruntime-node'));
  } catch (e) {
    console.error(`onnx_ort: onnxruntime-node not loadable from ${ortDir}: ${e.message}`);
    return 3;
  }
  const rows = fs.readFileSync(obsPath, 'utf8').trim().split('\n').map((l) => l.trim().split(/\s+/).map(Number));
  const n = rows.length, d = rows[0].length;
  const obs = new Float32Array(n * d);
  rows.forEach((r, j) => {
    if (r.length !== d) throw new Error(`observation ${j}: ${r.length} values, expected ${d}`);
    obs.set(r, j * d);
  });
  // Single-threaded, so that results do not depend on the machine's core count.
  const session = await ort.InferenceSession.create(modelPath, { intraOpNumThreads: 1, interOpNumThreads: 1 });
  const [input] = session.inputNames, [output] = session.outputNames;
  const result = await session.run({ [input]: new ort.Tensor('float32', obs, [n, d]) });
  const y = result[output];
  if (y.type !== 'float32' || y.dims.length !== 2 || y.dims[0] !== n)
    throw new Error(`output ${output}: ${y.type} [${y.dims}], expected float32 [${n}, a]`);
  const a = y.dims[1];
  const lines = [];
  for (let j = 0; j < n; ++j) lines.push(Array.from(y.data.subarray(j * a, (j + 1) * a), String).join(' '));
  fs.writeFileSync(outPath, lines.join('\n') + '\n');
  console.log(`onnx_ort: ONNX Runtime ${ort.env.versions.common} (onnxruntime-node, CPU): ${input} [${n}, ${d}] -> ${output} [${y.dims}]`);
  return 0;
}

main().then((rc) => process.exit(rc), (e) => {
  console.error(`onnx_ort: ${e.message}`);
  process.exit(1);
});
