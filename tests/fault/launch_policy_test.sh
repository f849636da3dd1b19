#!/usr/bin/env bash
# fault_launch_policy: deploy/launch.sh's restart policy, with wrapped binaries (SKYFORGE_BIN
# pointing at a directory of links to the real ones, one of them replaced by a wrapper):
#   1. each actor exits 1 on its first start (as a process whose worker thread failed does):
#      both are restarted, and the run finishes by itself (the learner reaches total_steps:
#      launcher exit 0), with no process of the domain left;
#   2. the replay exits 2 (a configuration error, which a restart would only repeat): the run
#      stops at once (launcher exit 1, naming it), with no restart;
#   3. --resume of a run directory that does not exist, or holds no learner checkpoint, exits 2
#      naming why and creates nothing there;
#   4. a second launch into case 1's run directory is refused (exit 2, nothing touched), and
#      --resume with --overwrite too;
#   5. with no --run-dir, each launch gets a fresh runs/<name>/<UTC time> with a latest link,
#      and --resume there means the latest run.
#   launch_policy_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/run_lib.sh"
setup_run 11

# fake_bin DIR: links to every real binary.
fake_bin() {
  local d="$1" b
  mkdir -p "$d"/{replay,learner,actor,monitor}
  for b in replay/skyforge_replay learner/skyforge_learner learner/skyforge_train actor/skyforge_actor monitor/skyforge_monitor; do
    ln -s "$bin/$b" "$d/$b"
  done
}
sets=(--set 'trainer { num_envs: 4 total_steps: 20000 eval_interval_steps: 100000000 checkpoint_interval_steps: 100000000 }'
      --set 'distributed { stats_period_s: 0.25 }')

# ---- 1: an actor that fails once is restarted; the run completes ----
fake_bin "$tmp/bin1"
rm "$tmp/bin1/actor/skyforge_actor"
cat > "$tmp/bin1/actor/skyforge_actor" <<EOF
#!/usr/bin/env bash
id=\$(printf '%s\n' "\$@" | grep -A1 -x -- --actor-id | tail -1)
if [[ ! -e "$tmp/failed_once_\$id" ]]; then
  touch "$tmp/failed_once_\$id"; echo "simulated: a worker thread failed" >&2; exit 1
fi
exec "$bin/actor/skyforge_actor" "\$@"
EOF
chmod +x "$tmp/bin1/actor/skyforge_actor"
t0=$SECONDS
SKYFORGE_BIN="$tmp/bin1" "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 2 --domain "$domain" \
  --run-dir "$run" "${sets[@]}" > "$tmp/launch1.log" 2>&1 &
launcher_pid=$!
for (( i = 0; i < 1200 && $(kill -0 "$launcher_pid" 2>/dev/null; echo $?) == 0; i++ )); do sleep 0.1; done
kill -0 "$launcher_pid" 2>/dev/null && fail "case 1: the run did not finish within 120 s: $(tail -n 5 "$tmp/launch1.log")"
wait "$launcher_pid"; rc=$?; launcher_pid=""
[[ $rc -eq 0 ]] || fail "case 1: launcher exit status $rc, expected 0 (the learner finished): $(tail -n 8 "$tmp/launch1.log")"
for a in 0 1; do
  grep -q "actor_$a exited with status 1; restarting it" "$tmp/launch1.log" || fail "case 1: actor_$a was not restarted"
done
n=$(grep -c "restarting it" "$tmp/launch1.log")
[[ $n -eq 2 ]] || fail "case 1: $n restarts, expected 2"
left=$(left_processes); [[ -z "$left" ]] || fail "case 1: processes left: $left"
echo "case 1: both actors failed once (exit 1) and were restarted; the run finished by itself in $(( SECONDS - t0 )) s (exit 0)"

# ---- 2: a configuration error stops the run without restarts ----
fake_bin "$tmp/bin2"
rm "$tmp/bin2/replay/skyforge_replay"
printf '#!/usr/bin/env bash\necho "skyforge_replay: simulated configuration error" >&2\nexit 2\n' > "$tmp/bin2/replay/skyforge_replay"
chmod +x "$tmp/bin2/replay/skyforge_replay"
SKYFORGE_BIN="$tmp/bin2" "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 1 --domain "$domain" \
  --run-dir "$tmp/run2" "${sets[@]}" > "$tmp/launch2.log" 2>&1 &
