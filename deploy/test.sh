#!/usr/bin/env bash
# Skyforge's test suite: installs what is missing, builds, runs every ctest test.
# Extra arguments go to ctest (e.g. -R '^sim_' for one area).
set -euo pipefail
case "${1:-}" in
  -h|--help)
    cat <<'USAGE'
usage: bash deploy/test.sh [CTEST_ARGS...]
  Installs the Debian packages that are missing (deploy/install_deps.sh, as root), builds
  Release into build/release (deploy/build.sh) and runs every ctest test, SKYFORGE_JOBS
  (default: the core count) at a time. Arguments go to ctest, e.g.
    bash deploy/test.sh -R '^fault_'      one area (sim_, nn_, td3_, replay_, dds_, fault_, ...)
    bash deploy/test.sh -E '^soak_'       all but one area
  On 2 cores the whole suite takes about 11 minutes after the build (79 tests in 657 s on
  2026-12-18, AMD EPYC family 26); install, cold build and suite about 19 minutes.
USAGE
    exit 0 ;;
esac
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install_deps.sh --test-tools
bash deploy/build.sh
ctest --test-dir build/release --output-on-failure -j "${SKYFORGE_JOBS:-$(nproc)}" "$@"
