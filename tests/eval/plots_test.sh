#!/usr/bin/env bash
# deploy/plots.py end to end: builds a small fixture (2 groups x 2 training runs, 3 evaluation
# directories with trajectories -- two TD3-like, one PID-like --, a reward surface) in a temp dir, runs
# every subcommand and `all`, checks each PNG (exists, PNG magic bytes, more than a few kB) and that
# bad input gives exit status 2 with a one-line message. Usage: plots_test.sh <source dir>
set -euo pipefail
src="${1:?usage: plots_test.sh <source dir>}"
plots="$src/deploy/plots.py"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

[ -f "$plots" ] || fail "$plots not found"

source "$(dirname "${BASH_SOURCE[0]}")/plot_python.sh"

# ---------------------------------------------------------------- fixture
"$py" - "$tmp/fx" <<'EOF'
import json, os, sys
import numpy as np

root = sys.argv[1]
rng = np.random.default_rng(7)

def write_csv(path, header, rows):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(str(v) for v in r) + "\n")

# Training runs: TD3 learns faster than DDPG. One run has its columns reordered and an extra one.
for algo, rate in (("td3", 1.0), ("ddpg", 0.6)):
    for seed in (1, 2):
        d = os.path.join(root, "runs", f"{algo}_s{seed}")
        os.makedirs(d)
        steps, rows = 0, []
        n = 300 + 10 * seed
        for ep in range(n):
            length = int(rng.integers(80, 400))
            steps += length
            p = 1 / (1 + np.exp(-(rate * steps / 20000.0 - 2.5)))
            ret = -200 + 250 * p + rng.normal(0, 20)
            ok = rng.random() < p
            dist = max(0.01, (1 - p) * 2 + abs(rng.normal(0, 0.1)))
            rows.append([ep, steps, ep % 4, 0 if steps < 40000 else 1, round(ret, 4), length,
                         "success" if ok else ("crash" if rng.random() < 0.5 else "time_limit"),
                         3 if ok else int(rng.integers(0, 3)), 3, round(dist, 5), 1.2, 1.2 - 0.1 * ok, ep % 2])
        header = ["episode", "env_steps", "env", "stage", "return", "steps", "end", "waypoints_reached",
                  "waypoints", "final_distance", "mass_start", "mass_end", "actor"]
        if algo == "ddpg" and seed == 2:
            order = list(range(len(header)))[::-1]
            header = [header[i] for i in order] + ["extra"]
            rows = [[r[i] for i in order] + ["x"] for r in rows]
        write_csv(os.path.join(d, "episodes.csv"), header, rows)
        write_csv(os.path.join(d, "metrics.csv"),
                  "env_steps,episodes,updates,stage,recent_return,recent_success,recent_error,critic_loss,"
                  "actor_loss,mean_q,replay_size,wall_s".split(","),
                  [[k * 1000, k * 5, k * 900, 0, -100 + k, 0.01 * k, 1.0 / (k + 1), 0.5, -1.0, 3.0, k * 1000, k]
                   for k in range(50)])
        write_csv(os.path.join(d, "eval.csv"),
                  "env_steps,stage,episodes,success_rate,mean_return,std_return,mean_error,std_error,crashes,"
                  "mean_time".split(","),
                  [[k * 10000, 0, 20, 0.1 * k, -100 + 20 * k, 10, 1.0 / (k + 1), 0.1, 1, 5.0] for k in range(6)])
        with open(os.path.join(d, "config.pbtxt"), "w") as f:
            f.write(f'name: "{algo}_s{seed}"\n')

