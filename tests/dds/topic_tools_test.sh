#!/usr/bin/env bash
# dds_topic_tools: skyforge_monitor's topic tools on a live run (deploy/launch.sh, own domain):
#   --list names every topic with its type and the processes writing and reading it;
#   --echo prints valid JSON lines (summarised arrays, --full whole ones, --count N);
#   --record writes MCAP (the stats topics; the data topics; launch.sh --record, the run's own;
#   a recorder killed with SIGKILL), read by the ecosystem's reference code where it is
#   installed (mcap_check.mjs: @mcap/core's indexed and CRC-checking readers, every message
#   decoded against the file's IDL schema and compared with --echo's view of it); --replay
#   publishes a recording again on a second domain, where a plain monitor records it to its
#   CSVs as if the run were live; damaged, cut, killed and SKYREC01 (earlier) files replay;
#   bad input (unknown topic, foreign or damaged recordings) exits 2 or is skipped and counted.
#   topic_tools_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/run_lib.sh"
setup_run 37
mon="$bin/monitor/skyforge_monitor"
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

sets=(--set 'trainer { num_envs: 4 total_steps: 100000000 eval_interval_steps: 20000 eval_episodes: 5 }' --set 'distributed { stats_period_s: 0.25 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --actors 2 --record \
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

# An in-run evaluation first, so that the recordings hold one (the topic is latched).
for (( i = 0; i < 120; i++ )); do [[ $(wc -l < "$run/eval.csv" 2>/dev/null || echo 0) -ge 2 ]] && break; sleep 0.5; done
[[ $(wc -l < "$run/eval.csv" 2>/dev/null || echo 0) -ge 2 ]] || fail "no in-run evaluation within 60 s"
# --record (MCAP) while the run trains, at once: the stats topics for 4 s; the big data topics
# (transitions, weights) for 2 s; and a recorder killed with SIGKILL after 3 s. Then one more
# to an existing name, which must go to rec.1.mcap instead of overwriting it.
"$mon" --domain "$domain" "${qos[@]}" --record "$tmp/rec.mcap" --duration 4 2> "$tmp/record.log" & rec_pid=$!
"$mon" --domain "$domain" "${qos[@]}" --record "$tmp/data.mcap" --topics transitions,policy_weights --duration 2 \
  2> "$tmp/record_data.log" & data_pid=$!
"$mon" --domain "$domain" "${qos[@]}" --record "$tmp/killed.mcap" > "$tmp/killed.log" 2>&1 & killed_pid=$!
sleep 3; kill -KILL "$killed_pid"; wait "$killed_pid" 2>/dev/null
wait "$rec_pid" || fail "--record: $(cat "$tmp/record.log")"
wait "$data_pid" || fail "--record --topics: $(cat "$tmp/record_data.log")"
"$mon" --domain "$domain" "${qos[@]}" --record "$tmp/rec.mcap" --count 1 --duration 10 2> "$tmp/again.log" || fail "--record again: $(cat "$tmp/again.log")"
grep -q "rec.mcap exists; recording to $tmp/rec.1.mcap instead" "$tmp/again.log" && [[ -s "$tmp/rec.1.mcap" ]] ||
  fail "a second --record to rec.mcap did not go to rec.1.mcap: $(cat "$tmp/again.log")"
grep -q "recorded [0-9]* sample(s)" "$tmp/record.log" || fail "--record did not report: $(cat "$tmp/record.log")"
tail -1 "$tmp/record.log"; tail -1 "$tmp/record_data.log"
stop_run_killed  # the run's own recorder (launch.sh --record) closes its file on the stop
n_learner=$(grep -o "skyforge/learner_stats [0-9]*" "$tmp/record.log" | cut -d' ' -f2)
[[ -n "$n_learner" && $n_learner -ge 8 ]] || fail "recorded $n_learner learner_stats samples in 4 s at 4 Hz"
grep -q "skyforge/transitions [1-9]" "$tmp/record_data.log" && grep -q "skyforge/policy_weights [1-9]" "$tmp/record_data.log" ||
  fail "--topics transitions,policy_weights recorded neither: $(tail -1 "$tmp/record_data.log")"
[[ -s "$run/recording.mcap" ]] && grep -q "recorded [0-9]* sample(s)" "$run/logs/recorder.log" ||
  fail "launch.sh --record left no closed recording: $(tail -3 "$run/logs/recorder.log")"
echo "the run's own recording: $(tail -1 "$run/logs/recorder.log" | sed 's/.*\] //')"

# --replay on a second domain: a plain monitor records the replayed samples to its CSVs as if the
# run were live, and --echo --full prints them for the reference reader's comparison below.
d2=$(( (domain + 101) % 200 + 20 ))
"$mon" --domain "$d2" "${qos[@]}" --csv-dir "$tmp/replayed" --quiet --duration 40 > "$tmp/mon2.log" 2>&1 &
mon_pid=$!
echo_pids=()
for t in learner_stats actor_stats evaluations; do
  "$mon" --domain "$d2" "${qos[@]}" --echo "$t" --full --duration 40 > "$tmp/echo_$t.jsonl" 2>/dev/null &
  echo_pids+=($!)
done
sleep 2  # the echoes discovered before anything is replayed (the stats are best effort)
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/rec.mcap" --speed 4 2> "$tmp/replay.log" || fail "--replay: $(cat "$tmp/replay.log")"
sleep 1
kill -INT "$mon_pid" "${echo_pids[@]}"; wait "$mon_pid" "${echo_pids[@]}"
rows=$(( $(wc -l < "$tmp/replayed/learner.csv") - 1 ))
echo "replayed: $(tail -1 "$tmp/replay.log" | sed 's/.*\] //'); the second monitor recorded $rows learner_stats rows of $n_learner"
[[ $rows -ge $(( n_learner * 9 / 10 )) ]] || fail "the monitor got $rows of $n_learner replayed learner_stats samples"

# The MCAP files with the ecosystem's reference code (deploy/install_node_tools.sh), where it is
# installed: @mcap/core's indexed and CRC-checking stream readers, every message decoded with
# @foxglove/omgidl-serialization against the file's own IDL schema, the echoed samples equal to
# the decoded ones field for field, and the channel metadata (QoS, writer).
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/node_tools_lib.sh"
find_node_tools
check="$(dirname "${BASH_SOURCE[0]}")/mcap_check.mjs"
if [[ -n "$node_tools" ]]; then
  node "$check" "$node_tools" "$tmp/rec.mcap" --expect skyforge/learner_stats,skyforge/actor_stats,skyforge/replay_stats \
    --echo "skyforge/learner_stats=$tmp/echo_learner_stats.jsonl" --echo "skyforge/actor_stats=$tmp/echo_actor_stats.jsonl" \
    --echo "skyforge/evaluations=$tmp/echo_evaluations.jsonl" > "$tmp/check_rec.json" 2> "$tmp/check.err" ||
    fail "reference reader on rec.mcap: $(cat "$tmp/check.err")"
  /usr/bin/python3 - "$tmp/check_rec.json" <<'PY' || fail "rec.mcap's channels: $(cat "$tmp/check_rec.json")"
import json, sys
d = json.load(open(sys.argv[1]))
ch = {c["topic"]: c for c in d["channels"]}
m = ch["skyforge/learner_stats"]["metadata"]
assert ch["skyforge/learner_stats"]["schema"] == "skyforge::msg::LearnerStats", ch
assert m["writer"] == "skyforge_learner" and m["reliability"] == "best_effort" and m["qos_profile"] == "stats_writer", m
assert ch["skyforge/actor_stats"]["metadata"]["writer"].startswith("skyforge_actor_"), ch
assert d["compared"]["skyforge/learner_stats"] >= 8 and d["compared"]["skyforge/evaluations"] >= 1, d["compared"]
assert d["metadata"] == ["skyforge", "skyforge_recording"], d["metadata"]
print("rec.mcap, read by @mcap/core:", d["bytes"], "bytes,", d["messages"], "messages in", d["chunks"], "chunks;",
      {t: c["messages"] for t, c in ch.items()}, "; echoed and equal:", d["compared"])
PY
  for f in "$tmp/data.mcap" "$run/recording.mcap" "$tmp/rec.1.mcap"; do
    node "$check" "$node_tools" "$f" > "$tmp/check_one.json" 2> "$tmp/check.err" || fail "reference reader on $f: $(cat "$tmp/check.err")"
    echo "$(basename "$f") read by @mcap/core: $(head -c 160 "$tmp/check_one.json")..."
  done
  node "$check" "$node_tools" "$tmp/killed.mcap" --killed > "$tmp/check_killed.json" 2> "$tmp/check.err" ||
    fail "reference reader on the killed recorder's file: $(cat "$tmp/check.err")"
  echo "killed recorder's file: $(cat "$tmp/check_killed.json")"
else
  echo "SKIP: the reference-reader checks (no node tools: deploy/install_node_tools.sh)"
fi

# A killed recorder's file replays up to its last flushed chunk.
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/killed.mcap" --speed 0 > "$tmp/killed_replay.log" 2>&1 ||
  fail "replay of the killed recorder's file: $(cat "$tmp/killed_replay.log")"
grep -q "the file ends early" "$tmp/killed_replay.log" && grep -q "replayed [1-9][0-9]* sample(s)" "$tmp/killed_replay.log" ||
  fail "the killed recorder's file: $(cat "$tmp/killed_replay.log")"
# A flipped byte inside the first chunk: that chunk is skipped and counted (and the reference
# stream reader reports the CRC), the rest replays; a file cut in half replays its first half.
/usr/bin/python3 - "$tmp/rec.mcap" "$tmp/flip.mcap" <<'PY'
import struct, sys
b = bytearray(open(sys.argv[1], "rb").read())
at = 8
while b[at] != 0x06:
    at += 9 + struct.unpack_from("<Q", b, at + 1)[0]
b[at + 49 + 30] ^= 0x5A  # inside the chunk's records (after its 49 bytes of head and fields)
open(sys.argv[2], "wb").write(b)
PY
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/flip.mcap" --speed 0 > "$tmp/flip.log" 2>&1 || fail "damaged recording: $(cat "$tmp/flip.log")"
grep -q "1 damaged chunk(s) skipped" "$tmp/flip.log" || fail "flipped byte not counted: $(cat "$tmp/flip.log")"
if [[ -n "$node_tools" ]]; then
  node "$check" "$node_tools" "$tmp/flip.mcap" > /dev/null 2> "$tmp/check.err" && fail "the reference reader took the flipped byte"
  grep -qi "crc" "$tmp/check.err" || fail "the reference reader failed on the flipped byte without a CRC error: $(cat "$tmp/check.err")"
fi
head -c $(( $(stat -c %s "$tmp/rec.mcap") / 2 )) "$tmp/rec.mcap" > "$tmp/cut.mcap"
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/cut.mcap" --speed 0 > "$tmp/cut.log" 2>&1 || fail "cut recording: $(cat "$tmp/cut.log")"
grep -q "the file ends early" "$tmp/cut.log" || fail "cut recording not reported: $(cat "$tmp/cut.log")"
# The format of earlier versions (SKYREC01) still replays, damage and all.
/usr/bin/python3 "$(dirname "${BASH_SOURCE[0]}")/skyrec01_from_mcap.py" "$tmp/rec.mcap" "$tmp/old.bin" \
  "$(grep -o 'TYPES_VERSION = [0-9]*' "$src/idl/skyforge.idl" | grep -o '[0-9]*$')" > /dev/null || fail "cannot write a SKYREC01 file"
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/old.bin" --speed 0 > "$tmp/old.log" 2>&1 || fail "SKYREC01 replay: $(cat "$tmp/old.log")"
grep -q "replayed $(grep -o 'recorded [0-9]*' "$tmp/record.log" | grep -o '[0-9]*') sample(s)" "$tmp/old.log" ||
  fail "SKYREC01 replay: $(cat "$tmp/old.log")"
cp "$tmp/old.bin" "$tmp/old_flip.bin"
printf '\xff' | dd of="$tmp/old_flip.bin" bs=1 seek=40 conv=notrunc 2>/dev/null
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/old_flip.bin" --speed 0 > "$tmp/old_flip.log" 2>&1 || fail "damaged SKYREC01: $(cat "$tmp/old_flip.log")"
grep -q "1 record(s) with a wrong checksum or layout skipped" "$tmp/old_flip.log" || fail "SKYREC01 flip not counted: $(cat "$tmp/old_flip.log")"

# Bad input.
"$mon" --domain "$d2" "${qos[@]}" --echo no_such_topic > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "unknown topic 'no_such_topic'; the topics are: skyforge/transitions" "$tmp/bad" || fail "unknown topic: exit $rc: $(cat "$tmp/bad")"
"$mon" --domain "$d2" "${qos[@]}" --echo actor_stats --list > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "exclude each other" "$tmp/bad" || fail "--echo with --list: exit $rc: $(cat "$tmp/bad")"
printf 'not a recording at all' > "$tmp/junk.bin"
"$mon" --domain "$d2" "${qos[@]}" --replay "$tmp/junk.bin" > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "is not a Skyforge recording" "$tmp/bad" || fail "junk recording: exit $rc: $(cat "$tmp/bad")"
"$mon" --domain "$d2" "${qos[@]}" --record "$tmp/no/such/dir/x.mcap" --duration 1 > "$tmp/bad" 2>&1; rc=$?
[[ $rc -eq 2 ]] && grep -q "cannot write" "$tmp/bad" || fail "unwritable --record: exit $rc: $(cat "$tmp/bad")"
left=$(left_processes); [[ -z "$left" ]] || fail "processes left: $left"
echo "PASS"
