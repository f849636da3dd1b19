#!/usr/bin/env bash
# Faults of the distributed run (deploy/launch.sh: replay, learner, 2 actors, monitor on an
# isolated domain), one per mode:
#   learner  kill -9 the learner. The actors keep flying their last policy (KEEP_FLYING, the
#            default) once the replay has not heard it for the liveness timeout; the launcher
#            restarts the learner (after 5 s here) with --resume from its newest
#            checkpoint (written every second here); it resumes at the checkpoint's update
#            count, the actors take the new instance's weights and training continues.
#   replay   kill -9 the replay server. The launcher restarts it; it reloads its newest
#            snapshot (every second here); actors see the new instance, resend every batch they
#            kept that the snapshot does not hold (they keep each until a snapshot on disk has
#            it), and publish again; the learner is served again; nothing is done by hand.
#            Nothing acknowledged is lost: the new replay's sequence of every actor has no
#            hole (ReplayStats.lost_batches 0) once it is past the kill point.
#   pause    as learner, with distributed.on_learner_loss: PAUSE: the actors stop stepping
#            once the learner is silent for the liveness timeout, and go on when it is back.
#   silent   SIGSTOP an actor: the learner reports it silent within the liveness timeout (3 s)
#            and the monitor's learner stats count it; after SIGCONT it is reported back.
#   watchdog SIGSTOP the learner and leave it stopped: alive, but no stats and no updates. The
#            launcher's watchdog (--watchdog 6 here) reports it and restarts it (SIGKILL, then
#            --resume); training goes on.
# Prints detection time, recovery time and what was lost (updates or transitions).
#   process_kill_test.sh BIN_DIR SOURCE_DIR MODE
set -uo pipefail
bin="$1" src="$2" mode="$3"
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/run_lib.sh"
case "$mode" in learner) setup_run 31 ;; replay) setup_run 47 ;; silent) setup_run 59 ;; pause) setup_run 71 ;; watchdog) setup_run 89 ;; *) echo "mode?"; exit 2 ;; esac
now_ms() { date +%s%3N; }
pid_of() {  # the running skyforge_$1 of this domain (with --actor-id $2 for an actor)
  local pat="skyforge_$1\x00.*--domain\x00${domain}\x00"
  [[ -n "${2:-}" ]] && pat="$pat.*--actor-id\x00$2\x00"
  grep -l -a -P "$pat" /proc/[0-9]*/cmdline 2>/dev/null | head -1 | cut -d/ -f3
}
after_restart() { sed -n '/--- restarted by launch.sh/,$p' "$run/logs/$1.log"; }
restarted_says() { after_restart "$1" | grep -q -- "$2"; }
wait_for() {  # wait_for SECONDS CMD...: poll CMD every 50 ms
  local deadline=$(( $(now_ms) + $1 * 1000 )); shift
  while [[ $(now_ms) -lt $deadline ]]; do "$@" && return 0; sleep 0.05; done
  return 1
}
stopped_pid=""
trap '[[ -n "$stopped_pid" ]] && kill -CONT "$stopped_pid" 2>/dev/null; cleanup' EXIT

sets=(--set 'trainer { total_steps: 100000000 eval_interval_steps: 0 checkpoint_interval_steps: 0 }'
      --set 'distributed { weights_every_updates: 50 stats_period_s: 0.25 learner_checkpoint_period_s: 1 replay_snapshot_period_s: 1 }')
# The learner stays away 5 s (longer than the 3 s liveness timeout) so that the actors must
# fly on without it; the other faults are restarted at once.
delay=0
[[ "$mode" == learner || "$mode" == pause ]] && delay=5
[[ "$mode" == pause ]] && sets+=(--set 'distributed { on_learner_loss: PAUSE }')
watchdog=300
[[ "$mode" == watchdog ]] && watchdog=6
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" \
  --actors 2 --domain "$domain" --run-dir "$run" --restart-delay "$delay" --watchdog "$watchdog" "${sets[@]}" \
  > "$tmp/launch.log" 2>&1 &
launcher_pid=$!

# A learner checkpoint with updates in it (learner_0.ckpt is written before the replay has
# learning_starts transitions; killing then would resume at 0 updates, which proves nothing).
training() {
  [[ -s "$run/monitor/learner.csv" && -s "$run/monitor/replay.csv" ]] &&
    [[ $(max_of "$run/monitor/learner.csv" updates) -gt 1500 ]] &&
    compgen -G "$run/checkpoints/learner_[1-9]*.ckpt" >/dev/null && compgen -G "$run/replay/replay_*.ckpt" >/dev/null &&
    grep -q "actor 1: first policy" "$run/logs/actor_1.log" 2>/dev/null
}
wait_for 150 training || fail "training did not start (launcher: $(tail -3 "$tmp/launch.log"))"
actor_steps() { max_of "$run/monitor/actors.csv" env_steps; }