# Evaluations: curriculum (tighter errors) vs none, and a PID baseline on the same waypoints (gentler:
# lower peak tilt and speed, no saturation, a smoother path). trials.csv has the peak columns.
wps = np.array([[1, 0, 1.5], [1, 1, 1.0], [0, 1, 2.0], [-1, 1, 1.5], [-1, 0, 1.0], [0, -1, 2.0]], float)
for name, scale, tilt, speed, sat, gain, wobble in (("eval_curriculum", 0.05, 30.0, 2.2, 0.10, 0.018, 0.002),
                                                     ("eval_none", 0.15, 33.0, 2.6, 0.20, 0.018, 0.002),
                                                     ("eval_pid", 0.10, 18.0, 1.4, 0.0, 0.012, 0.0)):
    d = os.path.join(root, name)
    os.makedirs(d)
    rows = []
    for k in range(50):
        err = float(rng.gamma(2.0, scale))
        ok = err < 0.2
        rows.append([k, "success" if ok else "time_limit", int(ok), round(100 - 50 * err, 4), round(err, 6),
                     0.1, 0.2, 1.5, 0, -1, 2, 6 if ok else 4, 6, 12.5, 30.0, 1.2, 0.9,
                     "nan" if k % 10 == 0 else 1.9, 2.1,
                     round(min(35.5, tilt + rng.normal(0, 3)), 4), round(abs(speed + rng.normal(0, 0.4)), 4),
                     round(float(np.clip(sat + rng.normal(0, 0.05), 0, 1)) if sat > 0 else 0.0, 5)])
    write_csv(os.path.join(d, "trials.csv"),
              "trial,end,success,return,final_error,final_x,final_y,final_z,target_x,target_y,target_z,"
              "waypoints_reached,waypoints,time_s,effort,mass_start,mass_end,first_waypoint_time_s,"
              "mean_waypoint_time_s,peak_tilt_deg,peak_speed_mps,saturated_fraction".split(","), rows)
    with open(os.path.join(d, "summary.json"), "w") as f:
        json.dump({"controller": "td3", "mode": "multi", "noise": True, "variable_mass": True, "wind": False,
                   "trials": 50, "seed": 1, "mean_return": 90.0, "std_return": 5.0, "mean_error": 0.1,
                   "precision": 0.05, "success_rate": 0.8, "crashes": 0}, f)
    # Trajectories: 500 rows through the 6 waypoints, mass dropping from 1.2 to 0.9 kg.
    for tr in range(2):
        pos = np.array([0.0, 0.0, 1.0 + 0.2 * tr])
        rows, wi = [], 0
        for i in range(500):
            tgt = wps[wi]
            step = tgt - pos
            dist = np.linalg.norm(step)
            pos = pos + step * min(1.0, gain / max(dist, 1e-9)) + wobble * np.sin([i * 0.3, i * 0.2, i * 0.1])
            if dist < 0.08 and wi < len(wps) - 1:
                wi += 1
            mass = 1.2 - 0.3 * i / 499
            rows.append([round(i * 0.02, 4), *np.round(pos, 6), 0, 0, 0, 0, 0, 0, round(mass, 5), *tgt, wi,
                         0, 0, -0.8, -0.1])
        write_csv(os.path.join(d, f"trajectory_{tr}.csv"),
                  "t,x,y,z,vx,vy,vz,roll,pitch,yaw,mass,target_x,target_y,target_z,waypoint_index,a0,a1,a2,"
                  "reward".split(","), rows)

# Reward surface: 41 x 41 grid, target at the origin, rows shuffled.
g = np.linspace(-2, 2, 41)
pts = [(x, y, -np.hypot(x, y) + 0.5 * np.exp(-4 * (x * x + y * y))) for x in g for y in g]
order = rng.permutation(len(pts))
write_csv(os.path.join(root, "surface.csv"), ["x", "y", "reward"],
          [tuple(round(float(v), 6) for v in pts[i]) for i in order])

# Robustness sweeps (skyforge_eval --sweep's columns): two axes, two controllers, two seeds.
for sd in (1, 2):
    rows = []
    for axis, unit, values, inside in (("attitude_response", "s", (0.03, 0.15, 0.3), (0.03, 0.15)),
                                       ("wind", "m/s", (0, 1, 2, 3), (0, 1, 2))):
        for ctrl in ("TD3 fixture", "PID payload-tuned"):
            for v in values:
                ok = 1.0 if v in inside else 0.9 - 0.05 * sd
                rows.append([axis, v, unit, int(v in inside), ctrl, 100, ok, 0.004 + 0.003 * v + 0.001 * sd,
                             0.001, 0, 1.8, 20.0, 0.01, 0.5, 0.3, 3.5])
    write_csv(os.path.join(root, f"sweep_s{sd}", "sweep.csv"),
              "axis,value,unit,nominal,controller,trials,success_rate,mean_error,precision,crashes,peak_speed_mps,"
              "peak_tilt_deg,saturated_fraction,hover_tilt_p2p_deg,median_hover_tilt_p2p_deg,mean_waypoint_time_s"
              .split(","), rows)

