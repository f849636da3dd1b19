#!/usr/bin/env bash
# security_revoke: one identity per actor (deploy/security.sh --actors 2), and revoking one of
# them (--revoke-actor 1) shuts its holder out without re-keying anyone else.
#   1. A secure run with 2 actors, each on its own identity, plus a "leaked" copy of actor 1's
#      files run as an extra actor process (id 7): before the revocation it is accepted (the
#      learner sends it weights, the replay stores its transitions, the monitor sees its stats),
#      so the copy itself works.
#   2. The run stops; security.sh revokes actor 1 and re-issues it (identity_crl.pem, a new
#      actor_1/); no other file changes. A process with the revoked certificate and the list
#      refuses to start, and so does launch.sh on such files.
#   3. The run resumes (launch.sh --resume: every process restarts and loads the list), the
#      re-issued actor 1 and actor 0 fly and training goes on, and the same leaked copy (as a
#      fresh actor, id 8) is refused by everyone: the monitor records it unauthorized, the
#      learner never hears it and sends it no weights, the replay never counts it, and it keeps
#      running the whole time (refused, not crashed), for twice as long as it took to join in 1.
#   Then a clean stop: no process of this domain and none of their /dev/shm files left.
#   revoke_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$src/tests/e2e/run_lib.sh"
setup_run 97
sec="$tmp/security" leaked="$tmp/leaked" stale="$tmp/stale"
qos="$src/deploy/qos/skyforge_qos.xml" cfg="$src/deploy/configs/td3_small.pbtxt"
rogue_pid=""
rogue_stop() { [[ -z "$rogue_pid" ]] || { kill -TERM "$rogue_pid" 2>/dev/null; wait "$rogue_pid" 2>/dev/null; rogue_pid=""; }; }
note_shm() {  # the /dev/shm files this domain's processes have mapped (ours, for the final check)
  local f
  for f in $(left_processes); do grep -o '/dev/shm/[^ ]*' "${f%/cmdline}/maps" 2>/dev/null; done |
    sed 's|^/dev/shm/||' >> "$tmp/shm_ours"
}
our_new_shm() {  # Fast DDS files new since the start that are ours: mapped by our processes, or
  # port files of this domain (7400 + 250 x domain + 0..249)
  local lo=$(( 7400 + 250 * domain )) hi=$(( 7400 + 250 * domain + 249 ))
  touch "$tmp/shm_ours"
  comm -13 <(sort "$tmp/shm_before") <(ls /dev/shm | sort) | grep -E 'fastrtps|_mutex|datasharing' |
    awk -v lo="$lo" -v hi="$hi" 'NR == FNR { ours[$0] = 1; next }
      { port = -1; if (match($0, /fastrtps_port[0-9]+/)) port = substr($0, RSTART + 13, RLENGTH - 13) + 0 }
      ($0 in ours) || (port >= lo && port <= hi)' <(sort -u "$tmp/shm_ours") - || true
}
# On the way out (a failure included) only this test's files go: unlike run_lib's cleanup,
# which removes every new Fast DDS file, it leaves alone those of other work on the machine.
finish() {
  note_shm
  rogue_stop
  [[ -n "$launcher_pid" ]] && kill -TERM "$launcher_pid" 2>/dev/null && wait "$launcher_pid" 2>/dev/null
  local f
  for f in $(our_new_shm); do rm -f "/dev/shm/$f"; done
  rm -rf "$tmp"
}
trap finish EXIT
sets=(--set 'trainer { num_envs: 8 total_steps: 400000 eval_interval_steps: 0 checkpoint_interval_steps: 0 }'
      --set 'distributed { weights_every_updates: 50 stats_period_s: 0.25 }')
