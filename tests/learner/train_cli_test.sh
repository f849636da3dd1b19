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
"$train" --set "$small" --steps 2000 --run-dir "$tmp/run" 2>"$tmp/log" || { cat "$tmp/log"; fail "training failed"; }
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
set -e
echo "learn_train_cli: all checks passed"
