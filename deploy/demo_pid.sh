#!/usr/bin/env bash
# The simulator demo: the PID baseline flies six waypoints with the paper's airframe; the
# trajectory goes to runs/demo/trajectory.csv. Extra arguments go to skyforge_sim.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install_deps.sh
bash deploy/build.sh
out="${SKYFORGE_RUN_DIR:-runs/demo}"
mkdir -p "$out"
./build/release/sim/skyforge_sim --controller pid --stage C2 --test-mode \
  --waypoints "1.5,0,1.5;1.5,1.5,2.5;0,1.5,2;-1.5,1.5,1;-1.5,-1.5,2;0,0,1.5" \
  --out "$out/trajectory.csv" "$@"
echo "demo: trajectory in $out/trajectory.csv"
