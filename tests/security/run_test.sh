#!/usr/bin/env bash
# security_run: a secure run (deploy/launch.sh --secure, certificates from deploy/security.sh in
# a temp dir) trains as a plain one does: every process runs with --security, a monitor without
# security sees none of them, the replay stores transitions, the learner updates, both actors fly increasing weight versions,
# the monitor (monitor identity) sees every process and no failed authentication, and SIGINT
# stops everything cleanly (exit 130, no process of this domain left, no new /dev/shm files).
#   run_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$src/tests/e2e/run_lib.sh"
setup_run 57
sec="$tmp/security"

"$src/deploy/security.sh" "$sec" --days 2 > "$tmp/security.log" 2>&1 || fail "security.sh failed: $(cat "$tmp/security.log")"
# A second run of the script changes nothing (idempotent).
"$src/deploy/security.sh" "$sec" --days 2 > "$tmp/security2.log" 2>&1 || fail "security.sh failed the second time"
grep -q -E '^(created|signed) ' "$tmp/security2.log" && fail "security.sh rewrote files on its second run: $(cat "$tmp/security2.log")"

# A missing file is refused before any process starts.
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" --secure "$tmp/nowhere" --domain "$domain" --run-dir "$tmp/nope" > "$tmp/bad.log" 2>&1
[[ $? -eq 2 ]] && grep -q "deploy/security.sh" "$tmp/bad.log" || fail "launch.sh --secure with no files: $(cat "$tmp/bad.log")"

sets=(--set 'trainer { num_envs: 8 total_steps: 400000 eval_interval_steps: 0 checkpoint_interval_steps: 0 }'
      --set 'distributed { weights_every_updates: 50 stats_period_s: 0.25 }')
t0=$SECONDS
# Over shared memory (not the default UDP): DDS Security on that transport too, and a leftover
# check below that has files to check.
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 2 \
  --domain "$domain" --run-dir "$run" --secure "$sec" --profile skyforge_local_shm "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!

ready() {  # both actors with policy versions that moved, replay storing, learner updating ($why: what is missing)
  local a="$run/monitor/actors.csv" l="$run/monitor/learner.csv" r="$run/monitor/replay.csv" f
  for f in "$a" "$l" "$r"; do [[ -s "$f" ]] || { why="no rows in ${f##*/}"; return 1; }; done
  local ci cv
  ci=$(col "$a" actor_id); cv=$(col "$a" policy_version)
  [[ -n "$ci" && -n "$cv" ]] || { why="actors.csv has no actor_id/policy_version column"; return 1; }
  why="actors seen by the monitor (id: first..last policy version): $(awk -F, -v ci="$ci" -v cv="$cv" 'NR > 1 {
      id = $ci; if (!(id in lo) || $cv < lo[id]) lo[id] = $cv; if ($cv > hi[id]) hi[id] = $cv }
    END { for (id in lo) printf "%s: %d..%d; ", id, lo[id], hi[id] }' "$a")learner updates $(max_of "$l" updates), replay inserted $(max_of "$r" inserted)"
  awk -F, -v ci="$ci" -v cv="$cv" 'NR > 1 {
      id = $ci; if (!(id in lo) || $cv < lo[id]) lo[id] = $cv; if ($cv > hi[id]) hi[id] = $cv }
    END { ok = 0; for (id in lo) if (hi[id] > lo[id]) ok++; exit !(ok >= 2) }' "$a" || return 1
  [[ $(max_of "$l" updates) -gt 500 && $(max_of "$r" inserted) -gt 1000 ]]
}
why=""
for (( i = 0; i < 240; i++ )); do
  ready && break
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(cat "$tmp/launch.log")"
  sleep 0.5
done
ready || fail "within 120 s: the actors did not both see new weights, or the replay/learner did not move ($why); the monitor's participants: $(cat "$run/monitor/participants.csv" 2>/dev/null)"
echo "secure run ready after $(( SECONDS - t0 )) s"
# Every Skyforge process of this domain runs with the security files.
n_secure=0 n_all=0
for f in $(left_processes); do
  n_all=$(( n_all + 1 ))
  grep -q -a -P -- "--security\x00${sec}\x00" "$f" && n_secure=$(( n_secure + 1 ))
done
[[ $n_all -eq 5 && $n_secure -eq 5 ]] || fail "$n_secure of $n_all processes (expected 5) run with --security $sec"
# A monitor without security on the same domain gets no stats at all. (It does list the
# participants: DDS Security sends the participant announcement, SPDP, in the clear.)
"$bin/monitor/skyforge_monitor" --domain "$domain" --qos "$src/deploy/qos/skyforge_qos.xml" --duration 4 --quiet \
  --security "" > "$tmp/plain_monitor.log" 2>&1 || fail "plain monitor failed: $(cat "$tmp/plain_monitor.log")"
