#!/usr/bin/env bash
# Transport benchmark of the distributed system: N actor processes in --bench-transport mode
# (the real publishing path: flow gate + reliable writer, synthetic valid transitions, no
# simulation) feeding the real skyforge_replay (validation + insert into the 1e6 ring), over
# shared memory and over UDP loopback. Prints, per case, the replay's ingest rate (what was
# stored, not what was sent), the actors' publish rates, and peak RSS of every process; at
# capacity (>= 1e6 stored) the replay's RSS against the raw transition bytes.
#
#   deploy/bench_transport.sh [--actors "1 2 4"] [--profiles "skyforge_local_shm skyforge_local"]
#                             [--batch 512] [--seconds 8]
# Not a test: a benchmark (numbers depend on the machine and its load).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
qos="${SKYFORGE_QOS_FILE:-$root/deploy/qos/skyforge_qos.xml}"
actors_list="1 2 4" profiles="skyforge_local_shm skyforge_local" batch=512 seconds=8
while [[ $# -gt 0 ]]; do
  case "$1" in
    --actors) actors_list="$2"; shift 2 ;;
    --profiles) profiles="$2"; shift 2 ;;
    --batch) batch="$2"; shift 2 ;;
    --seconds) seconds="$2"; shift 2 ;;
    -h|--help) sed -n '2,12p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench_transport.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
for b in replay/skyforge_replay actor/skyforge_actor; do
  [[ -x "$bin/$b" ]] || { echo "bench_transport.sh: missing $bin/$b (build first)" >&2; exit 2; }
done
tmp="$(mktemp -d)"
pids=()
cleanup() { for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
hwm() { awk '/VmHWM/ { printf "%.0f", $2 / 1024 }' "/proc/$1/status" 2>/dev/null; }

set_args=(--set "distributed { envs_per_actor: $batch steps_per_batch: 1 max_update_backlog: 0 actor_window: 16 }")
printf "%-18s %6s %8s | %14s %16s | %10s %s\n" profile actors batch "replay ingest" "sum of actors" "replay RSS" "actor RSS (MiB)"
for profile in $profiles; do
  for n in $actors_list; do
    domain=$(( 20 + ($$ + n) % 200 ))
    common=(--domain "$domain" --qos "$qos" --profile "$profile" "${set_args[@]}")
    "$bin/replay/skyforge_replay" "${common[@]}" > "$tmp/replay.log" 2>&1 &
    rpid=$!; pids=("$rpid")
    rm -f "$tmp"/actor_*.log
    apids=()
    for (( a = 0; a < n; a++ )); do
      "$bin/actor/skyforge_actor" "${common[@]}" --actor-id "$a" --bench-transport --duration "$seconds" --log-level warn \
        > "$tmp/actor_$a.log" 2>&1 &
      apids+=("$!"); pids+=("$!")
    done
    arss=""
    # Sample the actors' peak RSS just before they exit (VmHWM is gone once they are reaped).
    sleep "$(( seconds - 1 ))"
    for p in "${apids[@]}"; do arss+="$(hwm "$p") "; done
    for p in "${apids[@]}"; do wait "$p"; done
    rrss=$(hwm "$rpid")
    kill -TERM "$rpid"; wait "$rpid"; pids=()
    ingest=$(grep -o 'ingest [0-9]* transitions/s' "$tmp/replay.log" | awk '{print $2}')
    stored=$(grep -o 'stopping: [0-9]* transitions stored' "$tmp/replay.log" | awk '{print $2}')
    sent=$(cat "$tmp"/actor_*.log | grep -o '[0-9.]* transitions/s' | awk '{s += $1} END {printf "%.0f", s}')
    printf "%-18s %6d %8d | %10.2f M/s %12.2f M/s | %6s MiB %s\n" "$profile" "$n" "$batch" \
      "$(awk -v x="${ingest:-0}" 'BEGIN{print x / 1e6}')" "$(awk -v x="${sent:-0}" 'BEGIN{print x / 1e6}')" \
      "$rrss" "$arss"
    if [[ "${stored:-0}" -ge 1000000 ]]; then
      echo "  replay at capacity: $stored stored; $(grep -o 'storage [0-9.]* MiB for [0-9]* slots ([0-9]* B each)' "$tmp/replay.log"); raw transition bytes 1e6 x 121 B = 115.4 MiB; peak RSS $rrss MiB = $(awk -v r="$rrss" 'BEGIN{printf "%.2f", r / 115.4}') x raw"
    fi
    grep -h "error\|warn" "$tmp"/*.log | head -3
  done
done