launch() {  # launch LOG [ARG...]: the secure run, in the background
  local log="$1"; shift
  SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$cfg" --actors 2 --domain "$domain" \
    --run-dir "$run" --secure "$sec" "${sets[@]}" "$@" > "$log" 2>&1 &
  launcher_pid=$!
}
rogue() {  # rogue ID: an actor process with the leaked files, as the launcher would start one
  "$bin/actor/skyforge_actor" --domain "$domain" --qos "$qos" --config "$cfg" "${sets[@]}" \
    --set 'distributed { num_actors: 2 }' --security "$leaked" --actor-id "$1" > "$tmp/rogue_$1.log" 2>&1 &
  rogue_pid=$!
  rogue_t0=$SECONDS
}
stop_run() {  # SIGINT to the launcher: exit 130, a clean stop of every process
  kill -INT "$launcher_pid"; wait "$launcher_pid"; local rc=$?; launcher_pid=""
  [[ $rc -eq 130 ]] || fail "launcher exit status $rc after SIGINT, expected 130: $(tail -n 5 "$1")"
  grep -q "every process stopped" "$1" || fail "launcher did not report a clean stop"
  grep -q -i "killing" "$1" && fail "launcher had to SIGKILL a process"
}
# Lowest and highest policy version per actor id in actors.csv: "id lo hi" lines.
versions() {
  local a="$run/monitor/actors.csv"
  [[ -s "$a" ]] || return 0
  awk -F, -v ci="$(col "$a" actor_id)" -v cv="$(col "$a" policy_version)" 'NR > 1 {
      id = $ci; if (!(id in lo) || $cv < lo[id]) lo[id] = $cv; if ($cv > hi[id]) hi[id] = $cv }
    END { for (id in lo) print id, lo[id], hi[id] }' "$a"
}
flying() { versions | awk -v id="$1" '$1 == id && $3 > $2 { f = 1 } END { exit !f }'; }  # new weights came
checksums() { (cd "$sec" && find . -path ./private -prune -o -type f -print | sort | xargs sha256sum); }

# ---- files: one identity per actor ----
"$src/deploy/security.sh" "$sec" --days 2 --actors 2 > "$tmp/security.log" 2>&1 || fail "security.sh failed: $(cat "$tmp/security.log")"
for a in 0 1; do
  subj=$(openssl x509 -in "$sec/actor_$a/cert.pem" -noout -subject -nameopt RFC2253)
  [[ "$subj" == "subject=CN=skyforge-actor-$a,O=Skyforge" ]] || fail "actor_$a/cert.pem: $subj"
  grep -q "<subject_name>CN=skyforge-actor-$a,O=Skyforge</subject_name>" "$sec/actor_$a/permissions.xml" ||
    fail "actor_$a/permissions.xml does not grant CN=skyforge-actor-$a"
done
[[ ! -e "$sec/actor" ]] || fail "--actors made the shared actor/ identity too"
"$src/deploy/security.sh" "$sec" --days 2 --actors 2 > "$tmp/security2.log" 2>&1 || fail "security.sh failed the second time"
grep -q -E '^(created|signed|revoked) ' "$tmp/security2.log" && fail "security.sh rewrote files on its second run: $(cat "$tmp/security2.log")"
# What a host that ran actor 1 holds: the public files and actor 1's identity (here as the
# shared actor/ fallback, so that any --actor-id picks it).
mkdir -p "$leaked" && cp "$sec"/{identity_ca.pem,permissions_ca.pem,governance.p7s} "$leaked/" && cp -r "$sec/actor_1" "$leaked/actor"
old_serial=$(openssl x509 -in "$sec/actor_1/cert.pem" -noout -serial | cut -d= -f2)

# ---- 1: before the revocation the leaked copy is a member ----
launch "$tmp/launch1.log"
rogue 7
accepted() {  # the leaked copy got weights, the learner hears it, the replay stored its data
  versions | awk '$1 == 7 && $3 > 0 { f = 1 } END { exit !f }' &&
    above "$run/monitor/learner.csv" actors_alive 2 && above "$run/monitor/replay.csv" actors 2
}
t_accept=""
for (( i = 0; i < 480; i++ )); do  # 120 s: a loaded 2-core machine runs 6 processes here
  [[ -z "$t_accept" ]] && accepted && t_accept=$(( SECONDS - rogue_t0 ))
  [[ -n "$t_accept" ]] && flying 0 && flying 1 && above "$run/monitor/learner.csv" updates 200 && break
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(cat "$tmp/launch1.log")"
  kill -0 "$rogue_pid" 2>/dev/null || fail "the leaked copy exited: $(tail -n 5 "$tmp/rogue_7.log")"
  sleep 0.25
