#!/usr/bin/env bash
# Skyforge's main job on one machine: installs what is missing, builds, then runs a distributed
# training run on local DDS (deploy/launch.sh: skyforge_replay, skyforge_learner, 2 x
# skyforge_actor and skyforge_monitor as separate processes on a fresh domain): TD3 with the
# small 64-64 preset on the paper's target-reaching task (stage C1),
# deploy/configs/td3_small.pbtxt, 1M environment steps (~10 min on 2 cores). Results:
# runs/td3_small/ (metrics.csv, eval.csv, episodes.csv, checkpoints/, logs/, monitor/).
# Ctrl-C stops every process cleanly. Extra arguments go to launch.sh, e.g.
# `bash deploy/run.sh --actors 4 --set 'trainer { total_steps: 200000 }'` or
# `--config deploy/configs/td3_paper.pbtxt`. The single-process trainer is
# build/release/learner/skyforge_train (same config files).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install_deps.sh
bash deploy/build.sh
has_config=0
for a in "$@"; do [[ "$a" == "-c" || "$a" == "--config" ]] && has_config=1; done
if [[ $has_config -eq 1 ]]; then exec deploy/launch.sh "$@"; fi
exec deploy/launch.sh --config deploy/configs/td3_small.pbtxt "$@"