plain=$(grep -o "monitor: participants=.*" "$tmp/plain_monitor.log")
[[ "$plain" =~ actors=0\ replay=no\ learner=no\ rejected=0 ]] || fail "a monitor without security got stats of the secure run: $plain"
echo "monitor without security: $plain"

# Shared-memory files of this run's processes (other work on the machine makes its own: only
# ours count as left behind): what they have mapped, plus this domain's port files below.
for f in $(left_processes); do grep -o '/dev/shm/[^ ]*' "${f%/cmdline}/maps" 2>/dev/null; done |
  sed 's|^/dev/shm/||' | sort -u > "$tmp/shm_ours"
[[ -s "$tmp/shm_ours" ]] || fail "no /dev/shm files mapped by the run's processes: the leftover check would be empty"

kill -INT "$launcher_pid"
wait "$launcher_pid"; rc=$?
launcher_pid=""
grep -v '\[info\] step' "$tmp/launch.log" | tail -n 5
[[ $rc -eq 130 ]] || fail "launcher exit status $rc after SIGINT, expected 130"
grep -q "every process stopped" "$tmp/launch.log" || fail "launcher did not report a clean stop"
grep -q "secure mode (DDS Security)" "$tmp/launch.log" || fail "launcher did not report secure mode"
grep -q -i "killing" "$tmp/launch.log" && fail "launcher had to SIGKILL a process"
left=$(left_processes)
[[ -z "$left" ]] || fail "processes left: $left"

for f in replay learner actor_0 actor_1 monitor; do [[ -s "$run/logs/$f.log" ]] || fail "no log for $f"; done
grep -q "replay server stopping" "$run/logs/replay.log" || fail "replay did not stop cleanly"
grep -q "interrupted: writing the final checkpoint" "$run/logs/learner.log" || fail "learner did not stop cleanly"

r="$run/monitor/replay.csv" l="$run/monitor/learner.csv" a="$run/monitor/actors.csv"
ins=$(max_of "$r" inserted) rej=$(max_of "$r" rejected) upd=$(max_of "$l" updates)
[[ $ins -gt 1000 ]] || fail "replay inserted only $ins transitions"
[[ $rej -eq 0 ]] || fail "replay rejected $rej messages"
for p in skyforge_replay skyforge_learner skyforge_actor_0 skyforge_actor_1; do
  grep -q "$p" "$run/monitor/participants.csv" || fail "monitor did not discover $p"
done
# The only participant that failed authentication is the monitor without security started
# above (the secure monitor records it as "unauthorized"); no member of the run failed it.
p="$run/monitor/participants.csv"
unauth=$(awk -F, '$4 == "unauthorized" { print $2 }' "$p" | sort -u)
members=$(awk -F, '$4 == "discovered" && $3 ~ /^skyforge_(replay|learner|actor_[0-9]+)$/ { print $2 }' "$p" | sort -u)
[[ $(wc -w <<<"$unauth") -eq 1 ]] || fail "expected exactly the plain monitor as unauthorized: $(cat "$p")"
[[ -z "$(comm -12 <(echo "$unauth") <(echo "$members"))" ]] || fail "a member of the run failed authentication: $(cat "$p")"
versions=$(awk -F, -v ci="$(col "$a" actor_id)" -v cv="$(col "$a" policy_version)" 'NR > 1 {
    id = $ci; if (!(id in lo) || $cv < lo[id]) lo[id] = $cv; if ($cv > hi[id]) hi[id] = $cv }
  END { for (id in lo) printf "actor %s v%d..v%d; ", id, lo[id], hi[id] }' "$a")

ls /dev/shm > "$tmp/shm_after"
lo=$(( 7400 + 250 * domain )) hi=$(( 7400 + 250 * domain + 249 ))
new=$(comm -13 <(sort "$tmp/shm_before") <(sort "$tmp/shm_after") | grep -E 'fastrtps|_mutex|datasharing' |
  awk -v lo="$lo" -v hi="$hi" 'NR == FNR { ours[$0] = 1; next }
    { port = -1; if (match($0, /fastrtps_port[0-9]+/)) port = substr($0, RSTART + 13, RLENGTH - 13) + 0 }
    ($0 in ours) || (port >= lo && port <= hi)' "$tmp/shm_ours" - || true)
[[ -z "$new" ]] || fail "shared-memory files left behind: $new"
rejoins=$(grep -c "leaving and rejoining" "$run/logs/monitor.log" || true)
echo "PASS: secure run (the monitor rejoined the domain $rejoins times): $ins transitions stored, $upd updates, ${versions}clean shutdown, none of its $(wc -l < "$tmp/shm_ours") shm files left"