done
[[ -n "$t_accept" ]] || fail "within 120 s the leaked copy (id 7) was not accepted before any revocation: versions $(versions | tr '\n' ';') learner actors_alive $(max_of "$run/monitor/learner.csv" actors_alive) replay actors $(max_of "$run/monitor/replay.csv" actors); its log: $(tail -n 8 "$tmp/rogue_7.log")"
flying 0 && flying 1 || fail "within 120 s actors 0 and 1 did not both fly new weights: $(versions)"
for a in 0 1; do
  grep -q "secure mode: identity $sec/actor_$a" "$run/logs/actor_$a.log" || fail "actor $a does not run on actor_$a/"
done
grep -q "secure mode: identity $leaked/actor\$" "$tmp/rogue_7.log" || fail "the leaked copy does not run on its actor/"
[[ -z "$(awk -F, '$4 == "unauthorized"' "$run/monitor/participants.csv")" ]] || fail "phase 1: an unauthorized participant"
replay_actors_1=$(max_of "$run/monitor/replay.csv" actors)
echo "1: leaked copy of actor 1 accepted after $t_accept s (replay counts $replay_actors_1 actors); run flying: $(versions | tr '\n' ';')"
note_shm
rogue_stop
stop_run "$tmp/launch1.log"
upd_1=$(max_of "$run/monitor/learner.csv" updates)
# The phase's monitor files move aside: a restarted monitor appends to what it finds, and phase 3
# must be judged on its own rows.
mv "$run/monitor" "$tmp/monitor_1"

# ---- 2: revoke actor 1 and re-issue it; nobody else changes ----
checksums | grep -v ' \./actor_1/' > "$tmp/sums_before"
"$src/deploy/security.sh" "$sec" --days 2 --revoke-actor 1 --actors 2 > "$tmp/revoke.log" 2>&1 || fail "--revoke-actor failed: $(cat "$tmp/revoke.log")"
grep -q "^revoked actor_1 (serial $old_serial)" "$tmp/revoke.log" || fail "revoke: $(cat "$tmp/revoke.log")"
new_serial=$(openssl x509 -in "$sec/actor_1/cert.pem" -noout -serial | cut -d= -f2)
[[ "$new_serial" != "$old_serial" ]] || fail "actor 1 was not re-issued"
changed=$(diff <(cat "$tmp/sums_before") <(checksums | grep -v -E ' \./(actor_1/|revoked/|identity_crl\.pem$)') || true)
[[ -z "$changed" ]] || fail "the revocation changed other identities or documents: $changed"
why=$(openssl verify -CAfile "$sec/identity_ca.pem" -CRLfile "$sec/identity_crl.pem" -crl_check "$leaked/actor/cert.pem" 2>&1)
grep -q "certificate revoked" <<<"$why" || fail "identity_crl.pem does not revoke the leaked certificate: $why"
# The revoked certificate next to the list: its own process refuses to start, and so does launch.sh.
mkdir -p "$stale" && cp -r "$sec"/{identity_ca.pem,permissions_ca.pem,governance.p7s,identity_crl.pem,replay,learner,monitor,actor_0} "$stale/"
cp -r "$leaked/actor" "$stale/actor_1"
"$bin/actor/skyforge_actor" --domain "$domain" --qos "$qos" --config "$cfg" --security "$stale" --actor-id 1 --duration 1 \
  > "$tmp/stale_actor.log" 2>&1 && fail "an actor with the revoked certificate started: $(cat "$tmp/stale_actor.log")"
