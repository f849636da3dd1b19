#!/usr/bin/env bash
# fault_chaos: a distributed run (deploy/launch.sh, td3_small, 2 actors, watchdog 15 s) through
# a seeded random plan of 10 faults, one every 3-6 s once training has begun: SIGKILL of the
# replay, the learner and the monitor twice each, of each actor once, a second actor kill, and
# a 4 s SIGSTOP of the replay. Then it must:
#   - finish by itself (the launcher's exit status 0, the learner at trainer.total_steps);
#   - never go more than 30 s without a learner update once updates began;
#   - count env steps once: the learner's final count agrees with the steps the actors'
#     incarnations reported (the monitor's actors.csv: each (actor, instance)'s last count,
#     summed) within what the last 0.25 s stats period of each killed actor may hide;
#   - learn as much per transition as an unfaulted run: the learner's updates >= 90 % of what
#     the replay's schedule asked for over the transitions flown;
#   - lose no acknowledged transition (ReplayStats.lost_batches 0);
#   - keep the monitor's history (one restart marker per monitor kill, rows from before);
#   - leave no shared-memory file behind (the launcher's own clean-up, not this script's).
# Prints one line per fault (detection by the launcher, time until updates move again) and the
# totals.   chaos_test.sh BIN_DIR SOURCE_DIR [SEED]   (SKYFORGE_CHAOS_SEED also sets the seed)
set -uo pipefail
bin="$1" src="$2" seed="${3:-${SKYFORGE_CHAOS_SEED:-1}}"
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/run_lib.sh"
setup_run 83
now_ms() { date +%s%3N; }
pid_of() {  # the running skyforge_$1 of this domain (with --actor-id $2 for an actor)
  local pat="skyforge_$1\x00.*--domain\x00${domain}\x00"
  [[ -n "${2:-}" ]] && pat="$pat.*--actor-id\x00$2\x00"
  grep -l -a -P "$pat" /proc/[0-9]*/cmdline 2>/dev/null | head -1 | cut -d/ -f3
}
stopped_pid=""
trap '[[ -n "$stopped_pid" ]] && kill -CONT "$stopped_pid" 2>/dev/null; cleanup' EXIT

