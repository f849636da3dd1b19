#!/usr/bin/env bash
# dds_dashboard: the live dashboard (skyforge_monitor --http, deploy/launch.sh --dashboard) on a
# short distributed run (replay, learner, 2 actors, monitor on an isolated domain, loopback).
# Checks /api/state and /api/history (every process heard, a curriculum stage change, time series
# that grow), loads the page in headless Chromium and reads from its DOM that every chart drew
# data points and that the stage is shown, saves a screenshot under the build directory (path
# printed; the API's answers and the page's DOM beside it), and checks the refusals: a port in
# use (the monitor and the launcher: exit 2), a bad HOST:PORT. SIGINT then stops everything
# (exit 130, no process left, no shared-memory file).
# Exit 77 (ctest SKIP) where Chromium is missing or cannot start.
#   dashboard_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/run_lib.sh"
source "$(dirname "${BASH_SOURCE[0]}")/dashboard_lib.sh"
setup_run 31
t_start=$SECONDS
need_chrome
dashboard_port
# Promotion on training episodes after every 5, whatever their outcome: stage changes within
# seconds. Stats 4 times a second, so the series fill quickly.
sets=(--set 'curriculum { enabled: true gate: TRAINING_EPISODES window: 5 promote_success_rate: 0 }'
      --set 'trainer { total_steps: 100000000 eval_interval_steps: 4000 eval_episodes: 4 checkpoint_interval_steps: 0 }'
      --set 'distributed { weights_every_updates: 50 stats_period_s: 0.25 }')
SKYFORGE_BIN="$bin" env --default-signal=INT "$src/deploy/launch.sh" -c "$src/deploy/configs/waypoints.pbtxt" \
  --actors 2 --domain "$domain" --run-dir "$run" --dashboard "$port" "${sets[@]}" > "$tmp/launch.log" 2>&1 &
launcher_pid=$!
wait_dashboard_url  # the launcher prints the URL once the monitor serves it

# Until the run has learner updates, both actors, the replay and a stage change, seen by the API,
# and 40 learner stats (10 s at 4 Hz) for the curves to have a shape in the screenshot.
ready() {
  curl -sf "${url}api/state" -o "$tmp/state.json" && curl -sf "${url}api/history" -o "$tmp/history.json" || return 1
  python3 - "$tmp/state.json" "$tmp/history.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1])); h = json.load(open(sys.argv[2]))
l = s["learner"]
ok = l and l["updates"] > 200 and s["replay"] and len(s["actors"]) == 2 and s["stage"] is not None and s["stage"] >= 1
ok = ok and s["evaluations"] >= 2
sys.exit(0 if ok and h["learner"]["samples"] >= 40 else 1)
EOF
}
for (( i = 0; i < 150; i++ )); do
  ready && break
  kill -0 "$launcher_pid" 2>/dev/null || fail "launcher exited early: $(tail -n 5 "$tmp/launch.log")"
  sleep 0.4
done
ready || fail "the run did not reach a stage change with updates in time: $(cat "$tmp/state.json" 2>/dev/null | head -c 600)"
t_ready=$(( SECONDS - t_start ))

# The JSON for scripts: /api/state (what the monitor knows now) and /api/history (the series).
curl -sf "${url}api/state" -o "$tmp/state.json" || fail "GET /api/state failed"
curl -sf "${url}api/history" -o "$tmp/history.json" || fail "GET /api/history failed"
curl -sf "${url}api/evaluations" -o "$tmp/evaluations.json" || fail "GET /api/evaluations failed"
python3 - "$tmp/state.json" "$tmp/history.json" "$tmp/evaluations.json" <<'EOF' || fail "API check failed"
import json, sys
s = json.load(open(sys.argv[1])); h = json.load(open(sys.argv[2])); ev = json.load(open(sys.argv[3]))
def need(cond, what):
    if not cond: sys.exit("FAIL: " + what)
