#!/usr/bin/env bash
# dds_ros2: ROS 2's names and types for a run (--ros2; the skyforge_msgs package generated from
# idl/skyforge.idl in BUILD/idl/skyforge_msgs).
#   - Debian's rosidl parser (python3-rosidl) accepts every generated .msg, and the .msg files
#     match the IDL field for field (ros2_msgs_check.mjs: @foxglove/omgidl-parser against
#     @foxglove/rosmsg);
#   - a live run with launch.sh --ros2 on its own domain: `skyforge_monitor --list` sees every
#     topic also as rt/skyforge/<topic> of type skyforge_msgs::msg::dds_::<Type>_, and a ROS 2
#     participant (ros2_check.mjs: @foxglove/ros2, a ROS 2 implementation in TypeScript; not
#     `ros2 topic echo`, which Debian 12 does not package) subscribes to /skyforge/learner_stats,
#     /skyforge/actor_stats (keyed in Skyforge: its mirror is unkeyed) and the latched
#     /skyforge/policy_weights (large, fragmented, sequences), and decodes them with the
#     generated definitions (the stage, written once at the start, never reaches it:
#     @foxglove/rtps takes no historical sample from a transient-local writer, measured here);
#   - without --ros2 no rt/ topic exists.
# Exit 77 (ctest SKIP) where node's packages or python3-rosidl are missing, after what runs without.
#   ros2_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
here="$(dirname "${BASH_SOURCE[0]}")"
source "$here/../e2e/run_lib.sh"
source "$here/../e2e/node_tools_lib.sh"
setup_run 47
msgs="$bin/idl/skyforge_msgs"
mon="$bin/monitor/skyforge_monitor"
qos=(--qos "$src/deploy/qos/skyforge_qos.xml")
skipped=""
[[ -f "$msgs/package.xml" && -f "$msgs/CMakeLists.txt" && -f "$msgs/msg/LearnerStats.msg" ]] || fail "no generated skyforge_msgs in $msgs"
grep -q "rosidl_generate_interfaces" "$msgs/CMakeLists.txt" || fail "skyforge_msgs/CMakeLists.txt generates no interfaces"

if /usr/bin/python3 -c "import rosidl_adapter.parser" 2>/dev/null; then
  /usr/bin/python3 - "$msgs/msg" <<'PY' || fail "Debian's rosidl parser refused a generated .msg"
import glob, sys
from rosidl_adapter.parser import parse_message_file
files = sorted(glob.glob(sys.argv[1] + "/*.msg"))
assert len(files) >= 12, files
n = sum(len(parse_message_file("skyforge_msgs", f).fields) for f in files)
print(f"rosidl_adapter parsed {len(files)} messages, {n} fields")
PY
else
  skipped+=" rosidl-parser(python3-rosidl)"
fi
find_node_tools
[[ -n "$node_tools" ]] || { echo "SKIP: no node tools (deploy/install_node_tools.sh);${skipped:+ also skipped:$skipped}"; exit 77; }
node "$here/ros2_msgs_check.mjs" "$node_tools" "$src/idl/skyforge.idl" "$msgs/msg" || fail "the .msg files do not match the IDL"

sets=(--set 'trainer { num_envs: 4 total_steps: 100000000 eval_interval_steps: 100000000 }' --set 'distributed { stats_period_s: 0.25 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 2 \
  --domain "$domain" --run-dir "$run" --ros2 "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!
for (( i = 0; i < 120; i++ )); do above "$run/monitor/learner.csv" updates 100 && break; sleep 0.5; done
above "$run/monitor/learner.csv" updates 100 || fail "the run did not start updating within 60 s"
"$mon" --domain "$domain" "${qos[@]}" --list --duration 3 > "$tmp/list" 2>/dev/null || fail "--list"
for t in transitions policy_weights curriculum_stage actor_stats replay_stats learner_stats; do
  grep -Eq "^rt/skyforge/$t +skyforge_msgs::msg::dds_::[A-Za-z]+_ " "$tmp/list" || fail "--list lacks rt/skyforge/$t: $(cat "$tmp/list")"
done
grep -E "^rt/skyforge/(learner|actor)_stats" "$tmp/list"
node "$here/ros2_check.mjs" "$node_tools" "$domain" "$msgs/msg" \
  /skyforge/learner_stats=LearnerStats,/skyforge/actor_stats=ActorStats,/skyforge/policy_weights=PolicyWeights \
  --seconds 40 > "$tmp/ros2.json" 2> "$tmp/ros2.err" || fail "the ROS 2 subscriber: $(cat "$tmp/ros2.err")"
echo "ROS 2 subscriber (@foxglove/ros2): $(cat "$tmp/ros2.json")"
stop_run_killed

# Without --ros2: no rt/ topics.
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 1 \
  --domain "$domain" --run-dir "$run" --overwrite "${sets[@]}" > "$tmp/launch2.log" 2>&1 &
launcher_pid=$!
for (( i = 0; i < 120; i++ )); do above "$run/monitor/learner.csv" updates 100 && break; sleep 0.5; done
"$mon" --domain "$domain" "${qos[@]}" --list --duration 3 > "$tmp/list2" 2>/dev/null || fail "--list"
grep -q "^skyforge/learner_stats " "$tmp/list2" || fail "the second run's --list: $(cat "$tmp/list2")"
! grep -q "^rt/" "$tmp/list2" || fail "rt/ topics without --ros2: $(grep '^rt/' "$tmp/list2")"
stop_run_killed
[[ -z "$skipped" ]] || { echo "SKIP (the rest passed):$skipped"; exit 77; }
echo "PASS"
