#!/usr/bin/env bash
# Skyforge's test suite: installs what is missing, builds, runs every ctest test.
# Extra arguments go to ctest (e.g. -R '^sim_' for one area).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install_deps.sh
bash deploy/build.sh
ctest --test-dir build/release --output-on-failure -j "${SKYFORGE_JOBS:-$(nproc)}" "$@"
