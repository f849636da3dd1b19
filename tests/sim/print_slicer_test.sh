#!/usr/bin/env bash
# skyforge_print end to end on real slicer output: deploy/print_parts.sh writes the two target
# parts (deploy/parts.py), slices them with slic3r, and prints each with the payload-tuned PID on
# the model's own plant with measurement noise; every layer completes without a crash, the bead
# stays within 2 cm of the design on average (the PID measures 6-7 mm here) and covers more
# than half of it, and every output is written (print.json with its fields, bead.csv, trace.csv,
# layers.csv, a top view per layer, the 3-D view). prusa-slicer's G-code of the box prints too.
# A sim.plant --set on the model's own plant moves that factor (80 ms of latency: a worse bead).
# Bad input exits 2 with a message. Exit 77 (skipped) when slic3r is not installed.
#   print_slicer_test.sh BIN_DIR SOURCE_DIR
set -euo pipefail
bin="$1" src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v slic3r >/dev/null || { echo "SKIP: slic3r not installed (deploy/install_deps.sh --test-tools)"; exit 77; }
cd "$src"
SKYFORGE_BIN="$bin" deploy/print_parts.sh -o "$tmp/p" --seeds 1 --controllers pid_payload --conditions noise \
  --plant nominal > "$tmp/run.log" 2>&1 || fail "print_parts.sh failed: $(tail -5 "$tmp/run.log")"
cat "$tmp/p/summary.md"
python3 - "$tmp/p" <<'PY' || exit 1
import json, os, sys
out = sys.argv[1]
need = ["layers", "layers_completed", "mean_deposition_error_m", "p95_deposition_error_m", "max_deposition_error_m",
        "coverage", "linear_density_error", "material_kg", "print_time_s", "crashes"]
for part in ("box_wall", "cylinder_wall"):
    d = os.path.join(out, part, "pid_payload", "noise", "seed_1")
    j = json.load(open(os.path.join(d, "print.json")))
    missing = [k for k in need if k not in j]
    assert not missing, f"{part}: print.json lacks {missing}"
    assert j["layers"] == 10 and j["layers_completed"] == 10, f"{part}: layers {j['layers_completed']}/{j['layers']}"
    assert j["crashes"] == 0, f"{part}: crashed"
    assert j["mean_deposition_error_m"] < 0.02, f"{part}: mean error {j['mean_deposition_error_m']}"
    assert j["coverage"] > 0.5, f"{part}: coverage {j['coverage']}"
    assert j["mean_deposition_error_m"] <= j["p95_deposition_error_m"] <= j["max_deposition_error_m"], part
    assert abs(j["material_kg"] - j["part_material_kg"]) < 1e-6, f"{part}: fed {j['material_kg']} of {j['part_material_kg']}"
    for f in ["bead.csv", "trace.csv", "layers.csv", "part_3d.svg"] + [f"layer_{k}.svg" for k in range(10)]:
        p = os.path.join(d, f)
        assert os.path.getsize(p) > 100, f"{part}: {f} missing or empty"
    rows = sum(1 for _ in open(os.path.join(d, "bead.csv"))) - 1
    assert rows > 1000, f"{part}: bead.csv has {rows} rows"
    print(f"{part}: mean {1000*j['mean_deposition_error_m']:.1f} mm, p95 {1000*j['p95_deposition_error_m']:.1f} mm, "
          f"coverage {100*j['coverage']:.1f} %, {rows} bead rows")
PY
p="$bin/learner/skyforge_print"
if command -v prusa-slicer >/dev/null && timeout 300 prusa-slicer --export-gcode --layer-height 0.3 --first-layer-height 0.3 \
    --skirts 0 --perimeters 1 --fill-density 0% --top-solid-layers 0 --bottom-solid-layers 0 --output "$tmp/ps.gcode" \
    "$tmp/p/box_wall.stl" > "$tmp/ps.log" 2>&1; then
  "$p" --gcode "$tmp/ps.gcode" --scale 10 --speed 0.2 --plant nominal --noise --no-figures -o "$tmp/ps" > "$tmp/ps_print.log" 2>&1 ||
    fail "prusa-slicer's box did not print: $(cat "$tmp/ps_print.log")"
  grep -q "print: done, layers 10/10" "$tmp/ps_print.log" || fail "prusa-slicer's box: $(cat "$tmp/ps_print.log")"
  echo "prusa-slicer: $(grep '^print:' "$tmp/ps_print.log")"
else
  echo "prusa-slicer not installed or not working here: only slic3r's G-code printed"
fi

# One factor of the model's own plant moved (--plant nominal with a sim.plant --set): two periods
# of command latency, calm, a worse bead than the model's own, deterministically.
one() {  # one NAME [ARGS...]: the box, calm, payload-tuned PID, model's plant; prints the mean error
  local name="$1"; shift
  "$p" --gcode "$tmp/p/box_wall.gcode" --scale 10 --speed 0.2 --plant nominal --no-figures -o "$tmp/$name" "$@" > "$tmp/$name.log" 2>&1 ||
    fail "$name: $(cat "$tmp/$name.log")"
  python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["mean_deposition_error_m"])' "$tmp/$name/print.json"
}
own=$(one own) late=$(one late --set 'sim { plant { command_latency { lo: 2 hi: 2 } } }') again=$(one again)
python3 -c "import sys; own, late, again = map(float, sys.argv[1:]); assert late > 2 * own and own == again, (own, late, again)" \
  "$own" "$late" "$again" || fail "nominal plant $own m, with 80 ms latency $late m, again $again m"
echo "one factor moved: the model's plant $own m, with 80 ms of command latency $late m"

# Bad input: exit 2 and a message naming it.
bad() {  # bad WHAT PATTERN ARGS...
  local what="$1" pattern="$2"; shift 2
  set +e; "$p" "$@" > "$tmp/bad.log" 2>&1; local rc=$?; set -e
  [[ $rc -eq 2 ]] || fail "$what: exit $rc, expected 2: $(cat "$tmp/bad.log")"
  grep -q -- "$pattern" "$tmp/bad.log" || fail "$what: no '$pattern' in: $(cat "$tmp/bad.log")"
}
g="$tmp/p/box_wall.gcode"
bad "missing file" "nowhere.gcode" --gcode "$tmp/nowhere.gcode" -o "$tmp/x"
bad "negative speed" "speed" --gcode "$g" --speed -1 -o "$tmp/x"
bad "no output" "out" --gcode "$g"
printf 'G1 X10 Y0 F600\nG1 X10 Y10\n' > "$tmp/travel.gcode"
bad "no extrusion" "no extruding segment" --gcode "$tmp/travel.gcode" -o "$tmp/x"
printf 'G1 X10 Y0 E1 F600\nG1 Xabc Y2\n' > "$tmp/malformed.gcode"
bad "malformed line" "malformed.gcode:2" --gcode "$tmp/malformed.gcode" -o "$tmp/x"
bad "wind without a windy stage" "has no wind" --gcode "$g" --wind --set 'curriculum { stage { name: "P_print" print_task: true } }' -o "$tmp/x"
bad "scale with a CSV" "G-code only" --csv "$tmp/x.csv" --scale 10 -o "$tmp/x"
bad "unknown controller" "controller" --gcode "$g" --controller mpc -o "$tmp/x"
echo "PASS: both parts printed from slic3r's G-code; bad input refused"
