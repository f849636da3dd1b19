#!/usr/bin/env bash
# soak_many_actors: a bounded soak with more actors than cores. deploy/launch.sh runs replay,
# learner, 5 actors and the monitor (td3_small with a 20k-transition replay, so the ring is full
# after ~15 s even at 1.3k transitions/s and memory should be flat after that) for SOAK_SECONDS
# (default 120) on an isolated domain. Every ~2 s the VmRSS of every Skyforge process of the run is sampled from
# /proc/PID/status. Checks, after the first third (warm-up: buffers fill, DDS pools and the
# allocator reach their working size):
#   - memory: for each process, mean RSS over the last third <= mean over the middle third +
#     max(3 MiB, 3 %). A leak of r MiB/s separates the two means by 40 s x r, so this catches
#     ~75 KiB/s and up (e.g. 1 KiB per transition batch at the ~100-200 batches/s here), while the
#     growth seen between thirds in healthy runs (allocator arenas, DDS payload pools: replay and
#     learner +0.00..+0.10 MiB, actors and monitor <= +0.19 MiB; the replay's snapshots, every
#     distributed.replay_snapshot_period_s = 30 s, add ~4 MiB spikes that 2-s samples catch in
#     either third: +0.81 MiB seen; with a 50k ring still filling in the middle third the replay
#     showed +0.2..+0.8 MiB, hence the 20k ring) stays well below it. The
#     last third must also not set a new peak more than 3 MiB above the middle one. The
#     least-squares slope over the last two thirds is printed too (healthy here: <= 5 KiB/s, up to
#     32 KiB/s for the replay when a snapshot spike falls late).
#   - rates: the replay's insert_rate and the learner's updates_per_second (monitor CSVs) over the
#     last third are >= 70 % of the middle third's (a decay from growing per-operation cost shows
#     as a steady fall; healthy runs here moved by -17 % to +21 % between thirds, with other jobs
#     sharing the 2 cores; under ctest it runs alone, RUN_SERIAL); every actor
#     still steps in the last third; nothing rejected; no actor died (no restart).
# Prints each process's peak RSS (and VmHWM), the rates and the RSS of each third. SIGINT to the
# launcher then stops everything (exit 130, no process of the domain left, none of the /dev/shm
# files those processes mapped left behind; any that are get removed).
#   soak_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/../e2e/run_lib.sh"
setup_run 57
soak_s="${SOAK_SECONDS:-120}"
actors=5

: > "$tmp/shm_mine"  # the /dev/shm files our processes mapped (other jobs on this machine may use DDS too)
sets=(--set 'trainer { total_steps: 1000000000 eval_interval_steps: 0 checkpoint_interval_steps: 0 }'
      --set 'replay { capacity: 20000 }'
      --set 'distributed { stats_period_s: 0.5 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" \
  --actors "$actors" --domain "$domain" --run-dir "$run" "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!

# name of a Skyforge process from its command line: replay, learner, monitor, actor_N
proc_name() {
  tr '\0' ' ' < "/proc/$1/cmdline" 2>/dev/null |
    awk '{ n = $1; sub(".*/skyforge_", "", n)
           if (n == "actor") for (i = 2; i <= NF; i++) if ($i == "--actor-id") n = "actor_" $(i + 1)
           print n }'
}
samples="$tmp/rss.txt"  # t_s name pid rss_kib
: > "$samples"
t0=$(date +%s%3N)
next=0
while true; do
  t=$(( $(date +%s%3N) - t0 ))
  [[ $t -ge $(( soak_s * 1000 )) ]] && break
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(tail -n 5 "$tmp/launch.log")"
  if [[ $t -ge $next ]]; then
    for f in $(left_processes); do
      p=$(cut -d/ -f3 <<<"$f")
      rss=$(awk '/^VmRSS:/ { print $2 }' "/proc/$p/status" 2>/dev/null)
      [[ -n "$rss" ]] && echo "$(( t / 1000 )).$(( t % 1000 / 100 )) $(proc_name "$p") $p $rss" >> "$samples"
      grep -o '/dev/shm/[^ ]*' "/proc/$p/maps" 2>/dev/null >> "$tmp/shm_mine"
    done
    next=$(( next + 2000 ))
  fi
  sleep 0.2
done
# Peak (VmHWM) of each process just before the stop.
hwm=$(for f in $(left_processes); do p=$(cut -d/ -f3 <<<"$f")
        echo "$(proc_name "$p") $(awk '/^VmHWM:/ { print $2 }' "/proc/$p/status" 2>/dev/null)"; done | sort)

kill -INT "$launcher_pid"; wait "$launcher_pid"; rc=$?; launcher_pid=""
[[ $rc -eq 130 ]] || fail "launcher exit status $rc after SIGINT, expected 130"
left=$(left_processes)
[[ -z "$left" ]] || fail "processes left: $left"
grep -q "restarting" "$tmp/launch.log" && fail "an actor died and was restarted: $(grep restarting "$tmp/launch.log")"
grep -q -i "killing" "$tmp/launch.log" && fail "the launcher had to SIGKILL a process"

