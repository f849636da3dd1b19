#!/usr/bin/env bash
# The figures of docs/RESULTS.md from the experiment runs (deploy/experiment.sh exp1..exp3 into
# runs/experiments): writes docs/img/*.png with deploy/plots.py and deploy/experiments/plots.json.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
cd "$root"
"$bin/learner/skyforge_eval" --reward-surface runs/experiments/reward_surface_c1.csv --stage 0 --half-width 3 --grid 0.05
mkdir -p docs/img
deploy/plots.py all --spec deploy/experiments/plots.json -o docs/img
