#!/usr/bin/env bash
# skyforge_toolpath on real slicer output: two parts written as ASCII STL here (a 40 x 40 x 2 mm
# hollow square box wall, 2 mm thick, and a 20 mm x 3 mm cylinder) are sliced at 0.2 mm layers by
# slic3r and by prusa-slicer (each one that is installed and runs), read with --scale 10, and
# checked: layers = height / layer height (+-1), the extrusion's bounding box is the part's at
# scale 10, there is extrusion and travel, the commands it does not model are listed (not an
# error), and the written CSV path reads back into the same path. Bad input exits 2.
# Exit 77 (skipped) when neither slicer is installed and working.
set -euo pipefail
tool="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v python3 >/dev/null || { echo "SKIP: python3 not found"; exit 77; }

# The parts, in mm: name, height and size (x y) for the checks.
python3 - "$tmp" <<'EOF'
import math, sys
out = sys.argv[1]

def write(name, tris):
    with open(f"{out}/{name}.stl", "w") as f:
        f.write(f"solid {name}\n")
        for a, b, c in tris:
            u = [b[i] - a[i] for i in range(3)]
            v = [c[i] - a[i] for i in range(3)]
            n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
            l = math.sqrt(sum(x * x for x in n)) or 1.0
            f.write("facet normal %g %g %g\n outer loop\n" % tuple(x / l for x in n))
            for p in (a, b, c):
                f.write("  vertex %.6f %.6f %.6f\n" % tuple(p))
            f.write(" endloop\nendfacet\n")
        f.write(f"endsolid {name}\n")

def quad(a, b, c, d):  # counter-clockwise seen from outside
    return [(a, b, c), (a, c, d)]

# Hollow square box wall: outer 40 x 40, inner 36 x 36, 2 mm high.
h = 2.0
outer = [(0, 0), (40, 0), (40, 40), (0, 40)]
inner = [(2, 2), (38, 2), (38, 38), (2, 38)]
tris = []
for k in range(4):
    o0, o1 = outer[k], outer[(k + 1) % 4]
    i0, i1 = inner[k], inner[(k + 1) % 4]
    tris += quad((*o0, 0), (*o1, 0), (*o1, h), (*o0, h))      # outer wall, normal outwards
    tris += quad((*i0, 0), (*i0, h), (*i1, h), (*i1, 0))      # inner wall, normal into the hole
    tris += quad((*o0, h), (*o1, h), (*i1, h), (*i0, h))      # top ring
    tris += quad((*o0, 0), (*i0, 0), (*i1, 0), (*o1, 0))      # bottom ring
write("box", tris)

# Cylinder: radius 10, 3 mm high, 96 sides.
n, r, h = 96, 10.0, 3.0
ring = [(r * math.cos(2 * math.pi * k / n), r * math.sin(2 * math.pi * k / n)) for k in range(n)]
tris = []
for k in range(n):
    a, b = ring[k], ring[(k + 1) % n]
    tris += quad((*a, 0), (*b, 0), (*b, h), (*a, h))
    tris.append(((0, 0, h), (*a, h), (*b, h)))
    tris.append(((0, 0, 0), (*b, 0), (*a, 0)))
write("cylinder", tris)
EOF

# Slices $2.stl with slicer $1 into $3; returns non-zero (with the log in $3.log) if it fails.
slice() {
  local slicer="$1" model="$tmp/$2.stl" out="$3"
  local common=(--layer-height 0.2 --first-layer-height 0.2 --skirts 0)
  local cmd
  case "$slicer" in
    slic3r) cmd=(slic3r "${common[@]}" --output "$out" "$model") ;;
    prusa-slicer) cmd=(prusa-slicer --export-gcode "${common[@]}" --output "$out" "$model") ;;
  esac
  if timeout 120 "${cmd[@]}" >"$out.log" 2>&1 && [ -s "$out" ]; then return 0; fi
  # A slicer that wants a display: once more under a virtual one where there is one.
  if command -v xvfb-run >/dev/null && timeout 120 xvfb-run -a "${cmd[@]}" >>"$out.log" 2>&1 && [ -s "$out" ]; then
    return 0
  fi
  return 1
}

checked=0
for slicer in slic3r prusa-slicer; do
  if ! command -v "$slicer" >/dev/null; then
    echo "SKIP $slicer: not installed"
    continue
  fi
  for part in "box 2 40 40" "cylinder 3 20 20"; do
    read -r name height sx sy <<<"$part"
    g="$tmp/$slicer-$name.gcode"
    if ! slice "$slicer" "$name" "$g"; then
      echo "SKIP $slicer: it did not slice $name.stl here:"
      tail -5 "$g.log"
      continue 2
    fi
    rc=0
    "$tool" --gcode "$g" --scale 10 --out "$tmp/$slicer-$name.csv" --json "$tmp/$slicer-$name.json" >"$tmp/summary" 2>&1 || rc=$?
    [ "$rc" -eq 0 ] || { cat "$tmp/summary"; fail "$slicer $name: skyforge_toolpath exited $rc"; }
    echo "== $slicer $name.stl"
    cat "$tmp/summary"
    grep -q "^unknown commands: " "$tmp/summary" || fail "$slicer $name: no unknown-commands line"
    python3 - "$tmp/$slicer-$name.json" "$height" "$sx" "$sy" <<'EOF' || fail "$slicer $name: checks failed"
