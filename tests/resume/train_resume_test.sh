#!/usr/bin/env bash
# resume_train_cli: skyforge_train --resume end to end. Three runs of the same config and seed:
#   A  uninterrupted to 16k steps;
#   B  stopped at 8k (its final state checkpoint), then --resume to 16k;
#   C  killed with SIGKILL somewhere after its first state checkpoint, then --resume to 16k.
# B and C must end with A's final policy bit for bit and A's metrics/episodes/eval rows (wall
# time aside: a policy snapshot records the wall and CPU time it was taken at, eval.csv its
# wall time): CSV rows that C wrote after its last checkpoint are dropped on resume.
# Then bad resumes: corrupt, truncated, foreign files and a changed config exit 2 naming why.
#   train_resume_test.sh SKYFORGE_TRAIN [PROTOC [PROTO_DIR]]
set -uo pipefail
train="$1"
protoc="${2:-protoc}"
proto_dir="${3:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../../common/proto" && pwd)}"
tmp=$(mktemp -d)
victim=""
trap '[[ -n "$victim" ]] && kill -KILL "$victim" 2>/dev/null; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
set_cfg='agent { actor_hidden: [32, 32] critic_hidden: [32, 32] batch_size: 64 }
trainer { num_envs: 8 eval_interval_steps: 8000 eval_episodes: 5 checkpoint_interval_steps: 2000 metrics_interval_steps: 1000 keep_checkpoints: 2 }
replay { min_size_to_sample: 500 } normalization { mode: RUNNING }'
run() { "$train" --set "$set_cfg" --log-level warn "$@"; }
same_rows() {  # same_rows FILE_A FILE_B NCOLS: equal in the first NCOLS columns
  cmp -s <(cut -d, -f1-"$3" "$1") <(cut -d, -f1-"$3" "$2")
}
policy_text() {  # the snapshot as text, without the wall and CPU time it was taken at and its checksum
  # (the payload of the file's CheckpointFile envelope: field 3)
  "$protoc" -I"$proto_dir" --decode=skyforge.config.CheckpointFile skyforge/config/checkpoint.proto <"$1" >/dev/null ||
    return 1
  /usr/bin/python3 -c '
import sys
b = open(sys.argv[1], "rb").read(); i = 0
def varint():
    global i
    x = s = 0
    while True:
        c = b[i]; i += 1; x |= (c & 0x7F) << s; s += 7
        if not c & 0x80: return x
while i < len(b):
    k = varint(); f, w = k >> 3, k & 7
    if w == 0: varint()
    elif w == 5: i += 4
    elif w == 2:
        n = varint()
        if f == 3: sys.stdout.buffer.write(b[i:i + n])
        i += n
' "$1" | "$protoc" -I"$proto_dir" --decode=skyforge.config.PolicySnapshot skyforge/config/policy.proto |
    grep -v -E '^(wall_s|cpu_s|crc32c): '  # (the checksum covers the times)
}
same_policy() {  # same_policy FILE_A FILE_B: every field equal but the timing ones
  local a b
  a=$(policy_text "$1") && b=$(policy_text "$2") || fail "cannot decode $1 or $2 with $protoc"
  grep -q '^params: ' <<<"$a" || fail "decoded $1 has no params"
  [[ "$a" == "$b" ]]
}
same_evals() {  # same_evals FILE_A FILE_B: eval.csv rows equal in every column but the last, wall_s
  local header cols
  header=$(head -1 "$1")
  [[ "${header##*,}" == "wall_s" ]] || fail "eval.csv's last column is not wall_s: $header"
  cols=$(( $(tr ',' '\n' <<<"$header" | wc -l) - 1 ))
  same_rows "$1" "$2" "$cols"
}

