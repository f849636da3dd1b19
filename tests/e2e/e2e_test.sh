#!/usr/bin/env bash
# e2e_distributed: the whole distributed system as separate processes on an isolated DDS domain,
# started by deploy/launch.sh: replay, learner, two actors and the monitor. Checks that
# transitions arrive and the learner updates, that every actor's policy version increases and a
# curriculum stage change reaches every actor, that the monitor saw every process, and that
# SIGINT to the launcher stops everything cleanly: exit 130, no process of this domain left,
# no new shared-memory files.
#   e2e_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/run_lib.sh"
setup_run 0

# Curriculum that promotes at every evaluation whatever its outcome (the Skyforge arm's gate: the
# learner's periodic test-protocol evaluations, every 5000 steps here): stage changes happen
# within seconds. A small run so the test takes well under a minute.
sets=(--set 'curriculum { enabled: true gate: EVALUATION promote_evals: 1 promote_success_rate: 0 }'
      --set 'trainer { num_envs: 8 total_steps: 400000 eval_interval_steps: 5000 eval_episodes: 2 checkpoint_interval_steps: 20000 }'
      --set 'distributed { weights_every_updates: 50 stats_period_s: 0.25 }')
# A background job of a script starts with SIGINT ignored; restore it as a terminal would have it.
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/waypoints.pbtxt" --actors 2 --domain "$domain" \
  --run-dir "$run" "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!

ready() {  # both actors at stage >= 1 with policy versions that moved, learner updating
  local a="$run/monitor/actors.csv" l="$run/monitor/learner.csv"
  [[ -s "$a" && -s "$l" ]] || return 1
  local ci cs cv cu
  ci=$(col "$a" actor_id); cs=$(col "$a" stage); cv=$(col "$a" policy_version); cu=$(col "$l" updates)
  [[ -n "$ci" && -n "$cs" && -n "$cv" && -n "$cu" ]] || return 1
  awk -F, -v ci="$ci" -v cs="$cs" -v cv="$cv" 'NR > 1 {
      id = $ci; if (!(id in lo) || $cv < lo[id]) lo[id] = $cv; if ($cv > hi[id]) hi[id] = $cv; if ($cs > st[id]) st[id] = $cs }
    END { ok = 0; for (id in lo) if (hi[id] > lo[id] && st[id] >= 1) ok++; exit !(ok >= 2) }' "$a" || return 1
  awk -F, -v cu="$cu" 'NR > 1 && $cu > 500 { found = 1 } END { exit !found }' "$l"
}
for (( i = 0; i < 240; i++ )); do
  ready && break
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(cat "$tmp/launch.log")"
  sleep 0.5
done
ready || fail "within 120 s: actors did not both see a stage change and new weights, or the learner did not update"
echo "ready after $(( i / 2 )) s"

kill -INT "$launcher_pid"
wait "$launcher_pid"; rc=$?
launcher_pid=""
cat "$tmp/launch.log" | grep -v '\[info\] step' | tail -n 5
[[ $rc -eq 130 ]] || fail "launcher exit status $rc after SIGINT, expected 130"
grep -q "every process stopped" "$tmp/launch.log" || fail "launcher did not report a clean stop"

# No process of this run is left (only this domain's processes are looked at).
left=$(left_processes)
[[ -z "$left" ]] || fail "processes left: $left"
for f in replay learner actor_0 actor_1 monitor; do
  grep -q -i "killing" "$tmp/launch.log" && fail "launcher had to SIGKILL a process"
  [[ -s "$run/logs/$f.log" ]] || fail "no log for $f"
done
grep -q "replay server stopping" "$run/logs/replay.log" || fail "replay did not stop cleanly"
grep -q "actor 0 stopping" "$run/logs/actor_0.log" || fail "actor 0 did not stop cleanly"
grep -q "actor 1 stopping" "$run/logs/actor_1.log" || fail "actor 1 did not stop cleanly"
grep -q "interrupted: writing the final checkpoint" "$run/logs/learner.log" || fail "learner did not stop cleanly"
[[ -s "$run/checkpoints/policy_final.pb" && -s "$run/metrics.csv" && -s "$run/episodes.csv" ]] || fail "run directory incomplete"
# The end-of-run summary (final evaluation beside both PIDs on the same trials) and the policy.
for w in "final evaluation:" "policy (TD3)" "PID nominal" "PID payload-tuned" "policy: $run/checkpoints/policy_final.pb"; do
  grep -qF "$w" "$tmp/launch.log" || fail "the launcher's output lacks the summary line '$w'"
done
# Progress lines with percentage and ETA, and a policy lag of a few versions (measured when an
# actor's stats arrive, not a stats period later).
grep -q "\[info\] step .*(.*%).*lag [0-9]* | .* ETA " "$run/logs/learner.log" || fail "no progress line with % and ETA"
lag=$(grep -o "lag [0-9]*" "$run/logs/learner.log" | tail -1 | cut -d' ' -f2)
[[ -n "$lag" && $lag -lt 200 ]] || fail "policy lag $lag in the progress line (weights every 50 updates)"

# Transitions arrived and were stored; nothing rejected.
r="$run/monitor/replay.csv"
ins=$(awk -F, -v c="$(col "$r" inserted)" 'NR > 1 && $c > m { m = $c } END { print m + 0 }' "$r")
rej=$(awk -F, -v c="$(col "$r" rejected)" 'NR > 1 && $c > m { m = $c } END { print m + 0 }' "$r")
[[ $ins -gt 1000 ]] || fail "replay inserted only $ins transitions"
[[ $rej -eq 0 ]] || fail "replay rejected $rej messages"
# The monitor saw every process.
for p in skyforge_replay skyforge_learner skyforge_actor_0 skyforge_actor_1; do
  grep -q "$p" "$run/monitor/participants.csv" || fail "monitor did not discover $p"
done
grep -q "monitor: participants=" "$run/logs/monitor.log" || fail "monitor did not stop cleanly"
# Stage changes reached every actor (actor logs), weights versions increased (checked above).
for a in 0 1; do grep -q "actor $a: stage [1-9]" "$run/logs/actor_$a.log" || fail "actor $a never changed stage"; done

ls /dev/shm > "$tmp/shm_after"
new=$(comm -13 <(sort "$tmp/shm_before") <(sort "$tmp/shm_after") | grep -E 'fastrtps|_mutex' || true)
[[ -z "$new" ]] || fail "shared-memory files left behind: $new"
echo "PASS: $ins transitions stored, stage changes and new weights seen by both actors, clean shutdown"
