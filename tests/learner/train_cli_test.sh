#!/usr/bin/env bash
# skyforge_train end to end: a short run writes its run directory; --evaluate reproduces the
# run's own final evaluation from the checkpoint; bad input fails with a clear message.
set -euo pipefail
train="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
small='agent { actor_hidden: [16, 16] critic_hidden: [16, 16] batch_size: 32 } replay { min_size_to_sample: 100 } trainer { eval_episodes: 4 }'

"$train" --help | grep -q -- "--evaluate" || fail "--help lacks --evaluate"
"$train" --set "$small" --steps 2000 --run-dir "$tmp/run" >"$tmp/stdout" 2>"$tmp/log" || { cat "$tmp/log"; fail "training failed"; }
# The end-of-run summary: the final evaluation beside both PIDs on the same trials, and the policy.
for w in "final evaluation: C1" "policy (TD3)" "PID nominal" "PID payload-tuned" "policy: $tmp/run/checkpoints/policy_final.pb"; do
  grep -qF "$w" "$tmp/stdout" || { cat "$tmp/stdout"; fail "the summary lacks '$w'"; }
done
for f in config.pbtxt metrics.csv eval.csv episodes.csv checkpoints/policy_final.pb checkpoints/policy_latest.pb; do
  [ -s "$tmp/run/$f" ] || fail "missing $f"
done
last_eval=$(tail -1 "$tmp/run/eval.csv" | cut -d, -f4,5)   # success_rate,mean_return
out=$("$train" --config "$tmp/run/config.pbtxt" --evaluate "$tmp/run/checkpoints/policy_final.pb")
echo "$out" | grep -q "4 trials" || fail "unexpected evaluation output: $out"
# The same protocol and seed: the same return as the run's final evaluation.
ret=$(printf '%.1f' "$(echo "$last_eval" | cut -d, -f2)")
echo "$out" | grep -q "return $ret " || fail "evaluation ($out) does not reproduce the run's final return $ret"

set +e
printf 'not a policy' > "$tmp/bad.pb"
"$train" --evaluate "$tmp/bad.pb" >"$tmp/out" 2>&1; rc=$?
[ $rc -ne 0 ] && grep -q "not a policy snapshot" "$tmp/out" || { cat "$tmp/out"; fail "corrupt checkpoint not rejected"; }
"$train" --set 'agent { batch_size: 0 }' >"$tmp/out" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "agent.batch_size: must be >= 1" "$tmp/out" || { cat "$tmp/out"; fail "bad config not rejected"; }
# Runs never mix: the same --run-dir again is refused (exit 2, nothing touched) unless
# --overwrite; with no --run-dir each run gets a fresh runs/<name>/<time> and a latest link.
before=$(md5sum "$tmp/run/metrics.csv")
"$train" --set "$small" --steps 2000 --run-dir "$tmp/run" >"$tmp/out" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "already holds a run (metrics.csv, episodes.csv, eval.csv, checkpoints/)" "$tmp/out" &&
  grep -q -- "--overwrite" "$tmp/out" || { cat "$tmp/out"; fail "a second run into the same directory was not refused"; }
[ "$(md5sum "$tmp/run/metrics.csv")" = "$before" ] || fail "the refused run changed metrics.csv"
"$train" --set "$small" --steps 1000 --run-dir "$tmp/run" --overwrite >"$tmp/out" 2>&1 || { cat "$tmp/out"; fail "--overwrite failed"; }
[ "$(tail -1 "$tmp/run/eval.csv" | cut -d, -f1)" = 1000 ] && [ "$(grep -c . "$tmp/run/eval.csv")" -eq 2 ] || { cat "$tmp/run/eval.csv"; fail "--overwrite kept the old run's evaluations"; }
"$train" --set "$small" --steps 1000 --resume "$tmp/run" --overwrite >"$tmp/out" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "exclude each other" "$tmp/out" || { cat "$tmp/out"; fail "--resume with --overwrite not refused"; }
set -e
(cd "$tmp" && "$train" --set "$small" --set 'name: "cli"' --steps 1000 2>"$tmp/log" &&
   "$train" --set "$small" --set 'name: "cli"' --steps 1000 2>>"$tmp/log") || { cat "$tmp/log"; fail "default run dirs failed"; }
[ "$(ls "$tmp/runs/cli" | grep -c '^[0-9]\{8\}-[0-9]\{6\}')" -eq 2 ] || { ls -la "$tmp/runs/cli"; fail "two default runs did not get two directories"; }
latest=$(readlink "$tmp/runs/cli/latest")
[ "$latest" = "$(ls "$tmp/runs/cli" | grep '^[0-9]' | sort | tail -1)" ] || fail "latest ($latest) is not the newest run"
[ -s "$tmp/runs/cli/latest/checkpoints/policy_final.pb" ] || fail "the latest run has no final policy"
(cd "$tmp" && "$train" --steps 2000 --resume runs/cli 2>"$tmp/log") || { cat "$tmp/log"; fail "--resume runs/cli (its latest run) failed"; }
grep -q "resumed from runs/cli/latest/checkpoints/state_" "$tmp/log" || { cat "$tmp/log"; fail "--resume runs/cli did not continue the latest run"; }
echo "learn_train_cli: all checks passed"
