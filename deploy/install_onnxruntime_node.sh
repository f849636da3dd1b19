#!/usr/bin/env bash
# Installs ONNX Runtime for Node.js (npm package onnxruntime-node, CPU) into a cache folder outside
# the repository, where the export_onnx test finds it to run the exported ONNX model with a real
# runtime (without it that part of the test is skipped). Needs node and npm (the npm registry
# only). Usage: install_onnxruntime_node.sh [DIR]
#   DIR defaults to $SKYFORGE_ONNXRUNTIME_NODE_DIR, else ${XDG_CACHE_HOME:-~/.cache}/skyforge/onnxruntime-node
#   (the test looks in the same places). ONNXRUNTIME_NODE_VERSION overrides the pinned version.
# About 300 MB on disk (the package bundles every platform's binaries); 10-20 s on a fast link.
set -euo pipefail
dir="${1:-${SKYFORGE_ONNXRUNTIME_NODE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/skyforge/onnxruntime-node}}"
version="${ONNXRUNTIME_NODE_VERSION:-1.31.1}"

command -v node >/dev/null || { echo "install_onnxruntime_node: node not found" >&2; exit 1; }
command -v npm >/dev/null || { echo "install_onnxruntime_node: npm not found" >&2; exit 1; }

check() { node -e "require(process.argv[1] + '/node_modules/onnxruntime-node')" "$dir" >/dev/null 2>&1; }
if check && [ "$(node -p "require(process.argv[1] + '/node_modules/onnxruntime-node/package.json').version" "$dir")" = "$version" ]; then
  echo "install_onnxruntime_node: onnxruntime-node $version present in $dir"
  exit 0
fi

mkdir -p "$dir"
# --ignore-scripts: the package's postinstall only fetches the CUDA provider from api.nuget.org
# (not reachable everywhere, and not needed: the CPU binaries ship inside the npm package); with
# it the install fails offline from nuget although nothing it fetches is used.
echo "install_onnxruntime_node: installing onnxruntime-node $version into $dir"
npm install --prefix "$dir" --no-audit --no-fund --ignore-scripts --loglevel=error "onnxruntime-node@$version"
check || { echo "install_onnxruntime_node: onnxruntime-node installed but does not load (node $(node --version))" >&2; exit 1; }
echo "install_onnxruntime_node: ok ($(du -sh "$dir" | cut -f1) in $dir)"
