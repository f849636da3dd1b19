#!/usr/bin/env bash
# The figures of docs/RESULTS.md, per arm.
#
#   deploy/results_plots.sh [--arm skyforge] [--runs runs/experiments/skyforge]
#                           [--bench-c1 runs/bench_learning/td3_small_distributed|none]
#                           [--bench-wp runs/bench_learning/waypoints|none] [--out docs/img]
#   deploy/results_plots.sh --arm paper [--runs runs/experiments/paper]
#                           [--skyforge-c1 runs/experiments/skyforge/exp1_td3/seed1] [--out docs/img]
#
# The Skyforge arm (its experiment runs, deploy/experiment.sh exp1..exp3 --arm skyforge into
# RUNS, and the learning benchmarks, deploy/bench_learning.sh) writes into OUT:
#   exp1_td3_vs_ddpg_curves.png   training success of exp1 TD3 vs DDPG (all seeds, min..max band)
#   exp2_curriculum_kde.png       settled errors on six waypoints with noise, curriculum vs none
#   exp3_accel_hist.png           settled errors under extrusion, curriculum agent with accelerations
#   envelope_peaks.png            per-trial peak tilt / speed / saturation on the full task (six
#                                 waypoints, noise, extrusion, wind): TD3 (every exp2_curriculum
#                                 seed) vs both PIDs, with the 35 deg / 2 m/s envelope
#   trajectory_td3_vs_pid.png     the TD3 agent (seed 1) and both PIDs on the same full-task trial
#   bench_c1.png, bench_waypoints.png   the learning benchmarks' curves (copied; --bench-c1 none /
#                                 --bench-wp none leaves that figure in OUT as it is, for a
#                                 rerun of the experiments without the benchmarks)
#   reward_surface_c1.png         the C1 reward over x-y
# The paper arm (deploy/experiment.sh exp1 --arm paper into RUNS) writes into OUT:
#   paper_exp1_curves.png         training success of the paper arm's exp1 TD3 vs DDPG
#   paper_exp1_peaks.png          per-trial peak tilt / speed / saturation on exp1's trials (trial
#                                 seed 900): TD3, DDPG (every seed) and both PIDs, with the
#                                 Skyforge arm's 35 deg / 2 m/s envelope drawn for reference
#   trajectory_paper_vs_pid.png   the paper arm's TD3 (seed 1) and nominal PID and, with
#                                 --skyforge-c1 RUN, that Skyforge-arm C1 agent, on trial 0 of the
#                                 same single-waypoint trials (each on its own arm's airframe)
# A missing input is an error naming it (exit 2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
arm="skyforge" runs="" bench_c1="runs/bench_learning/td3_small_distributed"
bench_wp="runs/bench_learning/waypoints" out="docs/img" sky_c1=""
while [[ $# -gt 0 ]]; do
  [[ $# -ge 2 ]] || { echo "results_plots.sh: '$1' needs a value" >&2; exit 2; }
  case "$1" in
    --arm) arm="$2" ;;
    --runs) runs="$2" ;;
    --skyforge-c1) sky_c1="$2" ;;
    --bench-c1) bench_c1="$2" ;;
    --bench-wp) bench_wp="$2" ;;
    --out) out="$2" ;;
    *) echo "results_plots.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift 2
done
case "$arm" in
  skyforge|paper) ;;
  *) echo "results_plots.sh: --arm must be skyforge or paper, not '$arm'" >&2; exit 2 ;;
esac
[[ -n "$runs" ]] || runs="runs/experiments/$arm"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
need() { [[ -e "$1" ]] || { echo "results_plots.sh: missing $1 ($2)" >&2; exit 2; }; }
abs() { (cd "$(dirname "$1")" && printf '%s/%s' "$(pwd)" "$(basename "$1")"); }
group() {  # group DIR PREFIX -> JSON list of DIR/PREFIX* (absolute)
  local first=1
  printf '['
  for d in "$1"/$2*; do
    [[ $first -eq 1 ]] || printf ', '
    printf '"%s"' "$(abs "$d")"
    first=0
  done
  printf ']'
}