json.dump([
    {"kind": "sweep", "out": "all_sweep.png", "files": ["sweep_s1", "sweep_s2/sweep.csv"], "labels": ["s1", "s2"]},
    {"kind": "curves", "out": "all_curves.png", "groups": {"TD3": ["runs/td3_s1", "runs/td3_s2"],
                                                           "DDPG": ["runs/ddpg_s1", "runs/ddpg_s2"]},
     "metric": "success", "smooth": 50, "band": "std"},
    {"kind": "kde", "out": "all_kde.png", "groups": ["curriculum=eval_curriculum", "none=eval_none"]},
    {"kind": "hist", "out": "all_hist.png", "evals": ["eval_curriculum", "eval_none"], "bins": 15},
    {"kind": "traj3d", "out": "sub/all_traj.png", "files": ["eval_curriculum/trajectory_0.csv"]},
    {"kind": "traj3d", "out": "all_traj_vs.png", "files": ["eval_curriculum/trajectory_0.csv",
                                                          "eval_pid/trajectory_0.csv"], "labels": ["TD3", "PID"]},
    {"kind": "peaks", "out": "all_peaks.png", "groups": {"TD3": ["eval_curriculum", "eval_none/trials.csv"],
                                                         "PID": ["eval_pid"]},
     "limits": {"peak_tilt_deg": 35, "peak_speed_mps": 2}, "title": "Flight envelope (fixture)"},
    {"kind": "surface", "out": "all_surface.png", "file": "surface.csv", "title": "Reward surface (fixture)"},
], open(os.path.join(root, "spec.json"), "w"), indent=1)
EOF
fx="$tmp/fx"
out="$tmp/out"
[ -f "$fx/surface.csv" ] || fail "fixture not generated"

run() {  # run <args...>: plots.py must succeed
  "$py" "$plots" "$@" >"$tmp/log" 2>&1 || { cat "$tmp/log"; fail "plots.py $* exited with $?"; }
  ! grep -q "Traceback" "$tmp/log" || { cat "$tmp/log"; fail "traceback from: plots.py $*"; }
}