need(s["summary"].startswith("monitor: participants="), "summary")
need(s["rejected"] == 0, "rejected samples: %s" % s["rejected"])
need(s["participants_alive"] >= 4, "participants alive %s (replay, learner, 2 actors)" % s["participants_alive"])
names = {p["name"] for p in s["participants"]}
need({"skyforge_replay", "skyforge_learner"} <= names, "participants %s" % sorted(names))
need(not s["learner"]["stale"] and not s["replay"]["stale"], "learner or replay stale")
need(all(not a["stale"] and a["env_steps"] > 0 and a["policy_lag"] is not None for a in s["actors"]), "actors %s" % s["actors"])
need(len(s["stage_changes"]) >= 1 and s["stage_changes"][-1]["to"] == s["stage"], "stage changes %s" % s["stage_changes"])
L = h["learner"]; cols = L["columns"]
n = len(cols["t_s"])
need(L["samples"] >= 5 and n >= 5, "learner samples %s" % L["samples"])
for c in ("run_env_steps", "updates", "critic_loss", "actor_loss", "mean_q", "recent_return", "recent_success", "stage", "updates_per_second"):
    need(len(cols[c]) == n, "learner column %s" % c)
need(all(a <= b for a, b in zip(cols["t_s"], cols["t_s"][1:])), "t_s not increasing")
need(all(a <= b for a, b in zip(cols["run_env_steps"], cols["run_env_steps"][1:])), "run_env_steps not increasing")
need(cols["updates"][-1] > cols["updates"][0], "updates do not grow")
need(sorted(h["actors"]) == ["0", "1"], "actor tables %s" % sorted(h["actors"]))
need(len(h["replay"]["columns"]["size"]) >= 3 and h["replay"]["columns"]["size"][-1] > 0, "replay size series")
kinds = {e["kind"] for e in h["events"]}
need("promotion" in kinds and "participant" in kinds, "events %s" % kinds)
# The learner's evaluations (skyforge/evaluations): results in order, the newest flight whole.
E = ev["evaluations"]
need(len(E) >= 2 and s["evaluation"] == E[-1], "evaluations %s / state %s" % (len(E), s.get("evaluation")))
need(all(a["env_steps"] < b["env_steps"] for a, b in zip(E, E[1:])), "evaluations not in step order")
need(all(0 <= e["success_rate"] <= 1 and e["trials"] == 4 and e["stage_name"] for e in E), "evaluation fields %s" % E[-1])
tr = ev["trajectory"]
m = len(tr["t"])
need(m >= 10 and all(len(tr[k]) == m for k in ("x", "y", "z", "target_x", "target_y", "target_z")), "trajectory columns")
need(all(a < b for a, b in zip(tr["t"], tr["t"][1:])), "trajectory time not increasing")
print("api: learner %d rows (%d samples), stage %d after %d stage changes, %d events, %d evaluations, flight of %d points" %
      (n, L["samples"], s["stage"], len(s["stage_changes"]), len(h["events"]), len(E), m))
EOF
# The page and its assets come from the binary.
for p in "" vendor/uPlot.iife.min.js vendor/uPlot.min.css vendor/uPlot.LICENSE; do
  code=$(curl -s -o /dev/null -w '%{http_code}' "$url$p")
  [[ "$code" == 200 ]] || fail "GET /$p: HTTP $code"
done
[[ $(curl -s -o /dev/null -w '%{http_code}' "${url}no/such/page") == 404 ]] || fail "an unknown path is not 404"

# The page in a headless browser: it polls every 2 s; virtual time lets it refresh a few times.
chrome --virtual-time-budget=8000 --window-size=1280,1600 --dump-dom "$url" > "$tmp/dom.html" ||
  fail "chromium --dump-dom failed: $(tail -n 5 "$tmp/chrome.log")"
