#!/usr/bin/env bash
# End-to-end benchmark of distributed training: for each case, a real training run
# (deploy/launch.sh: replay, learner, N actors, monitor) for a fixed wall time, then a summary
# from the monitor's CSVs and the processes' exit logs:
#   env steps/s (all actors), transitions/s into the replay, samples/s to the learner,
#   updates/s, weights broadcast latency (publish in the learner -> applied in an actor, p50 and
#   p99 over every weights message after the first), policy lag at the replay (p50/p99/max, in
#   policy updates), and peak RSS of every process.
#
#   deploy/bench_distributed.sh [--actors "1 2 4"] [--profiles "skyforge_local"] [--seconds 60]
#                               [--config deploy/configs/td3_small.pbtxt] [--set SNIPPET]...
# Not a test: a benchmark (numbers depend on the machine and its load).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
actors_list="1 2 4" profiles="skyforge_local" seconds=60 config="$root/deploy/configs/td3_small.pbtxt"
sets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --actors) actors_list="$2"; shift 2 ;;
    --profiles) profiles="$2"; shift 2 ;;
    --seconds) seconds="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    -h|--help) sed -n '2,13p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench_distributed.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
tmp="$(mktemp -d)"
lpid=""
ls /dev/shm > "$tmp/shm_before"
# Fast DDS files the runs left in /dev/shm (a port file now and then after a clean stop): those
# that are new and mapped by no live process (another run on the machine keeps its own).
remove_left_shm() {
  local mapped f
  mapped=$(cat /proc/[0-9]*/maps 2>/dev/null | grep -o '/dev/shm/[^ ]*' | sort -u)
  for f in $(comm -13 <(sort "$tmp/shm_before") <(ls /dev/shm | sort) | grep -E 'fastrtps|fast_datasharing|_mutex' || true); do
    grep -qx "/dev/shm/$f" <<<"$mapped" || rm -f "/dev/shm/$f"
  done
}
cleanup() {
  [[ -n "$lpid" ]] && kill -TERM "$lpid" 2>/dev/null && wait "$lpid" 2>/dev/null
  remove_left_shm
  rm -rf "$tmp"
}
trap cleanup EXIT

# stat FILE COLUMN [skip_seconds] -> "mean p50 p99 max" of COLUMN over rows after skip_seconds
stat() {
  awk -F, -v name="$2" -v skip="${3:-0}" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == name) c = i; next }
    $1 >= skip && $c != "" { print $c + 0 }' "$1" | sort -g |
    awk '{ v[n++] = $1; s += $1 } END { if (n == 0) { print "- - - -"; exit }
      printf "%.3g %.3g %.3g %.3g\n", s / n, v[int(n * 0.5)], v[int(n * 0.99)], v[n - 1] }'
}
printf "%-16s %3s | %9s %9s %9s %8s | %15s | %17s | %s\n" profile N "steps/s" "ingest/s" "sample/s" "upd/s" \
  "weights p50/p99" "lag p50/p99/max" "peak RSS MiB (replay learner actors...)"
for profile in $profiles; do
  for n in $actors_list; do
    run="$tmp/run_${profile}_$n"
    env --default-signal=INT "$root/deploy/launch.sh" --config "$config" --actors "$n" --profile "$profile" \
      --run-dir "$run" --domain $(( 20 + ($$ + n) % 200 )) "${sets[@]}" \
      --set 'trainer { total_steps: 1000000000 eval_interval_steps: 0 checkpoint_interval_steps: 0 }' \
      --set 'distributed { stats_period_s: 1 }' > "$tmp/launch.log" 2>&1 &
    lpid=$!
    sleep "$seconds"
    kill -INT "$lpid"; wait "$lpid"; lpid=""
    skip=$(( seconds / 4 ))  # leave out the start (replay filling, first episodes)
    a="$run/monitor/actors.csv" r="$run/monitor/replay.csv" l="$run/monitor/learner.csv"
    # Sum of the actors' steps/s per stats period, averaged: total env steps over the window.
    steps=$(awk -F, -v skip="$skip" 'NR == 1 { for (i = 1; i <= NF; i++) { if ($i == "env_steps") c = i; if ($i == "actor_id") k = i }; next }
      $1 >= skip { if (!($k in first)) { first[$k] = $c; t0[$k] = $1 } last[$k] = $c; t1[$k] = $1 }
      END { for (k in first) if (t1[k] > t0[k]) s += (last[k] - first[k]) / (t1[k] - t0[k]); printf "%.0f", s }' "$a")
    ingest=$(stat "$r" insert_rate "$skip" | awk '{print $1}')
    sample=$(stat "$l" samples_per_second "$skip" | awk '{print $1}')
    upd=$(stat "$l" updates_per_second "$skip" | awk '{print $1}')
    w50=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "weights_latency_p50_ms") c = i; next } $c > 0 { print $c }' "$a" | sort -g | awk '{v[n++] = $1} END {if (n) printf "%.3g", v[int(n / 2)]; else print "-"}')
    w99=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "weights_latency_p99_ms") c = i; next } $c > 0 { print $c }' "$a" | sort -g | awk '{v[n++] = $1} END {if (n) printf "%.3g", v[int(n * 0.99)]; else print "-"}')
    lag=$(stat "$r" policy_lag_p99 "$skip")
    lag50=$(stat "$r" policy_lag_p50 "$skip" | awk '{print $2}')
    lagmax=$(stat "$r" policy_lag_max "$skip" | awk '{print $4}')
    rss=$(grep -ho 'peak RSS [0-9.]* MiB' "$run/logs/replay.log" "$run/logs/learner.log" "$run"/logs/actor_*.log | awk '{printf "%.0f ", $3}')
    printf "%-16s %3d | %9s %9s %9s %8s | %6s / %6s ms | %5s / %5s / %5s | %s\n" "$profile" "$n" "$steps" "$ingest" \
      "$sample" "$upd" "$w50" "$w99" "$lag50" "$(awk '{print $3}' <<<"$lag")" "$lagmax" "$rss"
  done
done