check_png() {  # check_png <file>
  local f="$1"
  [ -f "$f" ] || fail "$f not written"
  [ "$(head -c 8 "$f" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] || fail "$f is not a PNG"
  local size
  size=$(wc -c <"$f")
  [ "$size" -gt 8000 ] || fail "$f is only $size bytes"
  echo "ok: $(basename "$f") ($size bytes)"
}

# ---------------------------------------------------------------- help
"$py" "$plots" --help >"$tmp/help" || fail "--help failed"
for cmd in curves kde hist peaks traj3d surface sweep all; do
  grep -q "$cmd" "$tmp/help" || fail "--help lacks $cmd"
  "$py" "$plots" "$cmd" --help >"$tmp/help_$cmd" 2>&1 || fail "$cmd --help failed"
done
grep -q -- "--group" "$tmp/help_curves" || fail "curves --help lacks --group"
grep -q -- "--smooth" "$tmp/help_curves" || fail "curves --help lacks --smooth"
grep -q -- "--spec" "$tmp/help_all" || fail "all --help lacks --spec"
grep -q -- "--limit" "$tmp/help_peaks" || fail "peaks --help lacks --limit"
grep -q -- "--label" "$tmp/help_traj3d" || fail "traj3d --help lacks --label"
grep -q '"peaks"' "$tmp/help_all" || fail "all --help lacks the peaks spec keys"
grep -q '"labels"' "$tmp/help_all" || fail "all --help lacks the traj3d labels key"

# ---------------------------------------------------------------- every subcommand
r="$fx/runs"
run curves -o "$out/curves.png" --group "TD3=$r/td3_s1,$r/td3_s2" --group "DDPG=$r/ddpg_s1,$r/ddpg_s2"
run curves -o "$out/curves_error.png" --group "TD3=$r/td3_s1,$r/td3_s2" --group "DDPG=$r/ddpg_s1" \
  --metric error --smooth 30 --band std
run kde -o "$out/kde.png" --group "curriculum=$fx/eval_curriculum" --group "none=$fx/eval_none"
run hist -o "$out/hist.png" "$fx/eval_curriculum" "$fx/eval_none/trials.csv"
grep -q "wrote" "$tmp/log" || fail "hist: no 'wrote' line"
run traj3d -o "$out/traj3d.png" "$fx/eval_curriculum/trajectory_0.csv"
run traj3d -o "$out/traj3d_two.png" "$fx/eval_curriculum/trajectory_0.csv" "$fx/eval_curriculum/trajectory_1.csv"
# TD3 vs PID on the same trial in one plot: a colour and legend entry per label, or mass colour + line style.
run traj3d -o "$out/traj3d_vs.png" "$fx/eval_curriculum/trajectory_0.csv" "$fx/eval_pid/trajectory_0.csv" \
  --label TD3 --label PID
run traj3d -o "$out/traj3d_vs_mass.png" "$fx/eval_curriculum/trajectory_0.csv" "$fx/eval_pid/trajectory_0.csv" \
  --label TD3 --label PID --color-by mass
run peaks -o "$out/peaks.png" --group "TD3=$fx/eval_curriculum,$fx/eval_none" --group "PID=$fx/eval_pid/trials.csv" \
  --limit peak_tilt_deg=35 --limit peak_speed_mps=2
run peaks -o "$out/peaks_two.png" --group "curriculum=$fx/eval_curriculum" --group "none=$fx/eval_none" \
  --metrics peak_tilt_deg,peak_speed_mps --limit peak_speed_mps=2.5
run surface -o "$out/surface.png" "$fx/surface.csv"
run sweep -o "$out/sweep.png" "$fx/sweep_s1"
run sweep -o "$out/sweep_two.png" "$fx/sweep_s1" "$fx/sweep_s2/sweep.csv" --label s1 --label s2
run all --spec "$fx/spec.json" -o "$out/all"
for f in curves curves_error kde hist traj3d traj3d_two traj3d_vs traj3d_vs_mass peaks peaks_two surface sweep sweep_two \
         all/all_sweep all/all_curves all/all_kde all/all_hist all/sub/all_traj all/all_traj_vs all/all_peaks all/all_surface; do
  check_png "$out/$f.png"
done

# Deterministic: the same input gives the same bytes.
run surface -o "$out/surface2.png" "$fx/surface.csv"
cmp -s "$out/surface.png" "$out/surface2.png" || fail "surface plot is not deterministic"
run peaks -o "$out/peaks2.png" --group "TD3=$fx/eval_curriculum,$fx/eval_none" --group "PID=$fx/eval_pid/trials.csv" \
  --limit peak_tilt_deg=35 --limit peak_speed_mps=2
cmp -s "$out/peaks.png" "$out/peaks2.png" || fail "peaks plot (jittered strip) is not deterministic"
# Without labels traj3d is what it was: the label-free overlay differs from the labelled one.
! cmp -s "$out/traj3d_two.png" "$out/traj3d_vs.png" || fail "labelled traj3d overlay looks like the unlabelled one"

# ---------------------------------------------------------------- bad input: exit 2, one line
expect_error() {  # expect_error <pattern> <args...>
  local pattern="$1"; shift
  set +e
  "$py" "$plots" "$@" >"$tmp/err" 2>&1
  local rc=$?
  set -e
  [ "$rc" -eq 2 ] || { cat "$tmp/err"; fail "expected exit status 2, got $rc for: $*"; }
  ! grep -q "Traceback" "$tmp/err" || { cat "$tmp/err"; fail "traceback for: $*"; }
  grep -q -- "$pattern" "$tmp/err" || { cat "$tmp/err"; fail "missing message '$pattern' for: $*"; }
}
expect_one_line() {
  [ "$(wc -l <"$tmp/err")" -eq 1 ] || { cat "$tmp/err"; fail "expected a one-line message"; }
}
expect_error "no such" surface -o "$out/x.png" "$fx/nope.csv"; expect_one_line
expect_error "no such" hist -o "$out/x.png" "$fx/nope_eval"; expect_one_line
expect_error "no such" curves -o "$out/x.png" --group "A=$r/td3_s1,$fx/nope_run"; expect_one_line
expect_error "no such" traj3d -o "$out/x.png" "$fx/nope_traj.csv"; expect_one_line
expect_error "no such" all --spec "$fx/nope.json" -o "$out/x"; expect_one_line
printf 'x,y\n1,2\n' >"$fx/bad_surface.csv"
expect_error "missing column(s) reward" surface -o "$out/x.png" "$fx/bad_surface.csv"; expect_one_line
printf 'x,y,reward\n1,2,abc\n' >"$fx/nan_surface.csv"
expect_error "not a number" surface -o "$out/x.png" "$fx/nan_surface.csv"; expect_one_line
expect_error "LABEL=PATH" curves -o "$out/x.png" --group "nolabel"
printf '[{"kind": "pie", "out": "p.png"}]' >"$fx/bad_spec.json"
expect_error "unknown kind" all --spec "$fx/bad_spec.json" -o "$out/x"; expect_one_line
# peaks: a trials.csv without the peak columns (an older skyforge_eval) names the file and the column.
mkdir -p "$fx/eval_old"
printf 'trial,end,success,final_error,peak_tilt_deg\n0,success,1,0.01,20\n1,success,1,0.02,25\n' \
  >"$fx/eval_old/trials.csv"
expect_error "missing column(s) peak_speed_mps" peaks -o "$out/x.png" --group "TD3=$fx/eval_curriculum" \
  --group "old=$fx/eval_old"; expect_one_line
grep -q "eval_old/trials.csv" "$tmp/err" || { cat "$tmp/err"; fail "peaks: message does not name the file"; }
expect_error "missing column(s) saturated_fraction" peaks -o "$out/x.png" --group "old=$fx/eval_old" \
  --metrics peak_tilt_deg,saturated_fraction; expect_one_line
expect_error "no such" peaks -o "$out/x.png" --group "A=$fx/nope_eval"; expect_one_line
expect_error "COLUMN=VALUE" peaks -o "$out/x.png" --group "A=$fx/eval_pid" --limit tilt=35
expect_error "not one of the panels" peaks -o "$out/x.png" --group "A=$fx/eval_pid" --metrics peak_tilt_deg \
  --limit peak_speed_mps=2; expect_one_line
printf '[{"kind": "peaks", "out": "p.png", "groups": {"old": ["eval_old"]}}]' >"$fx/bad_peaks_spec.json"
expect_error "plot 1 (peaks): .*eval_old/trials.csv: missing column(s) peak_speed_mps" \
  all --spec "$fx/bad_peaks_spec.json" -o "$out/x"; expect_one_line
printf '[{"kind": "peaks", "out": "p.png", "groups": {"A": ["eval_pid"]}, "limits": {"peak_tilt_deg": "35"}}]' \
  >"$fx/bad_limit_spec.json"
expect_error "must be a finite number" all --spec "$fx/bad_limit_spec.json" -o "$out/x"; expect_one_line
# traj3d: one label per file.
expect_error "1 label(s) for 2 trajectory file(s)" traj3d -o "$out/x.png" "$fx/eval_curriculum/trajectory_0.csv" \
  "$fx/eval_pid/trajectory_0.csv" --label TD3; expect_one_line
printf '[{"kind": "traj3d", "out": "t.png", "files": ["eval_pid/trajectory_0.csv"], "labels": ["PID", "TD3"]}]' \
  >"$fx/bad_labels_spec.json"
expect_error "plot 1 (traj3d): 2 label(s) for 1 trajectory file(s)" all --spec "$fx/bad_labels_spec.json" \
  -o "$out/x"; expect_one_line
# sweep: the evaluator's columns, one label per file.
expect_error "missing column(s) axis, value" sweep -o "$out/x.png" "$fx/eval_pid/trials.csv"; expect_one_line
expect_error "no such sweep directory or file" sweep -o "$out/x.png" "$fx/nowhere"; expect_one_line
expect_error "1 --label for 2 files" sweep -o "$out/x.png" "$fx/sweep_s1" "$fx/sweep_s2" --label s1; expect_one_line
[ ! -e "$out/x.png" ] || fail "an output was written despite bad input"
[ ! -e "$out/x" ] || fail "an output directory was written despite bad input"

echo "plots_test: all checks passed"
