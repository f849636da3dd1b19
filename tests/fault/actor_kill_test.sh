#!/usr/bin/env bash
# fault_actor_kill: kill -9 an actor in the middle of a distributed run (deploy/launch.sh:
# replay, learner, 2 actors, monitor on an isolated domain). The learner and the replay must
# carry on; the launcher restarts the actor, which must rejoin with the current weights (a
# version > 0) and the current curriculum stage at once. Reports detection time (kill -> the
# launcher sees the exit), recovery time (kill -> the new actor flies the current policy) and
# the bound on transitions lost. The killed actor's shared-memory files are removed here.
#   actor_kill_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/run_lib.sh"
setup_run 13
now_ms() { date +%s%3N; }
actor_pid() {  # the running skyforge_actor of this domain with --actor-id $1
  grep -l -a -P "skyforge_actor\x00.*--domain\x00${domain}\x00.*--actor-id\x00$1\x00" /proc/[0-9]*/cmdline 2>/dev/null |
    head -1 | cut -d/ -f3
}

# Promotion on training episodes (the paper's gate), after every 5 whatever their outcome: a
# stage other than the first exists within seconds, for the restarted actor to be told.
# (The curriculum of the full task, waypoints.pbtxt: td3_small trains one stage.)
sets=(--set 'curriculum { enabled: true gate: TRAINING_EPISODES window: 5 promote_success_rate: 0 }'
      --set 'trainer { total_steps: 100000000 eval_interval_steps: 0 checkpoint_interval_steps: 0 }'
      --set 'distributed { weights_every_updates: 50 stats_period_s: 0.25 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/waypoints.pbtxt" \
  --actors 2 --domain "$domain" --run-dir "$run" "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!

# Wait until training runs: learner updating, both actors on a policy.
for (( i = 0; i < 240; i++ )); do
  if [[ -s "$run/monitor/learner.csv" && -s "$run/monitor/actors.csv" ]] &&
     [[ $(max_of "$run/monitor/learner.csv" updates) -gt 500 ]] &&
     grep -q "actor 1: first policy" "$run/logs/actor_1.log" 2>/dev/null; then break; fi
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early"
  sleep 0.5
done
victim=$(actor_pid 1)
[[ -n "$victim" ]] || fail "actor 1 not found"
ins0=$(max_of "$run/monitor/replay.csv" inserted)
upd0=$(max_of "$run/monitor/learner.csv" updates)
t_kill=$(now_ms)
kill -KILL "$victim"

# Detection: the launcher notices the exit and restarts the actor.
for (( i = 0; i < 200; i++ )); do grep -q "actor_1 exited with status 137; restarting" "$tmp/launch.log" && break; sleep 0.05; done
t_detect=$(now_ms)
grep -q "actor_1 exited with status 137; restarting" "$tmp/launch.log" || fail "the launcher did not restart actor 1"
# Recovery: the new actor 1 flies the current policy.
for (( i = 0; i < 400; i++ )); do
  sed -n '/--- restarted by launch.sh/,$p' "$run/logs/actor_1.log" | grep -q "first policy" && break
  sleep 0.05
done
t_recover=$(now_ms)
after=$(sed -n '/--- restarted by launch.sh/,$p' "$run/logs/actor_1.log")
version=$(grep -o "first policy, version [0-9]*" <<<"$after" | awk '{print $4}')
[[ -n "$version" ]] || fail "the restarted actor never received weights"
[[ "$version" -gt 0 ]] || fail "the restarted actor got version $version, not the current weights"
# It must also have the current stage (>= 1 by now), before it publishes much.
for (( i = 0; i < 40; i++ )); do
  sed -n '/--- restarted by launch.sh/,$p' "$run/logs/actor_1.log" | grep -q "actor 1: stage [1-9]" && break
  sleep 0.05
done
sed -n '/--- restarted by launch.sh/,$p' "$run/logs/actor_1.log" | grep -q "actor 1: stage [1-9]" ||
  fail "the restarted actor did not get the current stage within 2 s of its first policy"

# Learner and replay carried on through it: both move past where they were at the kill.
moved() { [[ $(max_of "$run/monitor/replay.csv" inserted) -gt $ins0 && $(max_of "$run/monitor/learner.csv" updates) -gt $upd0 ]]; }
for (( i = 0; i < 200; i++ )); do moved && break; sleep 0.05; done
ins1=$(max_of "$run/monitor/replay.csv" inserted)
upd1=$(max_of "$run/monitor/learner.csv" updates)
[[ $ins1 -gt $ins0 ]] || fail "replay stopped inserting ($ins0 -> $ins1, 10 s after the restart)"
[[ $upd1 -gt $upd0 ]] || fail "learner stopped updating ($upd0 -> $upd1, 10 s after the restart)"
rej=$(max_of "$run/monitor/replay.csv" rejected)
[[ $rej -eq 0 ]] || fail "replay rejected $rej messages"

stop_run_killed
n_left=$shm_removed
echo "detection $(( t_detect - t_kill )) ms, recovery (new actor on policy version $version) $(( t_recover - t_kill )) ms;" \
     "replay $ins0 -> $ins1 transitions, learner $upd0 -> $upd1 updates while actor 1 was replaced;" \
     "transitions lost: at most actor_window (16) batches of actor 1; $n_left shared-memory files of the killed actor removed"
echo "PASS"