# ---- memory ----
n_proc=$(awk '{ print $2 }' "$samples" | sort -u | wc -l)
[[ $n_proc -eq $(( actors + 3 )) ]] || fail "sampled $n_proc processes, expected $(( actors + 3 )): $(awk '{ print $2 }' "$samples" | sort -u | tr '\n' ' ')"
report=$(awk -v T="$soak_s" '
  { t = $1; n = $2; r = $4 / 1024; if (r > peak[n]) peak[n] = r
    if (t >= T / 3) { sn[n]++; st[n] += t; sr[n] += r; stt[n] += t * t; str[n] += t * r }
    if (t >= T / 3 && t < 2 * T / 3) { ms[n] += r; mk[n]++; if (r > mp[n]) mp[n] = r }
    if (t >= 2 * T / 3) { ls[n] += r; lk[n]++; if (r > lp[n]) lp[n] = r } }
  END { bad = 0
    for (n in peak) {
      if (!mk[n] || !lk[n]) { printf "FAIL %s: no samples in a third\n", n; bad = 1; continue }
      m = ms[n] / mk[n]; l = ls[n] / lk[n]; margin = m * 0.03; if (margin < 3) margin = 3
      ok = (l <= m + margin && lp[n] <= mp[n] + 3)
      if (!ok) bad = 1
      d = sn[n] * stt[n] - st[n] * st[n]; slope = d > 0 ? (sn[n] * str[n] - st[n] * sr[n]) / d * 1024 : 0
      printf "%s %-9s peak %6.1f MiB  middle third mean %6.1f (max %6.1f)  last third mean %6.1f (max %6.1f)  growth %+5.2f MiB (limit %.1f), slope %+.1f KiB/s\n",
             ok ? "  " : "FAIL", n, peak[n], m, mp[n], l, lp[n], l - m, margin, slope }
    exit bad }' "$samples" | sort -k2)
mem_ok=$?
echo "RSS per process (VmRSS every 2 s, $(wc -l < "$samples") samples):"
echo "$report"
echo "VmHWM before the stop (KiB): $(tr '\n' ',' <<<"$hwm")"
[[ $mem_ok -eq 0 ]] || fail "memory grew between the middle and the last third (see above)"

# ---- rates (monitor CSVs; t_s is seconds since the monitor started, about when we did) ----
third_means() {  # FILE COLUMN -> "middle last"
  awk -F, -v c="$(col "$1" "$2")" -v T="$soak_s" 'NR > 1 {
      if ($1 >= T / 3 && $1 < 2 * T / 3) { m += $c; mk++ } else if ($1 >= 2 * T / 3 && $1 < T) { l += $c; lk++ } }
    END { printf "%.1f %.1f", mk ? m / mk : 0, lk ? l / lk : 0 }' "$1"
}
r="$run/monitor/replay.csv" l="$run/monitor/learner.csv" a="$run/monitor/actors.csv"
read -r ins_mid ins_last <<<"$(third_means "$r" insert_rate)"
read -r upd_mid upd_last <<<"$(third_means "$l" updates_per_second)"
echo "replay insert rate: middle third $ins_mid/s, last third $ins_last/s; learner: $upd_mid -> $upd_last updates/s"
awk -v m="$ins_mid" -v l="$ins_last" 'BEGIN { exit !(m > 0 && l >= 0.7 * m) }' || fail "replay insert rate decayed: $ins_mid -> $ins_last"
awk -v m="$upd_mid" -v l="$upd_last" 'BEGIN { exit !(m > 0 && l >= 0.7 * m) }' || fail "learner update rate decayed: $upd_mid -> $upd_last"
rej=$(max_of "$r" rejected)
[[ $rej -eq 0 ]] || fail "replay rejected $rej messages"
grep -q "rejected=0" "$run/logs/monitor.log" || fail "the monitor rejected samples: $(grep 'monitor:' "$run/logs/monitor.log")"
# Every actor still stepped in the last third.
steps=$(awk -F, -v ci="$(col "$a" actor_id)" -v cs="$(col "$a" env_steps)" -v T="$soak_s" 'NR > 1 && $1 >= 2 * T / 3 {
    if (!($ci in lo)) lo[$ci] = $cs; hi[$ci] = $cs }
  END { for (i in lo) printf "%s:%d ", i, hi[i] - lo[i] }' "$a")
echo "env steps per actor in the last third: $steps"
[[ $(wc -w <<<"$steps") -eq $actors ]] || fail "not every actor reported in the last third: $steps"
grep -q -E '(^| )[0-9]+:0( |$)' <<<"$steps" && fail "an actor made no progress in the last third: $steps"
updates=$(max_of "$l" updates); inserted=$(max_of "$r" inserted)

# Segments and locks of our processes must be gone after the clean stop. Port files
# (fastrtps_port<N>) are shared by every participant that talks to that port, and Fast DDS
# leaves one now and then when all of its users exit at the same moment (seen once in three
# clean-clone CI runs with these 8 processes): those are removed and reported, not failed on.
left_shm="" left_ports=""
for f in $(sort -u "$tmp/shm_mine"); do
  [[ -e "$f" ]] || continue
  rm -f "$f"
  if [[ "$f" == */fastrtps_port* ]]; then left_ports+="$f "; else left_shm+="$f "; fi
done
[[ -z "$left_ports" ]] || echo "note: Fast DDS left port files of this run (removed now): $left_ports"
[[ -z "$left_shm" ]] || fail "shared-memory files of this run's processes left behind (removed now): $left_shm"
echo "PASS: $soak_s s with $actors actors on $(nproc) cores: $inserted transitions, $updates updates, memory flat, rates steady"
