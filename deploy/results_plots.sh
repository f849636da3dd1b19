#!/usr/bin/env bash
# The figures of docs/RESULTS.md from the Skyforge-arm experiment runs (deploy/experiment.sh
# exp1..exp3 --arm skyforge into RUNS) and the learning benchmarks (deploy/bench_learning.sh):
#
#   deploy/results_plots.sh [--runs runs/experiments/skyforge] [--bench-c1 runs/bench_learning/td3_small_distributed]
#                           [--bench-wp runs/bench_learning/waypoints] [--out docs/img]
#
# Writes into OUT:
#   exp1_td3_vs_ddpg_curves.png   training success of exp1 TD3 vs DDPG (all seeds, min..max band)
#   exp2_curriculum_kde.png       settled errors on six waypoints with noise, curriculum vs none
#   exp3_accel_hist.png           settled errors under extrusion, curriculum agent with accelerations
#   envelope_peaks.png            per-trial peak tilt / speed / saturation on the full task (six
#                                 waypoints, noise, extrusion, wind): TD3 (every exp2_curriculum
#                                 seed) vs both PIDs, with the 35 deg / 2 m/s envelope
#   trajectory_td3_vs_pid.png     the TD3 agent (seed 1) and both PIDs on the same full-task trial
#   bench_c1.png, bench_waypoints.png   the learning benchmarks' curves (copied)
#   reward_surface_c1.png         the C1 reward over x-y
# A missing input is an error naming it (exit 2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
runs="runs/experiments/skyforge" bench_c1="runs/bench_learning/td3_small_distributed"
bench_wp="runs/bench_learning/waypoints" out="docs/img"
while [[ $# -gt 0 ]]; do
  [[ $# -ge 2 ]] || { echo "results_plots.sh: '$1' needs a value" >&2; exit 2; }
  case "$1" in
    --runs) runs="$2" ;;
    --bench-c1) bench_c1="$2" ;;
    --bench-wp) bench_wp="$2" ;;
    --out) out="$2" ;;
    *) echo "results_plots.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift 2
done
need() { [[ -e "$1" ]] || { echo "results_plots.sh: missing $1 ($2)" >&2; exit 2; }; }
need "$runs/exp1_td3" "deploy/experiment.sh exp1 --arm skyforge"
need "$runs/exp2/exp2_curriculum_seed1" "deploy/experiment.sh exp2 --arm skyforge"
need "$runs/exp3/exp2_curriculum_seed1" "deploy/experiment.sh exp3 --arm skyforge"
need "$runs/exp2_curriculum/seed1/checkpoints/policy_final.pb" "deploy/experiment.sh exp2 --arm skyforge"
need "$bench_c1/curve.png" "deploy/bench_learning.sh deploy/configs/td3_small.pbtxt --distributed"
need "$bench_wp/curve.png" "deploy/bench_learning.sh deploy/configs/waypoints.pbtxt"
mkdir -p "$out"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# The full task, trial seed 900, for the envelope and the trajectories.
full=(--mode multi --waypoints 6 --noise --mass variable --wind --seed 900)
cfg="$runs/exp2_curriculum/seed1/config.pbtxt"
for s in $(ls -d "$runs"/exp2_curriculum/seed* | sed 's/.*seed//'); do
  "$bin/learner/skyforge_eval" --checkpoint "$runs/exp2_curriculum/seed$s/checkpoints/policy_final.pb" \
    -c "$runs/exp2_curriculum/seed$s/config.pbtxt" "${full[@]}" --trials 100 --trajectories 1 --no-baselines \
    --out "$tmp/td3_seed$s" --log-level warn > /dev/null
done
for pid in pid pid_payload; do
  "$bin/learner/skyforge_eval" --"${pid/_/-}" -c "$cfg" "${full[@]}" --trials 100 --trajectories 1 \
    --out "$tmp/$pid" --log-level warn > /dev/null
done

group() {  # group DIR PREFIX -> JSON list of DIR/PREFIX* (absolute)
  local first=1
  printf '['
  for d in "$1"/$2*; do
    [[ $first -eq 1 ]] || printf ', '
    printf '"%s"' "$(cd "$d" && pwd)"
    first=0
  done
  printf ']'
}
cat > "$tmp/spec.json" <<EOF
[
 {"kind": "curves", "metric": "success", "out": "exp1_td3_vs_ddpg_curves.png",
  "title": "Experiment 1 (Skyforge arm): training success, TD3 vs DDPG on C1",
  "groups": {"TD3": $(group "$runs/exp1_td3" seed), "DDPG": $(group "$runs/exp1_ddpg" seed)}},
 {"kind": "kde", "out": "exp2_curriculum_kde.png",
  "title": "Experiment 2 (Skyforge arm): settled error, six waypoints with noise",
  "groups": {"curriculum": $(group "$runs/exp2" exp2_curriculum_seed), "no curriculum": $(group "$runs/exp2" exp2_no_curriculum_seed)}},
 {"kind": "hist", "out": "exp3_accel_hist.png",
  "title": "Experiment 3 (Skyforge arm): settled error under extrusion, accelerations observed",
  "evals": $(group "$runs/exp3" exp2_curriculum_seed)},
 {"kind": "peaks", "out": "envelope_peaks.png",
  "title": "Full task (6 waypoints, noise, extrusion, wind), 100 trials per controller",
  "groups": {"TD3 (Skyforge arm)": $(group "$tmp" td3_seed), "PID payload-tuned": ["$tmp/pid_payload"], "PID nominal": ["$tmp/pid"]},
  "limits": {"peak_tilt_deg": 35, "peak_speed_mps": 2}},
 {"kind": "traj3d", "out": "trajectory_td3_vs_pid.png",
  "title": "Full task, trial 0: TD3 (Skyforge arm, seed 1) and both PIDs",
  "files": ["$tmp/td3_seed1/trajectory_0.csv", "$tmp/pid_payload/trajectory_0.csv", "$tmp/pid/trajectory_0.csv"],
  "labels": ["TD3", "PID payload-tuned", "PID nominal"]},
 {"kind": "surface", "out": "reward_surface_c1.png", "title": "C1 reward (Skyforge arm) over x-y at the target height, at rest",
  "file": "$tmp/reward_surface_c1.csv"}
]
EOF
"$bin/learner/skyforge_eval" -c "$cfg" --reward-surface "$tmp/reward_surface_c1.csv" --stage 0 --half-width 3 --grid 0.05 \
  --log-level warn > /dev/null
"$root/deploy/plots.py" all --spec "$tmp/spec.json" -o "$out"
cp "$bench_c1/curve.png" "$out/bench_c1.png"
cp "$bench_wp/curve.png" "$out/bench_waypoints.png"
echo "results_plots.sh: figures in $out"
