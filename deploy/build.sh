#!/usr/bin/env bash
# Configures and builds Skyforge (Release) into build/release, for this machine's CPU
# (-DSKYFORGE_NATIVE=ON; CMake's own default is OFF). Extra arguments go to cmake's configure
# step after that, e.g. deploy/build.sh -DSKYFORGE_NATIVE=OFF for binaries to copy to other hosts.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
jobs="${SKYFORGE_JOBS:-$(nproc)}"
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release -DSKYFORGE_NATIVE=ON "$@"
cmake --build build/release -j "$jobs"
