#!/usr/bin/env bash
# Replay-restart trials: how often a SIGKILLed and restarted skyforge_replay is never reached
# again by its peers (the shared-memory wedge of docs/DDS.md, "Known problems"). Each trial
# starts deploy/launch.sh (td3_small, 2 actors, snapshots every second), waits for training,
# kills the replay, waits for the restarted one to reload its snapshot and then for 500 more
# learner updates within 40 s: OK, or WEDGED, when it dumps every process's /dev/shm mappings
# (a peer writing into a "(deleted)" port segment is the wedge) and the logs into OUT/trial_<i>.
# A busy loop runs beside the trials (the wedge needs load). Not a ctest test: minutes long.
#   deploy/restart_trials.sh [--trials N] [--profile P] [--out DIR]
#   e.g. deploy/restart_trials.sh --trials 20 --profile skyforge_local_shm
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}" trials=10 profile=skyforge_local out="${TMPDIR:-/tmp}/skyforge_restart_trials"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --trials) trials="${2:?}"; shift 2 ;;
    --profile) profile="${2:?}"; shift 2 ;;
    --out) out="${2:?}"; shift 2 ;;
    -h|--help) sed -n '2,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "restart_trials.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[[ "$trials" =~ ^[0-9]+$ && $trials -ge 1 ]] || { echo "restart_trials.sh: --trials must be >= 1" >&2; exit 2; }
source "$root/tests/e2e/run_lib.sh"
now_ms() { date +%s%3N; }
wait_for() { local deadline=$(( $(now_ms) + $1 * 1000 )); shift; while [[ $(now_ms) -lt $deadline ]]; do "$@" && return 0; sleep 0.1; done; return 1; }
( while :; do :; done ) & busy=$!
trap 'kill $busy 2>/dev/null' EXIT

trial() {  # trial I: one kill and restart, in a subshell (its EXIT trap, run_lib's cleanup, stops the run); prints the verdict
  setup_run $(( RANDOM % 100 ))
  local pid_pat="skyforge_replay\x00.*--domain\x00${domain}\x00"
  SKYFORGE_BIN="$bin" env --default-signal=INT "$root/deploy/launch.sh" -c "$root/deploy/configs/td3_small.pbtxt" \
    --actors 2 --domain "$domain" --run-dir "$run" --profile "$profile" \
    --set 'trainer { total_steps: 100000000 eval_interval_steps: 0 checkpoint_interval_steps: 0 }' \
    --set 'distributed { stats_period_s: 0.25 learner_checkpoint_period_s: 1 replay_snapshot_period_s: 1 }' \
    > "$tmp/launch.log" 2>&1 &
  launcher_pid=$!
  training() { above "$run/monitor/learner.csv" updates 1500 && compgen -G "$run/replay/replay_*.ckpt" >/dev/null; }
  wait_for 150 training || { echo "no training"; return; }
  kill -KILL "$(grep -l -a -P "$pid_pat" /proc/[0-9]*/cmdline 2>/dev/null | head -1 | cut -d/ -f3)"
  reloaded() { sed -n '/--- restarted by launch.sh/,$p' "$run/logs/replay.log" | grep -q "replay: reloaded"; }
  wait_for 30 reloaded || { echo "no reload"; return; }
  sleep 1
  local upd t0; upd=$(max_of "$run/monitor/learner.csv" updates) t0=$(now_ms)
  if wait_for 40 above "$run/monitor/learner.csv" updates $(( upd + 500 )); then
    echo "OK ($(( $(now_ms) - t0 )) ms to 500 more updates)"
  else
    echo "WEDGED"
    local dir="$out/trial_$1" p
    mkdir -p "$dir"
    for p in $(left_processes); do
      p="${p#/proc/}"; p="${p%/cmdline}"
      { echo "== $p $(tr '\0' ' ' < "/proc/$p/cmdline" | cut -c1-120)"; grep /dev/shm "/proc/$p/maps" | awk '{print $6, $7}' | sort -u; } >> "$dir/maps.txt"
    done
    cp -r "$run/logs" "$dir/"
  fi
}
wedged=0
for (( i = 1; i <= trials; i++ )); do
  verdict=$(trial "$i")
  echo "trial $i ($profile): $verdict"
  [[ "$verdict" == WEDGED ]] && wedged=$(( wedged + 1 ))
done
echo "$profile: $wedged of $trials trials wedged$([[ $wedged -gt 0 ]] && echo " (mappings in $out)")"