case "$mode" in
learner)
  victim=$(pid_of learner)
  silent_before=$(grep -c "replay: no sample request from a learner" "$run/logs/replay.log")
  upd_kill=$(max_of "$run/monitor/learner.csv" updates)
  steps_kill=$(actor_steps)
  t_kill=$(now_ms); kill -KILL "$victim"
  wait_for 10 grep -q "learner exited with status 137; restarting it .* with --resume" "$tmp/launch.log" ||
    fail "the launcher did not restart the learner with --resume"
  t_detect=$(now_ms)
  # While it is away the replay notices (no sample requests for 3 s) and lets the actors fly on.
  [[ $silent_before -eq 0 ]] || fail "the replay called the learner silent $silent_before times while it was there"
  wait_for 10 grep -q "replay: no sample request from a learner" "$run/logs/replay.log" ||
    fail "the replay did not notice the learner was gone"
  t_noticed=$(now_ms)
  steps_noticed=$(actor_steps)
  wait_for 30 restarted_says learner "resumed from" ||
    fail "the restarted learner did not resume: $(after_restart learner | tail -5)"
  t_resumed=$(now_ms)
  steps_back=$(actor_steps)
  [[ $steps_back -gt $steps_noticed ]] || fail "actors did not fly on without the learner ($steps_noticed -> $steps_back env steps)"
  resumed_upd=$(after_restart learner | grep -o "resumed from [^:]*: [0-9]* updates" | awk '{print $(NF-1)}')
  [[ -n "$resumed_upd" && "$resumed_upd" -gt 0 ]] || fail "resumed at '$resumed_upd' updates"
  # Actors kept flying while it was away, then took the new instance's weights.
  wait_for 20 grep -q "actor 0: weights from a new learner instance" "$run/logs/actor_0.log" ||
    fail "actor 0 never took the restarted learner's weights"
  t_recover=$(now_ms)
  steps_after=$(actor_steps)
  wait_for 30 above "$run/monitor/learner.csv" updates "$(( upd_kill + 1000 ))" ||
    fail "training did not continue past $upd_kill updates"
  lost=$(( upd_kill > resumed_upd ? upd_kill - resumed_upd : 0 ))
  echo "learner kill: detection $(( t_detect - t_kill )) ms; the replay let the actors fly on after" \
       "$(( t_noticed - t_kill )) ms (the actors' largest env-step count $steps_noticed -> $steps_back while the" \
       "learner was away); restarted after the 5 s delay, resumed from its checkpoint $(( t_resumed - t_kill )) ms," \
       "actors on the new learner's weights $(( t_recover - t_kill )) ms after the kill;" \
       "updates redone (since the checkpoint, at most 1 s of training): about $lost of $upd_kill"
  ;;
replay)
  victim=$(pid_of replay)
  ins_kill=$(max_of "$run/monitor/replay.csv" inserted)
  upd_kill=$(max_of "$run/monitor/learner.csv" updates)
  t_kill=$(now_ms); kill -KILL "$victim"
  wait_for 10 grep -q "replay exited with status 137; restarting it" "$tmp/launch.log" || fail "the launcher did not restart the replay"
  t_detect=$(now_ms)
  wait_for 30 restarted_says replay "replay: reloaded" ||
    fail "the restarted replay did not reload a snapshot: $(after_restart replay | tail -5)"
  t_reloaded=$(now_ms)
  restored=$(after_restart replay | grep -o "[0-9]* inserted in all" | awk '{print $1}')
  wait_for 30 grep -q "actor 1: replay restarted" "$run/logs/actor_1.log" || fail "actor 1 did not see the new replay"
  # Inserting again past the kill and the learner served again.
  wait_for 40 above "$run/monitor/replay.csv" inserted "$(( ins_kill + 5000 ))" ||
    fail "the replay did not get past $ins_kill inserted transitions"
  t_recover=$(now_ms)
  wait_for 30 above "$run/monitor/learner.csv" updates "$(( upd_kill + 500 ))" ||
    fail "the learner was not served again after the replay restart"
  # Every actor resent what the snapshot lacked: no hole in any actor's sequence, none given up.
  last_row() { tail -n 1 "$1" | cut -d, -f"$(col "$1" "$2")"; }
  lost=$(last_row "$run/monitor/replay.csv" lost_batches)
  dup=$(last_row "$run/monitor/replay.csv" duplicate_batches)
  resent=$(grep -h -o "resending [0-9]* kept batches" "$run"/logs/actor_*.log | awk '{s += $2} END {print s + 0}')
  unprotected=$(max_of "$run/monitor/actors.csv" unprotected_batches)
  [[ "$lost" == 0 ]] || fail "the restarted replay misses $lost acknowledged batches (ReplayStats.lost_batches)"
  [[ "$unprotected" == 0 ]] || fail "an actor dropped $unprotected batches before a snapshot had them"
  grep -q "resending" "$run/logs/actor_0.log" && grep -q "resending" "$run/logs/actor_1.log" ||
    fail "an actor did not resend after the restart"
  echo "replay kill: detection $(( t_detect - t_kill )) ms, snapshot reloaded $(( t_reloaded - t_kill )) ms," \
       "inserting past the kill point again $(( t_recover - t_kill )) ms after it;" \
       "${restored} transitions restored (of >= ${ins_kill} stored at the kill), $resent batches resent by the actors" \
       "($dup already held, dropped); acknowledged batches lost: $lost"
  ;;