import json, sys
s = json.load(open(sys.argv[1]))
height, sx, sy = (float(x) for x in sys.argv[2:5])
scale = 10 / 1000  # mm -> m at --scale 10
bad = []
want_layers = height / 0.2
if abs(s["layer_count"] - want_layers) > 1:
    bad.append(f"{s['layer_count']} layers, expected {want_layers:g} +- 1")
b = s["extrude_bounds"]
if b is None:
    bad.append("no extrusion bounds")
else:
    # Extrusion centrelines sit half an extrusion width inside the outline: 1 mm of slack.
    for axis, want in ((0, sx), (1, sy), (2, height)):
        got = b["size"][axis] if axis < 2 else b["max"][2]
        if abs(got - want * scale) > 1.0 * scale:
            bad.append(f"extrusion {'xyz'[axis]} {'size' if axis < 2 else 'top'} {got:.4f} m, expected {want * scale:.4f} m")
    if abs(b["min"][2] - 0.2 * scale) > 0.05 * scale:
        bad.append(f"first layer at z {b['min'][2]:.5f} m, expected {0.2 * scale:.5f} m")
if not s["extrude_length_m"] > 0:
    bad.append("no extrusion")
if not (s["travel_segments"] > 0 and s["travel_length_m"] > 0):
    bad.append("no travel")
if not isinstance(s["unknown_commands"], dict) or not s["unknown_commands"]:
    bad.append("no unknown commands listed (slicers write temperatures, fans ...)")
for m in bad:
    print("  " + m)
print(f"  {s['layer_count']} layers ({s['layer_source']}), extrusion {s['extrude_length_m']:.3f} m, "
      f"travel {s['travel_length_m']:.3f} m, unknown: {', '.join(f'{k} x{v}' for k, v in s['unknown_commands'].items())}")
sys.exit(1 if bad else 0)
EOF
    # The written path reads back (CSV) into the same segments, layers and lengths.
    "$tool" --csv "$tmp/$slicer-$name.csv" --json "$tmp/back.json" >/dev/null || fail "$slicer $name: --csv read back failed"
    python3 - "$tmp/$slicer-$name.json" "$tmp/back.json" <<'EOF' || fail "$slicer $name: CSV round trip differs"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for k in ("segments", "extruding_segments", "layer_count", "extrude_length_m", "travel_length_m", "extrude_bounds", "bounds"):
    if a[k] != b[k]:
        print(f"  {k}: {a[k]} vs {b[k]}")
        sys.exit(1)
EOF
  done
  checked=$((checked + 1))
done

# Bad input: a malformed line names its number and exits 2, a missing file exits 2.
printf 'G21\nG1 X1 Y1\nG1 X1.2.3\n' > "$tmp/bad.gcode"
set +e
"$tool" --gcode "$tmp/bad.gcode" >"$tmp/out" 2>&1; rc=$?
set -e
[ "$rc" -eq 2 ] || { cat "$tmp/out"; fail "malformed G-code: exit $rc, expected 2"; }
grep -q "bad.gcode:3: malformed number 'X1.2.3'" "$tmp/out" || { cat "$tmp/out"; fail "no line number in the message"; }
set +e
"$tool" --gcode "$tmp/none.gcode" >"$tmp/out" 2>&1; rc=$?
set -e
[ "$rc" -eq 2 ] || { cat "$tmp/out"; fail "missing file: exit $rc, expected 2"; }
grep -q "cannot open" "$tmp/out" || { cat "$tmp/out"; fail "missing file: no message"; }
printf 'x,y,z,extrude\n0,0,0,0\n0.1,0,0,1\n' > "$tmp/p.csv"
"$tool" --csv "$tmp/p.csv" | grep -q "^segments: 1 (1 extruding" || fail "--csv: not one extruding segment"
set +e
"$tool" --csv "$tmp/p.csv" --scale 10 >"$tmp/out" 2>&1; rc=$?
set -e
if [ "$rc" -ne 2 ] || ! grep -q "G-code only" "$tmp/out"; then
  cat "$tmp/out"
  fail "--scale with --csv: exit $rc, expected 2 and a message"
fi
for args in "--gcode $tmp/bad.gcode --csv $tmp/p.csv" "--gcode $tmp/bad.gcode --bogus" "--csv $tmp/p.csv --speed -1"; do
  set +e
  # shellcheck disable=SC2086  # word splitting wanted
  "$tool" $args >"$tmp/out" 2>&1; rc=$?
  set -e
  [ "$rc" -eq 2 ] || { cat "$tmp/out"; fail "$args: exit $rc, expected 2"; }
done

if [ "$checked" -eq 0 ]; then
  echo "SKIP: neither slic3r nor prusa-slicer works here (deploy/install_deps.sh --test-tools installs them)"
  exit 77
fi
echo "sim_toolpath_slicer: all checks passed ($checked slicer(s))"