launcher_pid=$!
for (( i = 0; i < 600 && $(kill -0 "$launcher_pid" 2>/dev/null; echo $?) == 0; i++ )); do sleep 0.1; done
kill -0 "$launcher_pid" 2>/dev/null && fail "case 2: the launcher did not stop within 60 s"
wait "$launcher_pid"; rc=$?; launcher_pid=""
[[ $rc -eq 1 ]] || fail "case 2: launcher exit status $rc, expected 1"
grep -q "replay exited with status 2 (configuration or resume error)" "$tmp/launch2.log" || fail "case 2: no reason given: $(cat "$tmp/launch2.log")"
grep -q "restarting it" "$tmp/launch2.log" && fail "case 2: a process was restarted"
left=$(left_processes); [[ -z "$left" ]] || fail "case 2: processes left: $left"
remove_new_shm
echo "case 2: replay exit 2 stopped the run (exit 1) with no restart; $shm_removed leftover shared-memory files removed"

# ---- 3: --resume of a missing or empty run directory creates nothing ----
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" --resume --run-dir "$tmp/no_such_run" --domain "$domain" > "$tmp/launch3.log" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "no run directory" "$tmp/launch3.log" || fail "case 3: exit $rc: $(cat "$tmp/launch3.log")"
[[ -e "$tmp/no_such_run" ]] && fail "case 3: --resume created $tmp/no_such_run"
mkdir "$tmp/empty_run"
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" --resume --run-dir "$tmp/empty_run" --domain "$domain" > "$tmp/launch3b.log" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "no learner checkpoint" "$tmp/launch3b.log" || fail "case 3: exit $rc: $(cat "$tmp/launch3b.log")"
[[ -z "$(ls -A "$tmp/empty_run")" ]] || fail "case 3: --resume wrote into an empty run directory: $(ls "$tmp/empty_run")"
echo "case 3: --resume of a missing or empty run directory exits 2 and creates nothing"

# ---- 4: a directory that holds a run is not reused ----
before="$(md5sum "$run/metrics.csv" "$run/eval.csv")"
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --run-dir "$run" --domain "$domain" \
  > "$tmp/launch4.log" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "already holds a run (metrics.csv, episodes.csv, eval.csv, checkpoints/" "$tmp/launch4.log" &&
  grep -q -- "--overwrite" "$tmp/launch4.log" || fail "case 4: exit $rc: $(cat "$tmp/launch4.log")"
[[ "$(md5sum "$run/metrics.csv" "$run/eval.csv")" == "$before" ]] || fail "case 4: the refused launch changed the run"
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" --resume --overwrite --run-dir "$run" --domain "$domain" > "$tmp/launch4b.log" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "exclude each other" "$tmp/launch4b.log" || fail "case 4: --resume --overwrite: exit $rc: $(cat "$tmp/launch4b.log")"
left=$(left_processes); [[ -z "$left" ]] || fail "case 4: processes left: $left"
echo "case 4: a second launch into a run's directory exits 2 and changes nothing"

# ---- 5: default run directories (the case 2 binaries: the run stops at once) ----
mkdir -p "$tmp/cwd"
for k in 1 2; do
  (cd "$tmp/cwd" && SKYFORGE_BIN="$tmp/bin2" "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 1 \
     --domain "$domain" "${sets[@]}" > "$tmp/launch5_$k.log" 2>&1)
  grep -q "run dir runs/td3_small/[0-9]\{8\}-[0-9]\{6\}" "$tmp/launch5_$k.log" || fail "case 5: launch $k: $(head -5 "$tmp/launch5_$k.log")"
done
n=$(ls "$tmp/cwd/runs/td3_small" | grep -c '^[0-9]\{8\}-[0-9]\{6\}')
[[ $n -eq 2 ]] || fail "case 5: $n run directories after two launches: $(ls -la "$tmp/cwd/runs/td3_small")"
newest="$(ls "$tmp/cwd/runs/td3_small" | grep '^[0-9]' | sort | tail -1)"
[[ "$(readlink "$tmp/cwd/runs/td3_small/latest")" == "$newest" ]] || fail "case 5: latest does not point at $newest"
(cd "$tmp/cwd" && SKYFORGE_BIN="$tmp/bin2" "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --resume \
   --actors 1 --domain "$domain" "${sets[@]}" > "$tmp/launch5r.log" 2>&1)
# The stopped learner of launch 2 may or may not have written a checkpoint: either way --resume
# must have looked at the latest run.
grep -q -e "resuming the run in runs/td3_small/latest" -e "no learner checkpoint in runs/td3_small/latest/checkpoints" \
  "$tmp/launch5r.log" || fail "case 5: --resume did not look at runs/td3_small/latest: $(cat "$tmp/launch5r.log")"
left=$(left_processes); [[ -z "$left" ]] || fail "case 5: processes left: $left"
remove_new_shm
echo "case 5: two launches without --run-dir made runs/td3_small/{$(ls "$tmp/cwd/runs/td3_small" | grep '^[0-9]' | paste -sd,)}, latest -> $newest; --resume looks there"
echo "PASS"