pause)
  victim=$(pid_of learner)
  t_kill=$(now_ms); kill -KILL "$victim"
  wait_for 10 grep -q "actor 0: no learner heard for .*pausing until it is back" "$run/logs/actor_0.log" ||
    fail "actor 0 did not pause without the learner"
  t_paused=$(now_ms)
  # A batch in progress is finished and the stats catch up: wait until two stats rows (0.25 s
  # apart) agree, then watch for 1.5 s that nothing moves (a window: absence can only be watched).
  steps_paused=$(actor_steps)
  for (( i = 0; i < 40; i++ )); do
    sleep 0.3
    [[ $(actor_steps) -eq $steps_paused ]] && break
    steps_paused=$(actor_steps)
  done
  sleep 1.5
  steps_later=$(actor_steps)
  [[ $steps_later -eq $steps_paused ]] || fail "actors kept stepping while paused ($steps_paused -> $steps_later)"
  wait_for 30 grep -q "actor 0: learner back" "$run/logs/actor_0.log" || fail "actor 0 did not see the learner back"
  t_back=$(now_ms)
  wait_for 20 above "$run/monitor/actors.csv" env_steps "$steps_later" ||
    fail "actors did not fly again after the learner came back"
  echo "learner kill with PAUSE: actors paused $(( t_paused - t_kill )) ms after the kill (held at $steps_paused env steps)," \
       "flew again after the restarted learner was heard $(( t_back - t_kill )) ms after the kill"
  ;;
silent)
  victim=$(pid_of actor 1)
  t_stop=$(now_ms); kill -STOP "$victim"; stopped_pid=$victim
  wait_for 10 grep -q "liveness: actor 1 silent" "$run/logs/learner.log" || fail "the learner did not report actor 1 silent"
  t_detect=$(now_ms)
  wait_for 5 above "$run/monitor/learner.csv" actors_silent 0 ||
    fail "the learner's stats never counted a silent actor"
  kill -CONT "$victim"; stopped_pid=""
  t_cont=$(now_ms)
  wait_for 10 grep -q "liveness: actor 1 back" "$run/logs/learner.log" || fail "the learner did not report actor 1 back"
  t_back=$(now_ms)
  echo "silent actor: reported by the learner $(( t_detect - t_stop )) ms after SIGSTOP (timeout 3 s)," \
       "back $(( t_back - t_cont )) ms after SIGCONT"
  ;;
watchdog)
  victim=$(pid_of learner)
  upd_stop=$(max_of "$run/monitor/learner.csv" updates)
  t_stop=$(now_ms); kill -STOP "$victim"; stopped_pid=$victim
  wait_for 20 grep -q "watchdog: no learner stats for [0-9]* s; restarting the learner" "$tmp/launch.log" ||
    fail "the watchdog did not restart the stopped learner: $(tail -3 "$tmp/launch.log")"
  t_detect=$(now_ms); stopped_pid=""
  wait_for 10 grep -q "learner exited with status 137; restarting it .* with --resume" "$tmp/launch.log" ||
    fail "the stopped learner was not restarted with --resume"
  wait_for 30 restarted_says learner "resumed from" || fail "the restarted learner did not resume"
  wait_for 30 above "$run/monitor/learner.csv" updates "$(( upd_stop + 1000 ))" ||
    fail "training did not go on past $upd_stop updates"
  t_back=$(now_ms)
  echo "stopped learner: the watchdog (6 s) restarted it $(( t_detect - t_stop )) ms after SIGSTOP;" \
       "updates past the stop again $(( t_back - t_stop )) ms after it"
  ;;
esac

rej=$(max_of "$run/monitor/replay.csv" rejected)
[[ $rej -eq 0 ]] || fail "replay rejected $rej messages"
stop_run_killed
echo "PASS"
