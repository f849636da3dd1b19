#!/usr/bin/env bash
# Skyforge's main job on one machine: installs what is missing, builds, then runs a distributed
# training run on local DDS (deploy/launch.sh: skyforge_replay, skyforge_learner, 2 x
# skyforge_actor and skyforge_monitor as separate processes on a fresh domain): TD3 in the
# Skyforge arm (35 deg tilt bound, 3.5 N thrust, drag, arrival = 0.5 s held within 5 cm, a
# smoothness cost; docs/SIMULATOR.md "Two arms") on target reaching (stage C1),
# deploy/configs/td3_small.pbtxt: 300k environment steps, 1 min 39 s of training on 2 cores (2026-12-18); the
# 99 %-success / 2 cm target is reached after 15-40 s of it (docs/RESULTS.md). Results: a fresh
# runs/td3_small/<UTC time>/ per run, runs/td3_small/latest pointing at the newest (metrics.csv,
# eval.csv, episodes.csv, checkpoints/, logs/, monitor/).
# Ctrl-C stops every process cleanly. Extra arguments go to launch.sh, e.g.
# `bash deploy/run.sh --actors 4 --set 'trainer { total_steps: 200000 }'` or
# `--config deploy/configs/td3_paper.pbtxt` (the paper arm). The single-process trainer is
# build/release/learner/skyforge_train (same config files); `skyforge_train --config
# deploy/configs/waypoints.pbtxt` trains the full six-waypoint task through the curriculum
# in 15 min of wall time.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install_deps.sh
bash deploy/build.sh
has_config=0
for a in "$@"; do [[ "$a" == "-c" || "$a" == "--config" ]] && has_config=1; done
if [[ $has_config -eq 1 ]]; then exec deploy/launch.sh "$@"; fi
exec deploy/launch.sh --config deploy/configs/td3_small.pbtxt "$@"
