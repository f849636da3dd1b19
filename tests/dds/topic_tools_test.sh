#!/usr/bin/env bash
# dds_topic_tools: skyforge_monitor's topic tools on a live run (deploy/launch.sh, own domain):
#   --list names every topic with its type and the processes writing and reading it;
#   --echo prints valid JSON lines (summarised arrays, --full whole ones, --count N);
#   --record writes the stats topics to a file, and --replay publishes them again on a second
#   domain, where a plain monitor records them to its CSVs as if the run were live;
#   bad input (unknown topic, foreign or damaged recordings) exits 2 or is skipped and counted.
#   topic_tools_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/run_lib.sh"
setup_run 37
mon="$bin/learner/skyforge_monitor"
qos=(--qos "$src/deploy/qos/skyforge_qos.xml")
json_ok() {  # every line of $1 parses as JSON with the envelope keys
  /usr/bin/python3 - "$1" <<'PY'
import json, sys
n = 0
for line in open(sys.argv[1]):
    d = json.loads(line)
    assert set(d) == {"t_s", "topic", "writer", "sample"}, d.keys()
    assert d["sample"]["schema_version"] >= 1
    n += 1
assert n > 0
PY
}

sets=(--set 'trainer { num_envs: 4 total_steps: 100000000 eval_interval_steps: 100000000 }' --set 'distributed { stats_period_s: 0.25 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 2 \
  --domain "$domain" --run-dir "$run" "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!
for (( i = 0; i < 120; i++ )); do above "$run/monitor/learner.csv" updates 100 && break; sleep 0.5; done
above "$run/monitor/learner.csv" updates 100 || fail "the run did not start updating within 60 s"

# --list: every topic, its type, who writes and reads it.
"$mon" --domain "$domain" "${qos[@]}" --list --duration 3 > "$tmp/list" 2>"$tmp/list.err" || fail "--list failed: $(cat "$tmp/list.err")"
cat "$tmp/list"
for t in transitions episodes replay_flow sample_requests sample_batches priority_updates policy_weights curriculum_stage \
         actor_stats replay_stats learner_stats; do
  grep -q "^skyforge/$t " "$tmp/list" || fail "--list lacks skyforge/$t"
done
grep -E "^skyforge/transitions +skyforge::msg::TransitionBatch .*skyforge_actor_0, skyforge_actor_1 \| skyforge_replay" "$tmp/list" >/dev/null ||
  fail "--list: transitions are not written by both actors and read by the replay"
grep -E "^skyforge/policy_weights .*skyforge_learner \| skyforge_actor_0, skyforge_actor_1" "$tmp/list" >/dev/null ||
  fail "--list: weights are not written by the learner and read by both actors"

# --echo: JSON lines; long arrays summarised; --full lists them whole.
"$mon" --domain "$domain" "${qos[@]}" --echo actor_stats --count 4 --duration 20 > "$tmp/echo_stats" 2>/dev/null || fail "--echo actor_stats"
[[ $(wc -l < "$tmp/echo_stats") -eq 4 ]] || fail "--count 4 printed $(wc -l < "$tmp/echo_stats") lines"
json_ok "$tmp/echo_stats" || fail "--echo actor_stats printed lines that are not JSON: $(head -2 "$tmp/echo_stats")"
grep -q '"writer":"skyforge_actor_[01]"' "$tmp/echo_stats" || fail "--echo does not name the writer"
echo "sample --echo line: $(head -1 "$tmp/echo_stats")"
"$mon" --domain "$domain" "${qos[@]}" --echo skyforge/transitions --count 1 --duration 20 > "$tmp/echo_tx" 2>/dev/null || fail "--echo transitions"
json_ok "$tmp/echo_tx" || fail "--echo transitions: not JSON"
grep -q '"obs":{"n":[0-9]*,"min":' "$tmp/echo_tx" || fail "--echo transitions: obs not summarised: $(cut -c1-300 "$tmp/echo_tx")"
"$mon" --domain "$domain" "${qos[@]}" --echo policy_weights --full --count 1 --duration 20 > "$tmp/echo_w" 2>/dev/null || fail "--echo policy_weights"
/usr/bin/python3 - "$tmp/echo_w" <<'PY' || fail "--echo policy_weights --full: params do not match layer_sizes"
import json, sys
s = json.loads(open(sys.argv[1]).readline())["sample"]
l = s["layer_sizes"]
assert len(s["params"]) == sum(a * b + b for a, b in zip(l, l[1:])), (l, len(s["params"]))
PY

# --record the stats topics, then stop the run.
"$mon" --domain "$domain" "${qos[@]}" --record "$tmp/rec.bin" --duration 4 2> "$tmp/record.log" || fail "--record: $(cat "$tmp/record.log")"
grep -q "recorded [0-9]* sample(s)" "$tmp/record.log" || fail "--record did not report: $(cat "$tmp/record.log")"
cat "$tmp/record.log" | tail -1
stop_run_killed
n_learner=$(grep -o "skyforge/learner_stats [0-9]*" "$tmp/record.log" | cut -d' ' -f2)
[[ -n "$n_learner" && $n_learner -ge 8 ]] || fail "recorded $n_learner learner_stats samples in 4 s at 4 Hz"

# --replay on a second domain into a plain monitor: its learner.csv gets the recorded samples.
d2=$(( (domain + 101) % 200 + 20 ))
"$mon" --domain "$d2" "${qos[@]}" --csv-dir "$tmp/replayed" --quiet --duration 30 > "$tmp/mon2.log" 2>&1 &
mon_pid=$!
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/rec.bin" --speed 4 2> "$tmp/replay.log" || fail "--replay: $(cat "$tmp/replay.log")"
kill -INT "$mon_pid"; wait "$mon_pid"
rows=$(( $(wc -l < "$tmp/replayed/learner.csv") - 1 ))
echo "replayed: $(tail -1 "$tmp/replay.log" | sed 's/.*\] //'); the second monitor recorded $rows learner_stats rows of $n_learner"
[[ $rows -ge $(( n_learner * 9 / 10 )) ]] || fail "the monitor got $rows of $n_learner replayed learner_stats samples"

# Bad input.
"$mon" --domain "$d2" "${qos[@]}" --echo no_such_topic > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "unknown topic 'no_such_topic'; the topics are: skyforge/transitions" "$tmp/bad" || fail "unknown topic: exit $rc: $(cat "$tmp/bad")"
"$mon" --domain "$d2" "${qos[@]}" --echo actor_stats --list > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "exclude each other" "$tmp/bad" || fail "--echo with --list: exit $rc: $(cat "$tmp/bad")"
printf 'not a recording at all' > "$tmp/junk.bin"
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/junk.bin" > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "is not a Skyforge recording" "$tmp/bad" || fail "junk recording: exit $rc: $(cat "$tmp/bad")"
# A flipped byte in the first record's body: that record is skipped and counted, the rest replays;
# a file cut in the middle of a record replays what comes before it.
cp "$tmp/rec.bin" "$tmp/flip.bin"
printf '\xff' | dd of="$tmp/flip.bin" bs=1 seek=40 conv=notrunc 2>/dev/null
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/flip.bin" --speed 0 > "$tmp/flip.log" 2>&1 || fail "damaged recording: $(cat "$tmp/flip.log")"
grep -q "1 record(s) with a wrong checksum or layout skipped" "$tmp/flip.log" || fail "flipped byte not counted: $(cat "$tmp/flip.log")"
head -c $(( $(stat -c %s "$tmp/rec.bin") - 7 )) "$tmp/rec.bin" > "$tmp/cut.bin"
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/cut.bin" --speed 0 > "$tmp/cut.log" 2>&1 || fail "cut recording: $(cat "$tmp/cut.log")"
grep -q "the last record is cut short" "$tmp/cut.log" || fail "cut recording not reported: $(cat "$tmp/cut.log")"
left=$(left_processes); [[ -z "$left" ]] || fail "processes left: $left"
echo "PASS"
