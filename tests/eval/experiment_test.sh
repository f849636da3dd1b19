#!/usr/bin/env bash
# deploy/experiment.sh and deploy/results_plots.sh --arm paper end to end, on a budget too small to
# learn anything (3k env steps per run, 5 trials): experiment 1 in the paper arm for two seeds
# (TD3 and DDPG trained, each seed evaluated, both PIDs flown on the same trials), the results
# table (one row per algorithm over both seeds, both PID rows), a rerun that trains nothing (its
# final checkpoints exist) and gives the same table, TD3 vs DDPG on the full task (one seed), the
# paper arm's figures, and bad input (an unknown arm or experiment, a missing run) refused with
# exit 2 and a message.
# Usage: experiment_test.sh <source dir> <build dir>
set -euo pipefail
src="${1:?usage: experiment_test.sh <source dir> <build dir>}"
build="${2:?usage: experiment_test.sh <source dir> <build dir>}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
export SKYFORGE_BIN="$build"
exp="$src/deploy/experiment.sh"
plots="$src/deploy/results_plots.sh"

expect_exit() {  # expect_exit CODE PATTERN CMD...: CMD exits CODE and says PATTERN on stderr
  local code="$1" pattern="$2"; shift 2
  local rc=0
  "$@" > "$tmp/out.txt" 2> "$tmp/err.txt" || rc=$?
  [[ $rc -eq $code ]] || fail "$* exited $rc, expected $code: $(cat "$tmp/err.txt")"
  grep -q -- "$pattern" "$tmp/err.txt" || fail "$*: stderr does not say '$pattern': $(cat "$tmp/err.txt")"
}

# ------------------------------------------------------------------ bad input
expect_exit 2 "usage" bash "$exp" exp9
expect_exit 2 "--arm must be skyforge or paper" bash "$exp" exp1 --arm nope
expect_exit 2 "needs a value" bash "$exp" exp1 --seeds
expect_exit 2 "--arm must be skyforge or paper" bash "$plots" --arm nope --out "$tmp/img"
expect_exit 2 "missing $tmp/none/exp1_td3/seed1" bash "$plots" --arm paper --runs "$tmp/none" --out "$tmp/img"

# ------------------------------------------------------------------ experiment 1, paper arm
out="$tmp/paper"
bash "$exp" exp1 --arm paper --seeds "1 2" --jobs 2 --steps 3000 --trials 5 --out "$out" > "$tmp/exp1.log" 2>&1 ||
  fail "experiment.sh exp1 failed: $(tail -n 20 "$tmp/exp1.log")"
for a in exp1_td3 exp1_ddpg; do
  for s in 1 2; do
    [[ -s "$out/$a/seed$s/checkpoints/policy_final.pb" ]] || fail "no final policy for $a seed $s"
    grep -q "arm: PAPER" "$out/$a/seed$s/config.pbtxt" || fail "$a seed $s was not trained in the paper arm"
    n=$(($(wc -l < "$out/exp1/${a}_seed$s/trials.csv") - 1))
    [[ $n -eq 5 ]] || fail "$a seed $s: $n trials evaluated, expected 5"
  done
done
for p in pid pid_payload; do
  [[ -s "$out/exp1/$p/summary.json" ]] || fail "no $p evaluation"
done
# The same trials for every controller: trial 0's waypoint is the same in every trajectory.
wp() { awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) c[$i] = i } NR == 2 { print $c["target_x"], $c["target_y"], $c["target_z"] }' "$1"; }
ref=$(wp "$out/exp1/pid/trajectory_0.csv")
[[ -n "$ref" ]] || fail "no target in the PID's trajectory_0.csv"
for d in exp1_td3_seed1 exp1_td3_seed2 exp1_ddpg_seed1 pid_payload; do
  [[ "$(wp "$out/exp1/$d/trajectory_0.csv")" == "$ref" ]] || fail "$d flew another trial 0 than the PID ($ref)"
done
table="$out/exp1/results.md"
[[ -s "$table" ]] || fail "no results.md"
for row in "| exp1_td3 | 1,2 |" "| exp1_ddpg | 1,2 |" "| PID (nominal mass)" "| PID (payload-tuned)"; do
  grep -qF -- "$row" "$table" || fail "results.md has no row '$row': $(cat "$table")"
done
cp "$table" "$tmp/first.md"
# A rerun trains nothing and gives the same table.
bash "$exp" exp1 --arm paper --seeds "1 2" --steps 3000 --trials 5 --out "$out" > "$tmp/rerun.log" 2>&1 ||
  fail "rerun failed: $(tail -n 20 "$tmp/rerun.log")"
if grep -q "^train " "$tmp/rerun.log"; then fail "the rerun trained again: $(grep '^train ' "$tmp/rerun.log")"; fi
diff -q "$tmp/first.md" "$table" > /dev/null || fail "the rerun's table differs: $(diff "$tmp/first.md" "$table")"

# ------------------------------------------------------------------ TD3 vs DDPG on the full task
# Both algorithms through the curriculum, judged with wind and extrusion (one seed).
bash "$exp" full --arm paper --seeds 1 --steps 3000 --trials 5 --out "$out" > "$tmp/full.log" 2>&1 ||
  fail "experiment.sh full failed: $(tail -n 20 "$tmp/full.log")"
grep -q "algorithm: DDPG" "$out/full_ddpg/seed1/config.pbtxt" || fail "full_ddpg was not trained with DDPG"
awk '/^curriculum \{/ { c = 1 } c && /^  enabled: true/ { f = 1 } /^\}/ { c = 0 } END { exit !f }' \
  "$out/full_ddpg/seed1/config.pbtxt" || fail "full_ddpg was not trained through the curriculum"
grep -q '"wind": *true' "$out/full/full_ddpg_seed1/summary.json" || fail "the full task was not evaluated with wind"
for row in "| exp2_curriculum | 1 |" "| full_ddpg | 1 |"; do
  grep -qF -- "$row" "$out/full/results.md" || fail "full/results.md has no row '$row': $(cat "$out/full/results.md")"
done

# ------------------------------------------------------------------ the paper arm's figures
bash "$plots" --arm paper --runs "$out" --out "$tmp/img" > "$tmp/plots.log" 2>&1 ||
  fail "results_plots.sh --arm paper failed: $(tail -n 20 "$tmp/plots.log")"
for f in paper_exp1_curves.png paper_exp1_peaks.png trajectory_paper_vs_pid.png; do
  [[ -s "$tmp/img/$f" ]] || fail "no $f"
  [[ "$(head -c 4 "$tmp/img/$f" | od -An -c | tr -d ' ')" == "211PNG" ]] || fail "$f is not a PNG"
done
echo "experiment.sh + results_plots.sh --arm paper: ok"
