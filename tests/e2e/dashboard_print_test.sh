#!/usr/bin/env bash
# dds_dashboard_print: the dashboard's print view. A short distributed run of the printing
# recipe (deploy/configs/print.pbtxt: replay, learner, 1 actor, monitor on an isolated domain,
# loopback) with an in-run evaluation every 3000 env steps; checks that the learner's
# evaluation arrives as a print (/api/evaluations: trajectory.print, a bead entry per point,
# the design extruding and some bead laid, the tip near its reference where the bead is laid),
# that the page draws the print view (from its DOM: #print data-print 1 and bead points), and
# saves a screenshot of it under the build directory (path printed). SIGINT then stops
# everything (exit 130, no process left, no shared-memory file).
# Exit 77 (ctest SKIP) where Chromium is missing or cannot start.
#   dashboard_print_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/run_lib.sh"
source "$(dirname "${BASH_SOURCE[0]}")/dashboard_lib.sh"
setup_run 37
t_start=$SECONDS
need_chrome
dashboard_port
# Evaluations of 2 trials early and often; the trials are whole training parts (up to a minute
# of flight each). The policy flies as a residual on the payload-tuned PID (env.residual_base)
# scaled to 1 %, so that the prints are the PID's whatever the young policy does: bead is laid.
sets=(--set 'trainer { total_steps: 100000000 eval_interval_steps: 3000 eval_episodes: 2 checkpoint_interval_steps: 0 }'
      --set 'env { residual_base: BASE_PID_PAYLOAD residual_scale: 0.01 }'
      --set 'distributed { stats_period_s: 0.5 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/print.pbtxt" \
  --actors 1 --domain "$domain" --run-dir "$run" --dashboard "$port" "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!
wait_dashboard_url

# Until the first evaluation has arrived.
ready() {
  curl -sf "${url}api/evaluations" -o "$tmp/evaluations.json" || return 1
  python3 -c 'import json, sys; e = json.load(open(sys.argv[1])); sys.exit(0 if e["evaluations"] and e["trajectory"] else 1)' "$tmp/evaluations.json"
}
for (( i = 0; i < 200; i++ )); do
  ready && break
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(tail -n 5 "$tmp/launch.log")"
  sleep 0.5
done
ready || fail "no evaluation reached the dashboard in time"
t_ready=$(( SECONDS - t_start ))

python3 - "$tmp/evaluations.json" <<'EOF' || fail "print evaluation check failed ($tmp/evaluations.json)"
import json, math, sys
ev = json.load(open(sys.argv[1]))
def need(cond, what):
    if not cond: sys.exit("FAIL: " + what)
e, tr = ev["evaluations"][-1], ev["trajectory"]
need(e["print"] is True and e["trials"] == 2, "evaluation fields %s" % e)
m = len(tr["t"])
need(tr["print"] is True and m >= 10, "trajectory print %s, %d points" % (tr.get("print"), m))
need(all(len(tr[k]) == m for k in ("x", "y", "z", "target_x", "target_y", "target_z", "bead")), "trajectory columns")
need(set(tr["bead"]) <= {0, 1, 2}, "bead values %s" % sorted(set(tr["bead"])))
ext = [i for i in range(m) if tr["bead"][i] > 0]
laid = [i for i in range(m) if tr["bead"][i] == 2]
need(len(ext) >= 10 and tr["bead"][0] == 0, "the design: %d extruding points, the first %d (the approach is travel)" % (len(ext), tr["bead"][0]))
# The residual policy at 1 % flies like the PID: it lays bead near the reference.
need(len(laid) >= 10, "bead laid at %d points" % len(laid))
err = [math.dist((tr["x"][i], tr["y"][i], tr["z"][i]), (tr["target_x"][i], tr["target_y"][i], tr["target_z"][i])) for i in laid]
need(sum(err) / len(err) < 0.05, "tip error where laid: mean %.3f m" % (sum(err) / len(err)))
print("api: print evaluation of %d points, %d extruding, %d laid, tip error %.1f mm where laid" % (m, len(ext), len(laid), 1000 * sum(err) / len(err)))
EOF

chrome --virtual-time-budget=8000 --window-size=1280,2200 --dump-dom "$url" > "$tmp/dom.html" ||
  fail "chromium --dump-dom failed: $(tail -n 5 "$tmp/chrome.log")"
python3 - "$tmp/dom.html" <<'EOF' || fail "DOM check failed (the page's DOM is in $tmp/dom.html)"
import sys
from html.parser import HTMLParser
found = {}
class P(HTMLParser):
    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id") in ("print", "print-card", "flight"): found[a["id"]] = a
P().feed(open(sys.argv[1]).read())
def need(cond, what):
    if not cond: sys.exit("FAIL: " + what)
p = found.get("print", {})
need(p.get("data-print") == "1", "print view not on: %s" % p)
need(int(p.get("data-points", 0)) >= 10, "print view bead points %s" % p.get("data-points"))
need("display:none" not in found.get("print-card", {}).get("style", "").replace(" ", ""), "print card hidden")
need(int(found["flight"].get("data-points", 0)) >= 10, "no evaluation flight drawn")
print("page: print view with %s bead points, %s lost" % (p["data-points"], p.get("data-lost")))
EOF
mkdir -p "$bin/dashboard"
shot="$bin/dashboard/dashboard_print.png"
rm -f "$shot"
chrome --virtual-time-budget=8000 --window-size=1280,2700 --hide-scrollbars --screenshot="$shot" "$url" >/dev/null ||
  fail "chromium --screenshot failed: $(tail -n 5 "$tmp/chrome.log")"
[[ -s "$shot" ]] || fail "no screenshot"
left=$(chrome_left)
[[ -z "$left" ]] || { kill -KILL $left 2>/dev/null; fail "chromium processes left: $left"; }

stop_run_killed
echo "ready after ${t_ready} s; screenshot: $shot"
echo "test time $(( SECONDS - t_start )) s"
echo "PASS"
