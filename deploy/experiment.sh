#!/usr/bin/env bash
# The paper's experiments, one command each, in either arm (docs/SIMULATOR.md "Two arms"), over
# several seeds (single-process trainer, bit-reproducible per seed for a step budget with one
# binary on one CPU; another build or CPU rounds differently and the run diverges: docs/RESULTS.md),
# evaluated with the paper's test protocol (skyforge_eval: 100 trials, trial seed 900 by
# default, which no in-run evaluation uses; the same trials for every arm and for both PID
# baselines):
#   exp1  TD3 vs DDPG, single waypoint, no noise, fixed mass            (paper Table II)
#   exp2  TD3 with vs without curriculum, multiple waypoints, noise       (paper Table III)
#   exp3  TD3 curriculum agent with vs without accelerations in the observation, multiple
#         waypoints, noise, variable mass
#   full  TD3 vs DDPG through the same curriculum, judged on the full task (six waypoints,
#         noise, extrusion, wind): paper Table II's comparison on the paper's whole problem
#   (experiment 4, the PID baseline tuned once for the nominal mass, is evaluated in each.)
#
#   deploy/experiment.sh exp1|exp2|exp3|full [--arm skyforge|paper] [--seeds "1 2 3 4 5"] [--jobs 1]
#                        [--out runs/experiments/<arm>] [--steps N] [--trials 100] [--seed 900]
#                        [--set SNIPPET]...
# Configs: deploy/experiments/<arm>/<config>.pbtxt (the paper arm's say `arm: PAPER`; the
# Skyforge arm's curriculum experiments stop at trainer.max_wall_time_s, so their end point
# depends on the machine's speed). --set snippets are laid over every config (e.g. the paper
# arm at 400-300: --set 'agent { actor_hidden: [400, 300] critic_hidden: [400, 300] }').
# Trains each config x seed into OUT/<config>/seed<S>/ (skipped when its final checkpoint
# exists), evaluates into OUT/<exp>/<config>_seed<S>/, OUT/<exp>/pid/ (nominal PID) and
# OUT/<exp>/pid_payload/ (the payload-tuned PID), and writes OUT/<exp>/results.md (mean +- std
# over seeds) with deploy/aggregate.py. --jobs > 1 trains in parallel (faster, but the wall
# times in the table are then those of a shared machine).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
exp="${1:-}"; shift || true
seeds="1 2 3 4 5" jobs=1 out="" steps="" trials=100 arm="skyforge" trial_seed=900
sets=()
while [[ $# -gt 0 ]]; do
  [[ $# -ge 2 ]] || { echo "experiment.sh: '$1' needs a value" >&2; exit 2; }
  case "$1" in
    --arm) arm="$2"; shift 2 ;;
    --seed) trial_seed="$2"; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    --trials) trials="$2"; shift 2 ;;
    *) echo "experiment.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
case "$exp" in
  exp1) arms="exp1_td3 exp1_ddpg"; eval_args=(--mode single) ;;
  exp2) arms="exp2_curriculum exp2_no_curriculum"; eval_args=(--mode multi --noise) ;;
  exp3) arms="exp2_curriculum exp3_no_accel"; eval_args=(--mode multi --noise --mass variable) ;;
  full) arms="exp2_curriculum full_ddpg"; eval_args=(--mode multi --waypoints 6 --noise --mass variable --wind) ;;
  *) echo "usage: experiment.sh exp1|exp2|exp3|full [--arm skyforge|paper] [--seeds \"1 2 3\"] [--jobs N] [--out DIR] [--steps N] [--trials N] [--seed S] [--set SNIPPET]" >&2; exit 2 ;;
esac
case "$arm" in
  skyforge|paper) ;;
  *) echo "experiment.sh: --arm must be skyforge or paper, not '$arm'" >&2; exit 2 ;;
esac
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "experiment.sh: --jobs must be a positive integer, not '$jobs'" >&2; exit 2; }
[[ -n "$out" ]] || out="runs/experiments/$arm"
cfg_dir="$root/deploy/experiments/$arm"
for b in learner/skyforge_train learner/skyforge_eval; do
  [[ -x "$bin/$b" ]] || { echo "experiment.sh: missing $bin/$b (build first)" >&2; exit 2; }
done
mkdir -p "$out/$exp"
step_set=()
[[ -n "$steps" ]] && step_set=(--steps "$steps")

# Train (at most $jobs at a time).
running=0
for arm in $arms; do
  for s in $seeds; do
    run="$out/$arm/seed$s"
    [[ -s "$run/checkpoints/policy_final.pb" ]] && continue
    mkdir -p "$run"
    echo "train $arm seed $s -> $run"
    "$bin/learner/skyforge_train" -c "$cfg_dir/$arm.pbtxt" --seed "$s" --run-dir "$run" --overwrite \
      "${step_set[@]}" "${sets[@]}" --log-level warn > "$run/train.log" 2>&1 &
    running=$(( running + 1 ))
    if [[ $running -ge $jobs ]]; then wait -n; running=$(( running - 1 )); fi
  done
done
wait

# Evaluate every arm x seed, and the PID baseline, on the same trials.
for arm in $arms; do
  for s in $seeds; do
    run="$out/$arm/seed$s"
    [[ -s "$run/checkpoints/policy_final.pb" ]] || { echo "experiment.sh: $run has no final checkpoint (see $run/train.log)" >&2; exit 1; }
    "$bin/learner/skyforge_eval" --checkpoint "$run/checkpoints/policy_final.pb" -c "$run/config.pbtxt" \
      "${eval_args[@]}" --trials "$trials" --seed "$trial_seed" --no-baselines --out "$out/$exp/${arm}_seed$s" > /dev/null || exit 1
  done
done
first_arm="${arms%% *}"
for pid in pid pid_payload; do
  "$bin/learner/skyforge_eval" --"${pid/_/-}" -c "$cfg_dir/$first_arm.pbtxt" "${sets[@]}" "${eval_args[@]}" --trials "$trials" \
    --seed "$trial_seed" --out "$out/$exp/$pid" > /dev/null || exit 1
done
python3 "$root/deploy/aggregate.py" "$out/$exp" --arms $arms --runs "$out" | tee "$out/$exp/results.md"
