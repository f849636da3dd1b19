#!/usr/bin/env bash
# Configures and builds Skyforge (Release) into build/release. Extra arguments go to cmake's
# configure step, e.g. deploy/build.sh -DSKYFORGE_NATIVE=OFF.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
jobs="${SKYFORGE_JOBS:-$(nproc)}"
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build build/release -j "$jobs"
