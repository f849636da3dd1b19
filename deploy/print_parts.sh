#!/usr/bin/env bash
# Prints the printing targets' two parts (deploy/parts.py: the 0.4 m box wall and the 0.3 m
# cylinder wall at --scale 10, 10 layers) from real slicer G-code with skyforge_print, for each
# controller, condition and trial seed, and summarises print.json into summary.csv and
# summary.md (per part, controller and condition: the mean over seeds and the worst seed).
#   deploy/print_parts.sh [-o DIR] [--slicer slic3r|prusa-slicer] [--seeds "7777 7778 7779"]
#                         [--controllers "pid pid_payload"] [--conditions "noise wind,noise"]
#                         [--plant family|nominal] [--speed 0.2] [-c CONFIG] [--checkpoint FILE]
#                         [--set TEXT]...
# A controller is pid, pid_payload or policy (the printing policy of --checkpoint, flown with
# -c, the run's config.pbtxt).
# A condition is a comma list of skyforge_print flags without dashes ("noise", "wind,noise",
# "calm" for none). --set passes a config snippet to skyforge_print (repeatable; with --plant
# nominal a sim.plant snippet moves one factor of the model's own plant). Needs the build
# (deploy/build.sh) and the slicer (deploy/install_deps.sh --test-tools installs both); exits 2
# on bad arguments, 1 when a slicer or a print fails.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
out="runs/print" slicer="slic3r" seeds="7777 7778 7779" controllers="pid pid_payload"
conditions="noise wind,noise" plant="family" speed="0.2" config="$root/deploy/configs/print.pbtxt" checkpoint=""
sets=()
die() { echo "print_parts.sh: $*" >&2; exit 2; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    -o) out="${2:?}"; shift 2 ;;
    --slicer) slicer="${2:?}"; shift 2 ;;
    --seeds) seeds="${2:?}"; shift 2 ;;
    --controllers) controllers="${2:?}"; shift 2 ;;
    --conditions) conditions="${2:?}"; shift 2 ;;
    --plant) plant="${2:?}"; shift 2 ;;
    --speed) speed="${2:?}"; shift 2 ;;
    -c) config="${2:?}"; shift 2 ;;
    --checkpoint) checkpoint="${2:?}"; shift 2 ;;
    --set) sets+=(--set "${2:?}"); shift 2 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) die "unknown argument '$1' (--help)" ;;
  esac
done
[[ "$slicer" == slic3r || "$slicer" == prusa-slicer ]] || die "--slicer: slic3r or prusa-slicer"
command -v "$slicer" >/dev/null || die "$slicer is not installed (deploy/install_deps.sh --test-tools)"
for c in $controllers; do
  [[ "$c" == pid || "$c" == pid_payload || "$c" == policy ]] || die "--controllers: pid, pid_payload or policy, not '$c'"
  [[ "$c" != policy || -n "$checkpoint" ]] || die "--controllers policy needs --checkpoint FILE"
done
[[ -x "$bin/learner/skyforge_print" ]] || die "no $bin/learner/skyforge_print: build first (bash deploy/build.sh)"
mkdir -p "$out"
python3 "$root/deploy/parts.py" "$out" >/dev/null
for part in box_wall cylinder_wall; do
  args=(--layer-height 0.3 --first-layer-height 0.3 --skirts 0 --perimeters 1 --fill-density 0% --top-solid-layers 0
        --bottom-solid-layers 0 --output "$out/$part.gcode" "$out/$part.stl")
  [[ "$slicer" == prusa-slicer ]] && args=(--export-gcode "${args[@]}")
  timeout 300 "$slicer" "${args[@]}" > "$out/$part.slice.log" 2>&1 || { echo "print_parts.sh: $slicer failed on $part: $(tail -3 "$out/$part.slice.log")" >&2; exit 1; }
done
for part in box_wall cylinder_wall; do
  for c in $controllers; do
    for cond in $conditions; do
      flags=()
      [[ "$cond" == calm ]] || for f in ${cond//,/ }; do flags+=("--$f"); done
      for seed in $seeds; do
        dir="$out/$part/$c/${cond//,/_}/seed_$seed"
        who=(--controller "$c")
        [[ "$c" == policy ]] && who=(--checkpoint "$checkpoint")
        "$bin/learner/skyforge_print" --gcode "$out/$part.gcode" --scale 10 --speed "$speed" "${who[@]}" --plant "$plant" \
          -c "$config" --seed "$seed" "${flags[@]}" "${sets[@]}" -o "$dir" --log-level warn | head -1
      done
    done
  done
done
python3 - "$out" <<'PY'
import glob, json, os, sys
out = sys.argv[1]
rows = []
for f in sorted(glob.glob(os.path.join(out, "*", "*", "*", "seed_*", "print.json"))):
    part, ctrl, cond, seed = f[len(out) + 1:].split(os.sep)[:4]
    j = json.load(open(f))
    rows.append(dict(part=part, controller=ctrl, condition=cond, seed=seed[5:], **{k: j[k] for k in (
        "layers", "layers_completed", "mean_deposition_error_m", "p95_deposition_error_m", "max_deposition_error_m",
        "coverage", "linear_density_error", "material_kg", "print_time_s", "crashes")}))
keys = list(rows[0].keys())
with open(os.path.join(out, "summary.csv"), "w") as f:
    f.write(",".join(keys) + "\n")
    for r in rows:
        f.write(",".join(str(r[k]) for k in keys) + "\n")
groups = {}
for r in rows:
    groups.setdefault((r["part"], r["controller"], r["condition"]), []).append(r)
lines = ["| part | controller | condition | seeds | mean error (mm): mean, worst | p95 (mm): mean, worst | coverage (%): mean, worst | layers completed (worst) | crashes |",
         "|---|---|---|---|---|---|---|---|---|"]
for (part, ctrl, cond), g in groups.items():
    m = lambda k: sum(r[k] for r in g) / len(g)
    lines.append(f"| {part} | {ctrl} | {cond.replace('_', ' + ')} | {len(g)} | {1000*m('mean_deposition_error_m'):.1f}, "
                 f"{1000*max(r['mean_deposition_error_m'] for r in g):.1f} | {1000*m('p95_deposition_error_m'):.1f}, "
                 f"{1000*max(r['p95_deposition_error_m'] for r in g):.1f} | {100*m('coverage'):.1f}, "
                 f"{100*min(r['coverage'] for r in g):.1f} | {min(r['layers_completed'] for r in g)}/{g[0]['layers']} | "
                 f"{sum(r['crashes'] for r in g)} |")
open(os.path.join(out, "summary.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