grep -q "cannot create a secure DDS participant" "$tmp/stale_actor.log" || fail "revoked actor: $(cat "$tmp/stale_actor.log")"
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" -c "$cfg" --actors 2 --domain "$domain" --run-dir "$tmp/nope" --secure "$stale" \
  > "$tmp/stale_launch.log" 2>&1
[[ $? -eq 2 ]] && grep -q "actor_1/cert.pem is refused.*certificate revoked" "$tmp/stale_launch.log" ||
  fail "launch.sh on a revoked identity: $(cat "$tmp/stale_launch.log")"
echo "2: actor 1 revoked (serial $old_serial) and re-issued (serial $new_serial); no other file changed"

# ---- 3: the resumed run goes on; the leaked copy is refused everywhere ----
launch "$tmp/launch3.log" --resume
rogue 8
window=$(( 2 * t_accept > 6 ? 2 * t_accept : 6 ))
for (( i = 0; i < 240; i++ )); do
  flying 0 && flying 1 && above "$run/monitor/learner.csv" updates $(( upd_1 + 200 )) &&
    [[ $(( SECONDS - rogue_t0 )) -ge $window ]] && break
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(cat "$tmp/launch3.log")"
  sleep 0.25
done
flying 0 && flying 1 || fail "after the revocation actors 0 and 1 did not both fly new weights: $(versions)"
above "$run/monitor/learner.csv" updates $(( upd_1 + 200 )) || fail "the resumed learner did not train on"
kill -0 "$rogue_pid" 2>/dev/null || fail "the leaked copy exited instead of being refused: $(tail -n 5 "$tmp/rogue_8.log")"
grep -q "secure mode: identity $sec/actor_1" "$run/logs/actor_1.log" || fail "actor 1 does not run on its re-issued actor_1/"
grep -q "resuming the run" "$tmp/launch3.log" || fail "the run did not resume"
versions | awk '$1 == 8 { f = 1 } END { exit f }' || fail "the monitor got stats from the revoked identity: $(versions)"
above "$run/monitor/learner.csv" actors_alive 2 && fail "the learner hears the revoked identity: $(max_of "$run/monitor/learner.csv" actors_alive) actors alive"
above "$run/monitor/replay.csv" actors "$replay_actors_1" && fail "the replay counts a new actor (the revoked identity's data)"
grep -q "first policy" "$tmp/rogue_8.log" && fail "the revoked identity received weights"
# The monitor refused a participant, and none of the run's members.
p="$run/monitor/participants.csv"
unauth=$(awk -F, '$4 == "unauthorized" { print $2 }' "$p" | sort -u)
members=$(awk -F, '$4 == "discovered" && $3 ~ /^skyforge_(replay|learner|actor_[01])$/ { print $2 }' "$p" | sort -u)
[[ -n "$unauth" ]] || fail "the monitor recorded no failed authentication: $(cat "$p")"
[[ -z "$(comm -12 <(echo "$unauth") <(echo "$members"))" ]] || fail "a member of the run failed authentication: $(cat "$p")"
[[ $(wc -l <<<"$members") -ge 4 ]] || fail "the monitor did not discover the replay, the learner and both actors: $(cat "$p")"
unauth=$(wc -l <<<"$unauth")
echo "3: resumed run flying $(versions | tr '\n' ';') updates $upd_1 -> $(max_of "$run/monitor/learner.csv" updates);" \
     "leaked copy refused for $(( SECONDS - rogue_t0 )) s ($unauth unauthorized at the monitor, learner hears" \
     "$(max_of "$run/monitor/learner.csv" actors_alive) actors, replay counts $(max_of "$run/monitor/replay.csv" actors))"
note_shm
rogue_stop
stop_run "$tmp/launch3.log"
left=$(left_processes)
[[ -z "$left" ]] || fail "processes left: $left"

new=$(our_new_shm)
[[ -z "$new" ]] || fail "shared-memory files left behind: $new"
echo "PASS: per-actor identities; a revoked actor identity is refused while the run trains on; clean shutdown, no shm files left"
