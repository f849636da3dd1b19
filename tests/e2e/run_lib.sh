# Shared by the tests that run the distributed system through deploy/launch.sh (sourced):
#   setup_run OFFSET   domain from the pid + OFFSET, a temp dir ($tmp, $run), the /dev/shm
#                      listing at the start ($tmp/shm_before), cleanup on exit
#   fail MSG           print, show the tail of every process log, exit 1
#   col FILE NAME      column index of NAME in a CSV header;  max_of FILE NAME  its maximum
#   left_processes     command-line files of Skyforge processes still running on $domain
#   (SKYFORGE_KEEP_RUN=DIR keeps a copy of the run directory there when the test ends)
launcher_pid=""
setup_run() {
  domain=$(( 20 + ($$ + $1) % 200 ))
  tmp="$(mktemp -d)"
  run="$tmp/run"
  ls /dev/shm > "$tmp/shm_before"
  trap cleanup EXIT
}
#   remove_new_shm     removes the Fast DDS files in /dev/shm (port segments and mutexes,
#                      data-sharing segments) that were not there at the start: the tests are
#                      RUN_SERIAL, so they are this test's (SIGKILLed processes leave theirs,
#                      and Fast DDS sometimes leaves a port file after a clean stop); sets
#                      shm_removed to their number.
remove_new_shm() {
  local f n=0
  for f in $(comm -13 <(sort "$tmp/shm_before") <(ls /dev/shm | sort) | grep -E 'fastrtps|fast_datasharing|_mutex' || true); do
    rm -f "/dev/shm/$f"; n=$(( n + 1 ))
  done
  shm_removed=$n
}
cleanup() {
  [[ -n "$launcher_pid" ]] && kill -TERM "$launcher_pid" 2>/dev/null && wait "$launcher_pid" 2>/dev/null
  [[ -f "$tmp/shm_before" ]] && remove_new_shm
  # SKYFORGE_KEEP_RUN=DIR: keep the run (logs, monitor CSVs) there for a post-mortem.
  [[ -n "${SKYFORGE_KEEP_RUN:-}" && -d "$run" ]] && mkdir -p "$SKYFORGE_KEEP_RUN" && cp -r "$run" "$SKYFORGE_KEEP_RUN/"
  rm -rf "$tmp"
}
fail() { echo "FAIL: $*"; [[ -d "$run/logs" ]] && tail -n 5 "$run"/logs/*.log; exit 1; }
col() { head -1 "$1" | tr ',' '\n' | grep -n -x "$2" | cut -d: -f1; }
max_of() { awk -F, -v c="$(col "$1" "$2")" 'NR > 1 && $c + 0 > m { m = $c + 0 } END { print m + 0 }' "$1"; }
# (The pattern's \x00 are NUL bytes only in real command lines, so grep never matches itself.)
left_processes() {
  grep -l -a -P "skyforge_(replay|learner|actor|monitor)\x00.*--domain\x00${domain}\x00" /proc/[0-9]*/cmdline 2>/dev/null || true
}
#   above FILE NAME N  the column NAME of FILE has reached a value > N (for polling)
above() { [[ -s "$1" && $(max_of "$1" "$2") -gt $3 ]]; }
#   stop_run_killed    SIGINT to the launcher: exit 130, no process of $domain left, and the
#                      shared-memory files a SIGKILLed process leaves (Fast DDS cannot remove
#                      them) removed (remove_new_shm).
stop_run_killed() {
  kill -INT "$launcher_pid"; wait "$launcher_pid"; local rc=$?; launcher_pid=""
  [[ $rc -eq 130 ]] || fail "launcher exit status $rc after SIGINT, expected 130"
  local left; left=$(left_processes)
  [[ -z "$left" ]] || fail "processes left: $left"
  remove_new_shm
}
