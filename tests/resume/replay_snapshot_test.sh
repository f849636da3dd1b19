#!/usr/bin/env bash
# resume_replay_snapshot: skyforge_replay's snapshots through the real process, on an isolated
# domain. A replay fed by a --bench-transport actor writes streamed snapshots; a restart under
# the same config reloads the newest (its transitions and counts); a restart under a config
# that changes what the snapshot means (agent.batch_size, schedule.epochs) is refused with exit
# status 2 naming the field and --fresh, and --fresh then starts empty; a corrupt newest
# snapshot is skipped for the one before it.
#   replay_snapshot_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/run_lib.sh"
setup_run 97
snap="$tmp/snap"
common=(--domain "$domain" --qos "$src/deploy/qos/skyforge_qos.xml" --config "$src/deploy/configs/td3_small.pbtxt"
        --set 'distributed { envs_per_actor: 64 steps_per_batch: 1 actor_window: 16 max_update_backlog: 0 replay_snapshot_period_s: 0.5 }'
        --set 'replay { capacity: 200000 }')
replay_pid=""
trap '[[ -n "$replay_pid" ]] && kill -KILL "$replay_pid" 2>/dev/null; cleanup' EXIT

# 1. Fill it for 4 s (synthetic transitions), stop it cleanly: a final snapshot.
"$bin/replay/skyforge_replay" "${common[@]}" --snapshot-dir "$snap" > "$tmp/r1.log" 2>&1 &
replay_pid=$!
"$bin/actor/skyforge_actor" "${common[@]}" --actor-id 0 --bench-transport --duration 4 --log-level warn > "$tmp/a1.log" 2>&1 ||
  fail "the bench actor failed: $(tail -3 "$tmp/a1.log")"
kill -INT "$replay_pid"; wait "$replay_pid"; rc=$?; replay_pid=""
[[ $rc -eq 0 || $rc -eq 130 ]] || fail "replay exit status $rc: $(tail -3 "$tmp/r1.log")"
stored=$(grep -o 'stopping: [0-9]* transitions stored' "$tmp/r1.log" | awk '{print $2}')
[[ -n "$stored" && $stored -gt 1000 ]] || fail "the replay stored '$stored' transitions: $(tail -3 "$tmp/r1.log")"
newest=$(ls "$snap"/replay_*.ckpt | sort -t_ -k2 -n | tail -1)
count=$(ls "$snap"/replay_*.ckpt | wc -l)
echo "stored $stored transitions; $count snapshots, newest $(basename "$newest") ($(stat -c %s "$newest") bytes)"

# 2. The same config: the newest is reloaded, with all of it.
"$bin/replay/skyforge_replay" "${common[@]}" --snapshot-dir "$snap" --duration 1 > "$tmp/r2.log" 2>&1 ||
  fail "the restart under the same config failed: $(tail -3 "$tmp/r2.log")"
held=$(( stored < 200000 ? stored : 200000 ))  # the ring keeps the newest `capacity`
grep -q "reloaded $newest ($held transitions, $stored inserted in all" "$tmp/r2.log" ||
  fail "not reloaded whole: $(grep reloaded "$tmp/r2.log")"

# 3. Another batch size or epochs: refused (exit 2), the reason named; nothing is changed.
for s in 'agent { batch_size: 64 }' 'schedule { epochs: 5 }'; do
  "$bin/replay/skyforge_replay" "${common[@]}" --set "$s" --snapshot-dir "$snap" --duration 1 > "$tmp/r3.log" 2>&1
  rc=$?
  [[ $rc -eq 2 ]] || fail "a snapshot was reloaded under '$s' (exit $rc): $(tail -2 "$tmp/r3.log")"
  field=$(awk '{print $1}' <<<"$s")
  grep -q -- "--fresh" "$tmp/r3.log" && grep -q "different config" "$tmp/r3.log" ||
    fail "the refusal under '$s' does not say why: $(tail -2 "$tmp/r3.log")"
  echo "under '$s': $(grep -o 'different config.*' "$tmp/r3.log" | head -c 160)"
done
[[ $(ls "$snap"/replay_*.ckpt | wc -l) -eq $count ]] || fail "a refused start changed the snapshots"

# 4. A corrupt newest snapshot: the one before it is reloaded, with a message.
if [[ $count -ge 2 ]]; then
  printf '\x01' | dd of="$newest" bs=1 seek=$(( $(stat -c %s "$newest") / 2 )) conv=notrunc status=none
  "$bin/replay/skyforge_replay" "${common[@]}" --snapshot-dir "$snap" --duration 1 > "$tmp/r4.log" 2>&1 ||
    fail "a corrupt newest snapshot stopped the replay: $(tail -3 "$tmp/r4.log")"
  grep -q "cannot reload $newest" "$tmp/r4.log" && grep -q "reloaded " "$tmp/r4.log" ||
    fail "no fallback to the previous snapshot: $(grep -E 'reload' "$tmp/r4.log")"
fi

# 5. --fresh: starts empty under the changed config.
"$bin/replay/skyforge_replay" "${common[@]}" --set 'agent { batch_size: 64 }' --snapshot-dir "$snap" --fresh --duration 1 \
  > "$tmp/r5.log" 2>&1 || fail "--fresh under a changed config failed: $(tail -3 "$tmp/r5.log")"
grep -q "reloaded" "$tmp/r5.log" && fail "--fresh reloaded a snapshot"
remove_new_shm
echo "PASS"