total=300000
sets=(--set "trainer { total_steps: $total eval_interval_steps: 0 checkpoint_interval_steps: 0 }"
      --set 'distributed { stats_period_s: 0.25 learner_checkpoint_period_s: 1 replay_snapshot_period_s: 1 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" \
  --actors 2 --domain "$domain" --run-dir "$run" --watchdog 15 --max-restarts 20 "${sets[@]}" \
  > "$tmp/launch.log" 2>&1 &
launcher_pid=$!
t_start=$(now_ms)

# Updates over time: the longest stretch without a new update once they began.
last_upd=0 t_last_upd=0 max_gap=0
watch_updates() {
  local u t; u=$(max_of "$run/monitor/learner.csv" updates 2>/dev/null) t=$(now_ms)
  [[ "$u" =~ ^[0-9]+$ ]] || return 0  # a row being written as it was read
  if [[ $u -gt $last_upd ]]; then
    [[ $t_last_upd -gt 0 && $(( t - t_last_upd )) -gt $max_gap ]] && max_gap=$(( t - t_last_upd ))
    last_upd=$u t_last_upd=$t
  fi
}
idle() {  # idle MS: watch the updates meanwhile
  local until=$(( $(now_ms) + $1 ))
  while [[ $(now_ms) -lt $until ]]; do watch_updates; sleep 0.25; done
}
for (( i = 0; i < 600 && last_upd < 300; i++ )); do
  kill -0 "$launcher_pid" 2>/dev/null || fail "the run ended before training began: $(tail -3 "$tmp/launch.log")"
  idle 250
done
[[ $last_upd -ge 300 ]] || fail "training did not begin in 150 s"
compgen -G "$run/checkpoints/learner_[1-9]*.ckpt" >/dev/null || idle 2000

# The plan: a seeded shuffle of the faults (bash's RANDOM is deterministic once seeded).
RANDOM=$seed
plan=(kill:replay kill:replay kill:learner kill:learner kill:monitor kill:monitor kill:actor:0 kill:actor:1
      kill:actor:$(( RANDOM % 2 )) stop:replay)
for (( i = ${#plan[@]} - 1; i > 0; i-- )); do
  j=$(( RANDOM % (i + 1) )); x=${plan[$i]}; plan[$i]=${plan[$j]}; plan[$j]=$x
done
echo "chaos seed $seed: ${plan[*]}"
learner_past() {  # learner_past UPDATES T0_MS NEW: the last learner row is past UPDATES (NEW=1: from a learner up since T0)
  local f="$run/monitor/learner.csv" row u up
  row=$(tail -n 1 "$f") u=$(cut -d, -f"$(col "$f" updates)" <<<"$row") up=$(cut -d, -f"$(col "$f" uptime_s)" <<<"$row")
  [[ "$u" =~ ^[0-9]+$ && "$up" =~ ^[0-9.]+$ && $u -gt $1 ]] || return 1
  [[ $3 -eq 0 ]] || awk -v up="$up" -v s="$(( $(now_ms) - $2 ))" 'BEGIN { exit !(up * 1000 < s) }'
}
restarts_of() { grep -c "launch.sh: $1 exited with status" "$tmp/launch.log"; }
report=() monitor_kills=0
for f in "${plan[@]}"; do
  idle $(( (3 + RANDOM % 4) * 1000 ))
  IFS=: read -r what role id <<<"$f"
  name="$role${id:+_$id}"
  pid=""
  for (( k = 0; k < 40; k++ )); do pid=$(pid_of "$role" "$id"); [[ -n "$pid" ]] && break; idle 250; done
  kill -0 "$launcher_pid" 2>/dev/null || fail "the run finished before the faults did (make trainer.total_steps larger)"
  [[ -n "$pid" ]] || fail "no running $name to fault"
  upd0=$last_upd before=$(restarts_of "$name") t0=$(now_ms) detect="-"
  if [[ $what == stop ]]; then
    kill -STOP "$pid"; stopped_pid=$pid
    idle 4000
    kill -CONT "$pid"; stopped_pid=""
  else
    kill -KILL "$pid"
    [[ $role == monitor ]] && monitor_kills=$(( monitor_kills + 1 ))
    for (( k = 0; k < 100; k++ )); do
      [[ $(restarts_of "$name") -gt $before ]] && { detect="$(( $(now_ms) - t0 )) ms"; break; }
      idle 100
    done
    [[ "$detect" != "-" ]] || fail "the launcher did not restart $name within 10 s"
  fi
  # Updates moving again past the count at the fault, by a learner that was up after it (a
  # killed learner resumes below that count; its predecessor's last rows do not count).
  back="-"
  for (( k = 0; k < 240; k++ )); do
    learner_past "$upd0" "$t0" "$([[ $role == learner ]] && echo 1 || echo 0)" && { back="$(( $(now_ms) - t0 )) ms"; break; }
    kill -0 "$launcher_pid" 2>/dev/null || { back="(run ended)"; break; }
    idle 250
  done
  report+=("$(printf '%-14s detected %-9s updates past %6d again after %s' "$what $name" "$detect" "$upd0" "$back")")
done

# The run finishes by itself.
deadline=$(( $(now_ms) + 150000 ))
while kill -0 "$launcher_pid" 2>/dev/null && [[ $(now_ms) -lt $deadline ]]; do idle 500; done
kill -0 "$launcher_pid" 2>/dev/null && fail "the run did not finish within 150 s of the last fault (updates $last_upd)"
wait "$launcher_pid"; rc=$?; launcher_pid=""
elapsed=$(( ($(now_ms) - t_start) / 1000 ))
printf '  %s\n' "${report[@]}"
watchdog_restarts=$(grep -c "watchdog:" "$tmp/launch.log")
grep "watchdog:" "$tmp/launch.log"
[[ $rc -eq 0 ]] || fail "launcher exit status $rc (expected 0): $(tail -5 "$tmp/launch.log")"
[[ $max_gap -le 30000 ]] || fail "$max_gap ms without an update"

# Steps counted once: the learner's final count against the actors' own.
learner_steps=$(grep -o "done: [0-9]* env steps" "$run/logs/learner.log" | tail -1 | awk '{print $2}')
[[ -n "$learner_steps" ]] || fail "the learner did not finish (no 'done:' line)"
a_id=$(col "$run/monitor/actors.csv" actor_id) a_inst=$(col "$run/monitor/actors.csv" instance)
a_steps=$(col "$run/monitor/actors.csv" env_steps)
[[ -n "$a_id" && -n "$a_inst" && -n "$a_steps" ]] || fail "actors.csv lacks actor_id, instance or env_steps"
flown=$(awk -F, -v i="$a_id" -v n="$a_inst" -v s="$a_steps" \
  'NR > 1 && NF > s { k = $i "/" $n; if ($s + 0 > m[k]) m[k] = $s + 0 } END { for (k in m) t += m[k]; print t + 0 }' \
  "$run/monitor/actors.csv")
actor_kills=$(printf '%s\n' "${plan[@]}" | grep -c "kill:actor")
slack=$(( (actor_kills + 2) * 1500 ))  # each killed or final incarnation: <= one stats period unseen
diff=$(( learner_steps > flown ? learner_steps - flown : flown - learner_steps ))
echo "env steps: learner $learner_steps, actors' incarnations $flown (difference $diff, bound $slack)"
[[ $learner_steps -ge $total ]] || fail "the learner stopped at $learner_steps env steps, before $total"
[[ $diff -le $slack ]] || fail "the learner counted $learner_steps env steps, the actors flew $flown"

# Learning per transition: the learner's updates against what the replay's schedule asked for
# over the same transitions (what an unfaulted run does): within 10 %.
updates=$(grep -o "env steps, [0-9]* episodes, [0-9]* updates" "$run/logs/learner.log" | tail -1 | awk '{print $5}')
scheduled=$(tail -n 1 "$run/monitor/replay.csv" | cut -d, -f"$(col "$run/monitor/replay.csv" updates_scheduled)")
echo "updates: the learner's $updates, the schedule's $scheduled for the transitions flown"
[[ -n "$updates" && -n "$scheduled" && $(( updates * 10 )) -ge $(( scheduled * 9 )) ]] ||
  fail "the learner did $updates updates for $scheduled scheduled (below 90 %)"
lost=$(tail -n 1 "$run/monitor/replay.csv" | cut -d, -f"$(col "$run/monitor/replay.csv" lost_batches)")
[[ "$lost" == 0 ]] || fail "the replay lost $lost acknowledged batches"
markers=$(awk -F, '$3 == "monitor" && $4 == "restarted"' "$run/monitor/participants.csv" | wc -l)
[[ $markers -eq $monitor_kills ]] || fail "$markers monitor restart markers for $monitor_kills monitor kills"
[[ $(wc -l < "$run/monitor/actors.csv") -gt 100 ]] || fail "the monitor's actors.csv lost its history"

# No shared-memory file left (the launcher cleans up the SIGKILLed processes' files).
left=$(comm -13 <(sort "$tmp/shm_before") <(ls /dev/shm | sort) | grep -E 'fastrtps|fast_datasharing|_mutex' | tr '\n' ' ')
[[ -z "$left" ]] || fail "shared-memory files left: $left"
[[ -z "$(left_processes)" ]] || fail "processes left: $(left_processes)"
echo "chaos: 10 faults, $watchdog_restarts watchdog restarts, longest stretch without an update $max_gap ms," \
     "run finished by itself in $elapsed s"
echo "PASS"
