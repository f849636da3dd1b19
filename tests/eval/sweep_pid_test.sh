#!/usr/bin/env bash
# The robustness sweep end to end on the payload-tuned PID (fast: no policy to train):
# deploy/robustness.sh --pid on td3_small's config, 10 trials per point. Checks that every axis
# of learner/sweep.h is there with its points, that the PID flies the nominal plant, that the
# physics shows (more wind: a larger settled error; more command latency: no smaller), that the
# governor keeps the speed near its bound, that the plot is written, and that bad arguments exit 2.
# Usage: sweep_pid_test.sh <source dir> <build dir>
set -euo pipefail
src="${1:?usage: sweep_pid_test.sh <source dir> <build dir>}"
bin="${2:?usage: sweep_pid_test.sh <source dir> <build dir>}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
source "$(dirname "${BASH_SOURCE[0]}")/plot_python.sh"
export SKYFORGE_BIN="$bin" SKYFORGE_PYTHON="$py"
rb="$src/deploy/robustness.sh"
cfg="$src/deploy/configs/td3_small.pbtxt"

"$rb" --pid "$cfg" --trials 10 --out "$tmp/pid" > "$tmp/log" 2>&1 || { cat "$tmp/log"; fail "robustness.sh --pid exited with $?"; }
for f in sweep.csv sweep.md sweep.json sweep.png; do [ -s "$tmp/pid/$f" ] || fail "$f not written"; done
[ "$(head -c 8 "$tmp/pid/sweep.png" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] || fail "sweep.png is not a PNG"

"$py" - "$tmp/pid/sweep.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
def fail(msg):
    sys.exit(f"FAIL: {msg}")
axes = ["attitude_response", "motor_time_constant", "command_latency", "mass", "thrust_coeff", "wind", "noise",
        "initial_yaw"]
got = list(dict.fromkeys(r["axis"] for r in rows))
if got != axes:
    fail(f"axes {got}, expected {axes}")
if {r["controller"] for r in rows} != {"PID payload-tuned"}:
    fail(f"controllers {sorted({r['controller'] for r in rows})}")
def pts(axis):
    return {float(r["value"]): r for r in rows if r["axis"] == axis}
# The issue's ranges: inner loop 0.03-0.3 s, motors 0.01-0.08 s, latency 0-2, mass -20..+60 %,
# thrust coefficient +-20 %, wind 0-3 m/s, noise x0-2, initial yaw +-pi.
ends = {"attitude_response": (0.03, 0.3), "motor_time_constant": (0.01, 0.08), "command_latency": (0, 2),
        "mass": (0.8, 1.6), "thrust_coeff": (0.8, 1.2), "wind": (0, 3), "noise": (0, 2)}
for axis, (lo, hi) in ends.items():
    v = sorted(pts(axis))
    if abs(v[0] - lo) > 1e-6 or abs(v[-1] - hi) > 1e-6:
        fail(f"{axis} spans {v[0]}..{v[-1]}, expected {lo}..{hi}")
yaw = sorted(pts("initial_yaw"))
if yaw[0] > -3.14 or yaw[-1] < 3.14:
    fail(f"initial_yaw spans {yaw[0]}..{yaw[-1]}")
# Every point has its trials; the training ranges mark nominal points on every axis.
for r in rows:
    if int(r["trials"]) != 10:
        fail(f"{r['axis']}={r['value']}: {r['trials']} trials")
for axis in axes:
    if not any(r["nominal"] == "1" for r in rows if r["axis"] == axis):
        fail(f"{axis}: no nominal point")
# The nominal plant (wind 0 is that point on the wind axis): the PID arrives every time, within 2 cm.
n = pts("wind")[0.0]
if float(n["success_rate"]) < 1.0 or float(n["mean_error"]) > 0.02 or int(n["crashes"]) != 0:
    fail(f"nominal plant: success {n['success_rate']}, settled error {n['mean_error']}, crashes {n['crashes']}")
w = pts("wind")
if not float(w[3.0]["mean_error"]) > float(w[0.0]["mean_error"]):
    fail(f"3 m/s wind settles no worse than calm: {w[3.0]['mean_error']} vs {w[0.0]['mean_error']}")
lat = pts("command_latency")
if float(lat[2.0]["mean_error"]) < float(lat[0.0]["mean_error"]):
    fail(f"two periods of latency settle better than none: {lat[2.0]['mean_error']} vs {lat[0.0]['mean_error']}")
# The heading does not matter to a controller flying in the heading's frame.
e = [float(r["mean_error"]) for r in pts("initial_yaw").values()]
if max(e) - min(e) > 0.002:
    fail(f"settled error varies with the initial yaw: {e}")
for r in rows:
    if float(r["peak_speed_mps"]) > 2.7:
        fail(f"{r['axis']}={r['value']}: peak speed {r['peak_speed_mps']} m/s (cruise bound 2)")
print(f"sweep_pid_test: {len(rows)} points checked")
PY
grep -q "^\*\*wind\*\* (m/s)" "$tmp/pid/sweep.md" || fail "sweep.md has no wind table"

# Bad input: a clear message and exit 2.
expect_error() {  # expect_error <pattern> <args...>
  local pattern="$1"; shift
  set +e
  "$rb" "$@" > "$tmp/err" 2>&1
  local rc=$?
  set -e
  [ "$rc" -eq 2 ] || { cat "$tmp/err"; fail "expected exit status 2, got $rc for: $*"; }
  grep -q -- "$pattern" "$tmp/err" || { cat "$tmp/err"; fail "missing message '$pattern' for: $*"; }
}
expect_error "no run directory" "$tmp/nowhere"
expect_error "has no config.pbtxt" "$tmp"
expect_error "--trials must be a positive integer" --pid "$cfg" --out "$tmp/x" --trials 0
expect_error "unknown option" --bogus
expect_error "--pid needs --out" --pid "$cfg"
echo "sweep_pid_test: all checks passed"
