#!/usr/bin/env bash
# dds_foxglove: a live run in Foxglove (deploy/launch.sh --foxglove, skyforge_monitor --foxglove)
# on an isolated domain, loopback. Checks the refusals first (a port in use, a bad HOST:PORT:
# exit 2), then, with the Foxglove WebSocket protocol's reference client (foxglove_check.mjs on
# @foxglove/ws-protocol, where deploy/install_node_tools.sh installed it): serverInfo, every
# topic advertised with its omgidl schema and decoded with @foxglove/omgidl-serialization,
# messages on the stats, data, latched and derived channels (the evaluation as
# foxglove.SceneUpdate in 3-D, numbers for plots), a disconnect and a reconnect, and a client
# without the subprotocol refused. SIGINT then stops everything (exit 130, no process left).
# Exit 77 (ctest SKIP) after the refusals where node or the npm packages are missing.
#   foxglove_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
here="$(dirname "${BASH_SOURCE[0]}")"
source "$here/../e2e/run_lib.sh"
source "$here/../e2e/node_tools_lib.sh"
setup_run 43
mon="$bin/monitor/skyforge_monitor"
qos=(--qos "$src/deploy/qos/skyforge_qos.xml")
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')

# Refusals: a malformed value, and a port in use (held by a listener of our own).
"$mon" --domain "$domain" "${qos[@]}" --foxglove "nonsense:x" --duration 1 > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "expected \[HOST:\]PORT" "$tmp/bad" || fail "--foxglove nonsense:x: exit $rc: $(cat "$tmp/bad")"
python3 -c 'import socket, sys, time; s = socket.socket(); s.bind(("127.0.0.1", int(sys.argv[1]))); s.listen(); time.sleep(20)' "$port" &
holder=$!
sleep 0.5
"$mon" --domain "$domain" "${qos[@]}" --foxglove "$port" --duration 1 > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "cannot listen there" "$tmp/bad" || fail "--foxglove on a port in use: exit $rc: $(cat "$tmp/bad")"
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --domain "$domain" --run-dir "$run" \
  --foxglove "$port" > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "already in use" "$tmp/bad" || fail "launch.sh --foxglove on a port in use: exit $rc: $(cat "$tmp/bad")"
kill "$holder"; wait "$holder" 2>/dev/null

find_node_tools
[[ -n "$node_tools" ]] || { echo "SKIP: no node tools (deploy/install_node_tools.sh): the refusals passed"; exit 77; }

sets=(--set 'trainer { num_envs: 4 total_steps: 100000000 eval_interval_steps: 10000 eval_episodes: 4 }'
      --set 'distributed { stats_period_s: 0.25 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 2 \
  --domain "$domain" --run-dir "$run" --foxglove "$port" "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!
for (( i = 0; i < 100; i++ )); do
  grep -q "Foxglove at ws://127.0.0.1:$port" "$tmp/launch.log" && break
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(cat "$tmp/launch.log")"
  sleep 0.1
done
grep "Foxglove at" "$tmp/launch.log" || fail "launch.sh did not print the Foxglove URL: $(cat "$tmp/launch.log")"
# Until an in-run evaluation exists (the 3-D channel comes from it).
for (( i = 0; i < 120; i++ )); do [[ $(wc -l < "$run/eval.csv" 2>/dev/null || echo 0) -ge 2 ]] && break; sleep 0.5; done
[[ $(wc -l < "$run/eval.csv" 2>/dev/null || echo 0) -ge 2 ]] || fail "no in-run evaluation within 60 s"

expect=skyforge/learner_stats,skyforge/actor_stats,skyforge/replay_stats,skyforge/transitions,skyforge/sample_batches
expect+=,skyforge/policy_weights,skyforge/curriculum_stage,skyforge/evaluations
expect+=,skyforge/scene,skyforge/evaluation_poses,skyforge/training,skyforge/evaluation_summary
node "$here/foxglove_check.mjs" "$node_tools" "ws://127.0.0.1:$port" --expect "$expect" --seconds 30 > "$tmp/check.json" 2> "$tmp/check.err" ||
  fail "the Foxglove client: $(cat "$tmp/check.err")"
python3 - "$tmp/check.json" <<'PY' || fail "the Foxglove client's view: $(head -c 600 "$tmp/check.json")"
import json, sys
d = json.load(open(sys.argv[1]))
print("serverInfo:", d["serverInfo"]["name"], "| reconnect:", d["reconnect"], "| without the subprotocol: HTTP",
      d["refused_without_subprotocol"])
for c in d["channels"]:
    print(f'  {c["id"]:>5} {c["topic"]:<28} {c["encoding"]:<5} {c["schemaName"]:<34} {c["received"]} received')
assert len(d["channels"]) == 16, len(d["channels"])
PY
stop_run_killed
grep -q "foxglove: [0-9]* connection(s)" "$run/logs/monitor.log" && grep "foxglove:" "$run/logs/monitor.log" | tail -1
echo "PASS"