python3 - "$tmp/dom.html" <<'EOF' || fail "DOM check failed (the page's DOM is in $tmp/dom.html)"
import sys
from html.parser import HTMLParser
charts, found = {}, {}
class P(HTMLParser):
    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id", "").startswith("chart-"): charts[a["id"][6:]] = (int(a.get("data-points", 0)), int(a.get("data-series", 0)))
        if a.get("id") in ("stage", "promotions", "evaluations", "flight") or tag == "body": found[a.get("id") or tag] = a
P().feed(open(sys.argv[1]).read())
def need(cond, what):
    if not cond: sys.exit("FAIL: " + what)
need(int(found["body"].get("data-refreshes", 0)) >= 1, "the page never refreshed")
need(len(charts) >= 15, "charts %s" % sorted(charts))
empty = sorted(c for c, (pts, ser) in charts.items() if pts == 0 or ser == 0)
need(not empty, "charts without data: %s" % empty)
need(charts["return"][1] == 3 and charts["actor_rate"][1] == 2, "series per chart: return %s, actor_rate %s" % (charts["return"], charts["actor_rate"]))
stage = found["stage"].get("data-stage", "")
need(stage.isdigit() and int(stage) >= 1, "stage shown: '%s'" % stage)
need(int(found["promotions"].get("data-count", 0)) >= 1, "no stage change listed")
need(int(found["evaluations"].get("data-count", 0)) >= 1, "no evaluation listed")
need(int(found["flight"].get("data-points", 0)) >= 10, "no evaluation flight drawn")
print("page: %d charts, %d data points in all, stage %s shown, %s refreshes" %
      (len(charts), sum(p for p, _ in charts.values()), stage, found["body"]["data-refreshes"]))
EOF
mkdir -p "$bin/dashboard"
shot="$bin/dashboard/dashboard.png"
rm -f "$shot"
cp "$tmp/state.json" "$tmp/history.json" "$tmp/dom.html" "$bin/dashboard/"  # beside it, for a look afterwards
chrome --virtual-time-budget=8000 --window-size=1280,2000 --hide-scrollbars --screenshot="$shot" "$url" >/dev/null ||
  fail "chromium --screenshot failed: $(tail -n 5 "$tmp/chrome.log")"
python3 - "$shot" <<'EOF' || fail "bad screenshot $shot"
import struct, sys
b = open(sys.argv[1], "rb").read()
assert b[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
w, h = struct.unpack(">II", b[16:24])
assert (w, h) == (1280, 2000) and len(b) > 20000, (w, h, len(b))
EOF
left=$(chrome_left)
[[ -z "$left" ]] || { kill -KILL $left 2>/dev/null; fail "chromium processes left: $left"; }

# Refusals, exit status 2: the port in use (the monitor; the launcher before it starts anything),
# a malformed address.
"$bin/monitor/skyforge_monitor" --domain "$domain" --http "127.0.0.1:$port" --duration 1 > "$tmp/busy.log" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "Address already in use" "$tmp/busy.log" || fail "monitor on a port in use: exit $rc, $(cat "$tmp/busy.log")"
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" -c "$src/deploy/configs/td3_small.pbtxt" --domain "$domain" \
  --run-dir "$tmp/run2" --dashboard "$port" > "$tmp/busy_launch.log" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "already in use" "$tmp/busy_launch.log" && [[ ! -d "$tmp/run2" ]] ||
  fail "launch.sh --dashboard on a port in use: exit $rc, $(cat "$tmp/busy_launch.log")"
"$bin/monitor/skyforge_monitor" --http "localhost:http" --duration 1 > "$tmp/bad.log" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "expected \[HOST:\]PORT" "$tmp/bad.log" || fail "--http localhost:http: exit $rc, $(cat "$tmp/bad.log")"

stop_run_killed
curl -s -o /dev/null "$url" && fail "the dashboard still answers after the run stopped"
echo "ready after ${t_ready} s; screenshot: $shot"
echo "test time $(( SECONDS - t_start )) s"
echo "PASS"
