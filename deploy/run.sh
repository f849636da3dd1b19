#!/usr/bin/env bash
# Skyforge's main job on one machine: installs what is missing, builds, then trains TD3 on the
# paper's target-reaching task (stage C1) with the single-process trainer and the small 64-64
# preset (deploy/configs/td3_small.pbtxt, 1M environment steps). Results: runs/td3_small/
# (metrics.csv, eval.csv, episodes.csv, checkpoints/policy_*.pb). Extra arguments go to
# skyforge_train, e.g. `bash deploy/run.sh --steps 200000` or `--config deploy/configs/td3_paper.pbtxt`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install_deps.sh
bash deploy/build.sh
exec ./build/release/learner/skyforge_train --config deploy/configs/td3_small.pbtxt "$@"
