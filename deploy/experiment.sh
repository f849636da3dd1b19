#!/usr/bin/env bash
# The paper's experiments, one command each, over several seeds (single-process trainer, which
# is bit-reproducible per seed), evaluated with the paper's test protocol (skyforge_eval: 100
# trials, trial seed 900, the same trials for every arm and for the PID baseline):
#   exp1  TD3 vs DDPG, single waypoint, no noise, fixed mass            (paper Table II)
#   exp2  TD3 with vs without curriculum, multiple waypoints, noise       (paper Table III)
#   exp3  TD3 curriculum agent with vs without accelerations in the observation, multiple
#         waypoints, noise, variable mass
#   (experiment 4, the PID baseline tuned once for the nominal mass, is evaluated in each.)
#
#   deploy/experiment.sh exp1|exp2|exp3 [--seeds "1 2 3"] [--jobs 2] [--out runs/experiments]
#                        [--steps N] [--trials 100]
# Trains each arm x seed into OUT/<arm>/seed<S>/ (skipped when its final checkpoint exists),
# evaluates into OUT/<exp>/<arm>_seed<S>/ and OUT/<exp>/pid/, and writes OUT/<exp>/results.md
# (mean +- std over seeds) with deploy/aggregate.py. Configs: deploy/experiments/<arm>.pbtxt.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
exp="${1:-}"; shift || true
seeds="1 2 3" jobs=2 out="runs/experiments" steps="" trials=100
while [[ $# -gt 0 ]]; do
  case "$1" in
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
  *) echo "usage: experiment.sh exp1|exp2|exp3 [--seeds \"1 2 3\"] [--jobs N] [--out DIR] [--steps N]" >&2; exit 2 ;;
esac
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
    "$bin/learner/skyforge_train" -c "$root/deploy/experiments/$arm.pbtxt" --seed "$s" --run-dir "$run" \
      "${step_set[@]}" --log-level warn > "$run/train.log" 2>&1 &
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
      "${eval_args[@]}" --trials "$trials" --out "$out/$exp/${arm}_seed$s" > /dev/null || exit 1
  done
done
first_arm="${arms%% *}"
"$bin/learner/skyforge_eval" --pid -c "$root/deploy/experiments/$first_arm.pbtxt" "${eval_args[@]}" --trials "$trials" \
  --out "$out/$exp/pid" > /dev/null || exit 1
python3 "$root/deploy/aggregate.py" "$out/$exp" --arms $arms --runs "$out" | tee "$out/$exp/results.md"
