#!/usr/bin/env bash
# skyforge_sim end to end: flies the PID, writes a CSV with the documented columns, rejects
# bad input with a clear message and a non-zero exit.
set -euo pipefail
sim="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$sim" --help | grep -q -- "--waypoints" || fail "--help lacks --waypoints"

"$sim" --controller pid --stage C2 --start 0,0,1 --waypoints "1,0,1.5;1,1,1;0,1,2" -o "$tmp/t.csv" 2>"$tmp/log"
head -1 "$tmp/t.csv" | grep -q "^episode,t,x,y,z,vx,vy,vz,roll,pitch,yaw,ax,ay,az,mass" || fail "bad header"
tail -1 "$tmp/t.csv" | grep -q ",success$" || { cat "$tmp/log"; fail "PID did not reach the waypoints"; }
grep -q "success 1/1" "$tmp/log" || fail "no summary line"

# Same seed, same bytes.
"$sim" --controller pid --stage C4 -n 2 --seed 9 -o "$tmp/a.csv" 2>/dev/null
"$sim" --controller pid --stage C4 -n 2 --seed 9 -o "$tmp/b.csv" 2>/dev/null
cmp -s "$tmp/a.csv" "$tmp/b.csv" || fail "same seed gave different trajectories"

# An action file: hover for 10 steps.
printf 'roll,pitch,thrust\n' > "$tmp/act.csv"
for i in $(seq 10); do echo "0,0,-0.8038" >> "$tmp/act.csv"; done
"$sim" --controller actions --actions "$tmp/act.csv" -o "$tmp/h.csv" 2>/dev/null
[ "$(wc -l < "$tmp/h.csv")" -eq 12 ] || fail "action file: expected 12 lines"

# The vehicle the flight stack expects (every sim.plant range at the model's value).
nominal='sim { plant { attitude_response { lo: 0.154 hi: 0.154 } motor_time_constant { lo: 0.03 hi: 0.03 } command_latency { lo: 0 hi: 0 } observation_latency { lo: 0 hi: 0 } thrust_coeff_scale { lo: 1 hi: 1 } torque_coeff_scale { lo: 1 hi: 1 } inertia_scale { lo: 1 hi: 1 } mass_scale { lo: 1 hi: 1 } com_offset { lo: 0 hi: 0 } yaw_torque { lo: 0 hi: 0 } initial_yaw { lo: 0 hi: 0 } } }'
"$sim" --model rotor --controller pid --set "$nominal" --waypoints "0.5,0.5,1.5" -o "$tmp/r.csv" 2>/dev/null
tail -1 "$tmp/r.csv" | grep -q ",success$" || fail "rotor model PID did not reach the waypoint"
"$sim" --model rotor --controller hover --set "$nominal" --waypoints "0,0,3" -o "$tmp/hv.csv" 2>/dev/null
awk -F, 'NR > 1 { if ($6 * $6 + $7 * $7 + $8 * $8 > 0.01) bad = 1 } END { exit bad }' "$tmp/hv.csv" ||
  fail "the hover controller does not hold still on the nominal rotor plant"

expect_error() {  # expect_error <pattern> <args...>
  local pattern="$1"; shift
  set +e
  "$sim" "$@" -o "$tmp/x.csv" >"$tmp/out" 2>&1
  local rc=$?
  set -e
  [ "$rc" -ne 0 ] || fail "expected failure for: $*"
  grep -q -- "$pattern" "$tmp/out" || { cat "$tmp/out"; fail "missing message '$pattern' for: $*"; }
}
expect_error "not a number" --waypoints "1,x,2"
expect_error "expected x,y,z" --start "1,2"
expect_error "unknown stage" --stage C9
expect_error "cannot open config file" --config /nonexistent.pbtxt
echo 'sim { airframe { mass: -2 } }' > "$tmp/bad.pbtxt"
expect_error "sim.airframe.mass: must be > 0" --config "$tmp/bad.pbtxt"
echo 'sim { bogus: 1 }' > "$tmp/bad2.pbtxt"
expect_error "bad2.pbtxt:1:" --config "$tmp/bad2.pbtxt"
printf '0,0\n' > "$tmp/badact.csv"
expect_error "expected 3 values" --controller actions --actions "$tmp/badact.csv"
expect_error "needs --actions" --controller actions
echo "sim_cli: all checks passed"
