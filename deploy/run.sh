#!/usr/bin/env bash
# Skyforge's main job on one machine with the embedded default config. Installs what is
# missing, builds, then runs. Today: the simulator demo, the PID baseline flying six waypoints
# with the paper's airframe, trajectory written to runs/demo/trajectory.csv. (Training replaces
# this once the learner lands.) Extra arguments are passed to skyforge_sim.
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
echo "run: trajectory in $out/trajectory.csv"