exp1_curves() {  # exp1_curves OUT ARM -> the spec entry: exp1's training success, TD3 vs DDPG
  printf '{"kind": "curves", "metric": "success", "out": "%s",\n  "title": "Experiment 1 (%s arm): training success, TD3 vs DDPG on C1",\n  "groups": {"TD3": %s, "DDPG": %s}}' \
    "$1" "$2" "$(group "$runs/exp1_td3" seed)" "$(group "$runs/exp1_ddpg" seed)"
}

if [[ "$arm" == paper ]]; then
  e="deploy/experiment.sh exp1 --arm paper"
  need "$runs/exp1_td3/seed1" "$e"
  need "$runs/exp1_ddpg/seed1" "$e"
  need "$runs/exp1/exp1_td3_seed1/trajectory_0.csv" "$e"
  need "$runs/exp1/exp1_ddpg_seed1" "$e"
  need "$runs/exp1/pid/trajectory_0.csv" "$e"
  need "$runs/exp1/pid_payload" "$e"
  mkdir -p "$out"
  files="\"$(abs "$runs/exp1/exp1_td3_seed1/trajectory_0.csv")\", \"$(abs "$runs/exp1/pid/trajectory_0.csv")\""
  labels='"TD3, paper arm (seed 1)", "PID nominal, paper arm"'
  if [[ -n "$sky_c1" ]]; then
    need "$sky_c1/checkpoints/policy_final.pb" "deploy/experiment.sh exp1 --arm skyforge"
    # Trial 0 of deploy/experiment.sh exp1's trials (single waypoint, trial seed 900).
    "$bin/learner/skyforge_eval" --checkpoint "$sky_c1/checkpoints/policy_final.pb" -c "$sky_c1/config.pbtxt" \
      --mode single --seed 900 --trials 1 --trajectories 1 --no-baselines --out "$tmp/sky" --log-level warn > /dev/null
    files="$files, \"$tmp/sky/trajectory_0.csv\""
    labels="$labels, \"TD3, Skyforge arm\""
  fi
  cat > "$tmp/spec.json" <<EOF
[
 $(exp1_curves paper_exp1_curves.png paper),
 {"kind": "peaks", "out": "paper_exp1_peaks.png",
  "title": "Experiment 1 (paper arm), 100 single-waypoint trials per controller; dashed: the Skyforge arm's envelope",
  "groups": {"TD3 (paper arm)": $(group "$runs/exp1" exp1_td3_seed), "DDPG (paper arm)": $(group "$runs/exp1" exp1_ddpg_seed),
             "PID payload-tuned": ["$(abs "$runs/exp1/pid_payload")"], "PID nominal": ["$(abs "$runs/exp1/pid")"]},
  "limits": {"peak_tilt_deg": 35, "peak_speed_mps": 2}},
 {"kind": "traj3d", "out": "trajectory_paper_vs_pid.png",
  "title": "Single waypoint, trial 0 of trial seed 900 (each controller on its own arm's airframe)",
  "files": [$files], "labels": [$labels]}
]
EOF
  "$root/deploy/plots.py" all --spec "$tmp/spec.json" -o "$out"
  echo "results_plots.sh: figures in $out"
  exit 0
fi

need "$runs/exp1_td3" "deploy/experiment.sh exp1 --arm skyforge"
need "$runs/exp2/exp2_curriculum_seed1" "deploy/experiment.sh exp2 --arm skyforge"
need "$runs/exp3/exp2_curriculum_seed1" "deploy/experiment.sh exp3 --arm skyforge"
need "$runs/exp2_curriculum/seed1/checkpoints/policy_final.pb" "deploy/experiment.sh exp2 --arm skyforge"
[[ "$bench_c1" == none ]] || need "$bench_c1/curve.png" "deploy/bench_learning.sh deploy/configs/td3_small.pbtxt --distributed"
[[ "$bench_wp" == none ]] || need "$bench_wp/curve.png" "deploy/bench_learning.sh deploy/configs/waypoints.pbtxt"
mkdir -p "$out"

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

cat > "$tmp/spec.json" <<EOF
[
 $(exp1_curves exp1_td3_vs_ddpg_curves.png Skyforge),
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
[[ "$bench_c1" == none ]] || cp "$bench_c1/curve.png" "$out/bench_c1.png"
[[ "$bench_wp" == none ]] || cp "$bench_wp/curve.png" "$out/bench_waypoints.png"
echo "results_plots.sh: figures in $out"