run --steps 16000 --run-dir "$tmp/A" || fail "run A failed"
run --steps 8000 --run-dir "$tmp/B" || fail "run B failed"
[[ -f "$tmp/B/checkpoints/state_8000.ckpt" ]] || fail "no state_8000.ckpt in B: $(ls "$tmp/B/checkpoints")"
"$train" --resume "$tmp/B" --steps 16000 2>"$tmp/B.log" || { cat "$tmp/B.log"; fail "resume of B failed"; }
grep -q "resumed from .*state_8000.ckpt at 8000 env steps" "$tmp/B.log" || fail "B did not say where it resumed"
same_policy "$tmp/A/checkpoints/policy_final.pb" "$tmp/B/checkpoints/policy_final.pb" || fail "B's final policy differs from A's"
same_rows "$tmp/A/metrics.csv" "$tmp/B/metrics.csv" 11 || fail "B's metrics rows differ from A's"
cmp -s "$tmp/A/episodes.csv" "$tmp/B/episodes.csv" || fail "B's episodes differ from A's"
same_evals "$tmp/A/eval.csv" "$tmp/B/eval.csv" || fail "B's evaluations differ from A's"
n_ckpt=$(ls "$tmp/B/checkpoints"/state_*.ckpt | wc -l)
[[ $n_ckpt -eq 2 ]] || fail "keep_checkpoints 2 left $n_ckpt state files"

# C: SIGKILL mid-run, once a state checkpoint exists (and before the run ends).
# The trainer itself in the background (not the run() function: $! would be a subshell, and
# SIGKILL to it would leave the trainer running beside the resume, both writing C).
"$train" --set "$set_cfg" --log-level warn --steps 16000 --run-dir "$tmp/C" &
victim=$!
for (( i = 0; i < 600; i++ )); do
  compgen -G "$tmp/C/checkpoints/state_*.ckpt" >/dev/null && break
  sleep 0.02
done
# Past the checkpoint (a metrics row beyond 3000 steps), so the kill lands between checkpoints.
for (( i = 0; i < 600; i++ )); do
  [[ $(awk -F, 'NR > 1 && $1 >= 3000' "$tmp/C/metrics.csv" 2>/dev/null | wc -l) -gt 0 ]] && break
  kill -0 "$victim" 2>/dev/null || break
  sleep 0.02
done
kill -KILL "$victim" 2>/dev/null; wait "$victim" 2>/dev/null; rc=$?; victim=""
[[ $rc -eq 137 ]] || fail "run C ended before it could be killed (status $rc): make it longer"
pgrep -f -- "--run-dir $tmp/C" >/dev/null && fail "a trainer of run C still runs after the SIGKILL"
killed_at=$(ls "$tmp/C/checkpoints"/state_*.ckpt | sed 's/.*state_\([0-9]*\).ckpt/\1/' | sort -n | tail -1)
"$train" --resume "$tmp/C" --steps 16000 2>"$tmp/C.log" || { cat "$tmp/C.log"; fail "resume of C failed"; }
same_policy "$tmp/A/checkpoints/policy_final.pb" "$tmp/C/checkpoints/policy_final.pb" || fail "C's final policy differs from A's"
same_rows "$tmp/A/metrics.csv" "$tmp/C/metrics.csv" 11 || fail "C's metrics rows differ from A's (duplicates after the kill?)"
cmp -s "$tmp/A/episodes.csv" "$tmp/C/episodes.csv" || fail "C's episodes differ from A's"

# Bad resumes: exit 2 and a message naming the problem.
expect_refused() {  # expect_refused WHY ARGS...
  local why="$1"; shift
  "$train" "$@" >"$tmp/out" 2>&1; local rc=$?
  [[ $rc -eq 2 ]] && grep -q -- "$why" "$tmp/out" || { cat "$tmp/out"; fail "expected exit 2 with '$why', got $rc"; }
}
ck="$tmp/A/checkpoints/state_16000.ckpt"
cp "$ck" "$tmp/flipped.ckpt"
printf '\x5a' | dd of="$tmp/flipped.ckpt" bs=1 seek=$(( $(stat -c %s "$ck") / 2 )) conv=notrunc status=none
expect_refused "checksum mismatch" --resume "$tmp/flipped.ckpt"
head -c 1000 "$ck" > "$tmp/truncated.ckpt"
expect_refused "not a Skyforge checkpoint" --resume "$tmp/truncated.ckpt"
expect_refused "a 'policy' checkpoint, expected a 'trainer' one" --resume "$tmp/A/checkpoints/policy_final.pb"
expect_refused "no such checkpoint file or run directory" --resume "$tmp/missing"
mkdir "$tmp/empty"
expect_refused "no state_<n>.ckpt checkpoint" --resume "$tmp/empty"
expect_refused "different config.*actor_lr" --resume "$ck" --set 'agent { actor_lr: 0.5 }'
echo "resume_train_cli: exact after stop and after SIGKILL at ${killed_at} steps; bad checkpoints refused"
