#!/usr/bin/env bash
# The robustness sweep of a trained policy, with its plot: the policy and both PID baselines on
# target reaching, one plant or condition axis at a time (learner/sweep.h: attitude response,
# motor lag, command latency, mass, thrust coefficient, wind, noise, initial yaw), 100 trials
# per point on trial seed 7777, which no in-run evaluation uses.
#
#   deploy/robustness.sh RUN_DIR [--checkpoint FILE] [--out DIR] [--trials N] [--seed S]
#                        [--axes "attitude_response wind ..."] [--set SNIPPET]...
#   deploy/robustness.sh --pid CONFIG [--out DIR] ...     (the PID baselines alone)
#
# RUN_DIR is a training run (its config.pbtxt and checkpoints/policy_final.pb unless
# --checkpoint names another snapshot). Writes OUT/sweep.{csv,md,json} and OUT/sweep.png
# (deploy/plots.py sweep); OUT defaults to RUN_DIR/sweep. docs/RESULTS.md reads these tables.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
me="robustness.sh"
die() { echo "$me: $*" >&2; exit 2; }

run="" config="" checkpoint="" out="" trials=100 seed=7777 axes="" pid=0
sets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --pid) [[ $# -ge 2 ]] || die "--pid needs a config file"; pid=1; config="$2"; shift 2 ;;
    --checkpoint|--out|--trials|--seed|--axes|--set)
      [[ $# -ge 2 ]] || die "'$1' needs a value"
      case "$1" in
        --checkpoint) checkpoint="$2" ;;
        --out) out="$2" ;;
        --trials) trials="$2" ;;
        --seed) seed="$2" ;;
        --axes) axes="$2" ;;
        --set) sets+=(--set "$2") ;;
      esac
      shift 2 ;;
    -h|--help) sed -n '2,13p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *) [[ -z "$run" ]] || die "one run directory, got '$run' and '$1'"; run="$1"; shift ;;
  esac
done
[[ "$trials" =~ ^[1-9][0-9]*$ ]] || die "--trials must be a positive integer, not '$trials'"
[[ "$seed" =~ ^[0-9]+$ ]] || die "--seed must be a non-negative integer, not '$seed'"
[[ -x "$bin/learner/skyforge_eval" ]] || die "no $bin/learner/skyforge_eval (build first: bash deploy/build.sh)"

if [[ $pid -eq 1 ]]; then
  [[ -z "$run" && -z "$checkpoint" ]] || die "--pid flies the baselines alone: no run directory or --checkpoint"
  [[ -f "$config" ]] || die "no config file '$config'"
  [[ -n "$out" ]] || die "--pid needs --out DIR"
  who=(-c "$config" --pid-payload)
else
  [[ -n "$run" ]] || die "usage: robustness.sh RUN_DIR [--checkpoint FILE] [--out DIR] ... (or --pid CONFIG --out DIR)"
  [[ -d "$run" ]] || die "no run directory '$run'"
  config="$run/config.pbtxt"
  [[ -f "$config" ]] || die "'$run' has no config.pbtxt (not a training run?)"
  [[ -n "$checkpoint" ]] || checkpoint="$run/checkpoints/policy_final.pb"
  [[ -f "$checkpoint" ]] || die "no checkpoint '$checkpoint'"
  [[ -n "$out" ]] || out="$run/sweep"
  who=(-c "$config" --checkpoint "$checkpoint")
fi
axis_args=()
# shellcheck disable=SC2206
[[ -z "$axes" ]] || axis_args=(--axes $axes)

mkdir -p "$out"
"$bin/learner/skyforge_eval" "${who[@]}" "${sets[@]}" --sweep "${axis_args[@]}" --trials "$trials" --seed "$seed" \
  --out "$out"
# With a checkpoint the evaluator flies the policy and both baselines; --pid flies the
# payload-tuned one (the nominal PID is its own run: skyforge_eval --pid --sweep).
# The Debian matplotlib lives under /usr/bin/python3 (a pyenv or venv python3 may not see it).
py="${SKYFORGE_PYTHON:-/usr/bin/python3}"
[[ -x "$py" ]] || py=python3
"$py" "$root/deploy/plots.py" sweep -o "$out/sweep.png" "$out" \
  --title "Robustness sweep, $trials trials per point (shaded: inside the trained ranges)"
