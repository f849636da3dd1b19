# Shared by the dashboard tests (sourced after run_lib.sh's setup_run, which sets $tmp):
#   skip MSG            print and exit 77 (ctest SKIP)
#   chrome ARGS...      headless Chromium in a profile of its own under $tmp; `timeout` runs it
#                       in a process group of its own and kills the whole group (browser,
#                       zygote, renderers) if it hangs; its stderr goes to $tmp/chrome.log
#   chrome_left         pids of that profile's Chromium processes still running
#   need_chrome         skip unless chromium is installed and starts
#   dashboard_port      sets $port (a free loopback port) and $url
#   wait_dashboard_url  until $tmp/launch.log says the dashboard answers at $url (the launcher
#                       $launcher_pid still running), else fail
skip() { echo "SKIP: $*"; exit 77; }
# (The pattern's \x00 is a NUL byte only in real command lines, so grep never matches itself.)
chrome_left() { grep -l -a -P "user-data-dir=$tmp/chrome\x00" /proc/[0-9]*/cmdline 2>/dev/null | cut -d/ -f3 || true; }
chrome() {
  timeout -k 5 60 chromium --headless --no-sandbox --disable-gpu --no-first-run --no-default-browser-check \
    --disable-extensions --disable-background-networking --user-data-dir="$tmp/chrome" "$@" 2>>"$tmp/chrome.log"
}
need_chrome() {
  command -v chromium >/dev/null 2>&1 || skip "chromium is not installed (deploy/install_deps.sh installs it)"
  chrome --dump-dom about:blank > "$tmp/probe.html" || skip "chromium cannot start: $(tail -n 3 "$tmp/chrome.log")"
}
dashboard_port() {
  port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  url="http://127.0.0.1:$port/"
}
wait_dashboard_url() {
  local i
  for (( i = 0; i < 100; i++ )); do
    grep -q "dashboard at $url" "$tmp/launch.log" && return 0
    kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(cat "$tmp/launch.log")"
    sleep 0.1
  done
  fail "launch.sh did not print the dashboard URL: $(cat "$tmp/launch.log")"
}
