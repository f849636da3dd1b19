#!/usr/bin/env bash
# Learning benchmark: judges a training recipe the way a user would, by how much wall time, CPU
# time and environment steps it takes to reach a target on held-out test trials.
#
#   deploy/bench_learning.sh CONFIG [--seeds "1 2 3"] [--budget-s S] [--distributed] [--actors N]
#        [--interval-s I] [--trials 100] [--eval-seed 7777] [--target-success 0.99]
#        [--target-error 0.02] [--eval-args "..."] [--out runs/bench_learning/<name>]
#        [--sweep [--target-extreme 0.95]] [--set SNIPPET]... [--force]
#   deploy/bench_learning.sh --self-check     # the plotting script on a synthetic curve.csv
#
# For each seed, one after another (never in parallel, so the wall times are honest):
#  1. Train with CONFIG for at most S seconds of wall time (default: the config's
#     trainer.max_wall_time_s, else 60), in one process (skyforge_train) or, with
#     --distributed, through deploy/launch.sh (replay, learner, N actors, monitor; --actors N
#     or the config's distributed.num_actors; --set 'distributed { ... }' passes through). The
#     trainer writes checkpoints/policy_w<ms>.pb every I seconds of wall time
#     (trainer.snapshot_interval_s; default I = S/10, at least 2 s). In-run evaluations are
#     off (trainer.eval_interval_steps: 0, laid under your --set snippets, so a --set can turn
#     them back on, e.g. for an evaluation-gated curriculum); trainer.max_wall_time_s and
#     snapshot_interval_s are laid over them. While it trains, the CPU time (utime + stime) of
#     every process of the run (the trainer, or the launcher and every process under it or on
#     its DDS domain) is sampled every 0.5 s from /proc.
#  2. After training (evaluation never takes CPU from the run), evaluate every snapshot with
#     skyforge_eval on the run's config.pbtxt: --trials T on trial seed E (default 7777; no
#     in-run evaluation uses it: they use trainer.eval_seed or a seed derived from the
#     experiment seed, and a clash is refused), --no-baselines, --eval-args (default
#     "--mode single"; e.g. "--mode multi --waypoints 6 --noise --mass variable --wind").
#     With --sweep, every snapshot is judged by the robustness sweep instead (skyforge_eval
#     --sweep, learner/sweep.h: target reaching one plant or condition axis at a time, --trials
#     per point): its success is the lowest over the nominal points, its settled error the
#     largest there; it meets the target when those meet --target-success and --target-error,
#     every extreme point reaches --target-extreme (0.95), and every point at least the success
#     the payload-tuned PID has there (its sweep is flown once, before the seeds: OUT/pid_sweep/).
#  3. Print the wall time, CPU time and env steps of the FIRST snapshot that meets the target
#     (success_rate >= --target-success and settled error mean_error <= --target-error, from
#     the evaluation's summary.json), or "not reached" with the best snapshot, and the final
#     (last) snapshot's numbers.
# Per snapshot: wall_s, cpu_s and env_steps are read from the PolicySnapshot itself (a small
# protobuf wire-format reader, no generated code). CPU time: single process, the trainer's own
# cpu_s (process CPU time, all threads); distributed, the sampled total of all run processes
# at the snapshot file's write time (the learner's cpu_s counts the learner alone).
#
# Outputs in OUT (default runs/bench_learning/<config name>[_distributed]; an OUT holding
# results is refused unless --force, which replaces them):
#   summary.md     the table: seed | reached at wall s | CPU s | env steps | success |
#                  settled error | peak tilt | final success | final error, and the settings
#   curve.csv      seed,wall_s,cpu_s,env_steps,success_rate,mean_error,peak_tilt_deg,crashes
#   curve.png      success and settled error vs wall time, median and min..max over seeds
#                  (deploy/plot_learning.py), the targets as dashed lines
#   snapshots.csv  every snapshot with both CPU measures, the launch-relative time, the file
#   seed<S>/       the run directory (train.log or launch.log, logs/, checkpoints/), eval/w<ms>/
#                  (each evaluation), cpu_timeline.csv, bench.json
# Exit status: 0 every seed reached the target; 1 a seed did not, or a training or evaluation
# failed (reported); 2 bad arguments or setup (the message names the argument); 130 Ctrl-C
# (the current training or evaluation is stopped cleanly, nothing is left running).
# Environment: SKYFORGE_BIN (default build/release), SKYFORGE_PYTHON (default /usr/bin/python3,
# Debian's, which has matplotlib).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
py="${SKYFORGE_PYTHON:-/usr/bin/python3}"
me="bench_learning.sh"

usage() { awk 'NR == 1 { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "${BASH_SOURCE[0]}"; }
die() { echo "$me: $*" >&2; exit 2; }

# ---------------------------------------------------------------------------- arguments
config="" seeds="1 2 3" budget="" distributed=0 actors="" interval="" trials=100 eval_seed=7777
target_success=0.99 target_error=0.02 eval_args_text="" eval_args_given=0 out="" force=0 self_check=0
sweep=0 target_extreme=0.95
user_sets=()
need() { [[ $# -ge 2 ]] || die "$1 needs a value (see --help)"; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --self-check) self_check=1; shift ;;
    --seeds) need "$@"; seeds="$2"; shift 2 ;;
    --budget-s) need "$@"; budget="$2"; shift 2 ;;
    --distributed) distributed=1; shift ;;
    --actors) need "$@"; actors="$2"; shift 2 ;;
    --interval-s) need "$@"; interval="$2"; shift 2 ;;
    --trials) need "$@"; trials="$2"; shift 2 ;;
    --eval-seed) need "$@"; eval_seed="$2"; shift 2 ;;
    --target-success) need "$@"; target_success="$2"; shift 2 ;;
    --target-error) need "$@"; target_error="$2"; shift 2 ;;
    --eval-args) need "$@"; eval_args_text="$2"; eval_args_given=1; shift 2 ;;
    --sweep) sweep=1; shift ;;
    --target-extreme) need "$@"; target_extreme="$2"; shift 2 ;;
    --out) need "$@"; out="$2"; shift 2 ;;
    --set) need "$@"; user_sets+=("$2"); shift 2 ;;
    --force) force=1; shift ;;
    -*) die "unknown argument '$1' (see --help)" ;;
    *) [[ -z "$config" ]] || die "unexpected argument '$1': CONFIG is already '$config' (see --help)"
       config="$1"; shift ;;
  esac
done

[[ -x "$py" ]] || die "no Python at $py (set SKYFORGE_PYTHON)"
if [[ $self_check -eq 1 ]]; then exec "$py" "$root/deploy/plot_learning.py" --self-check; fi

is_uint() { [[ "$1" =~ ^[0-9]+$ ]]; }
is_num() { [[ "$1" =~ ^([0-9]+([.][0-9]*)?|[.][0-9]+)$ ]]; }  # a decimal number >= 0
positive() { is_num "$1" && awk -v v="$1" 'BEGIN { exit !(v > 0) }'; }

[[ -n "$config" ]] || die "give CONFIG, a config file (see --help)"
[[ -f "$config" && -r "$config" ]] || die "CONFIG: '$config' is not a readable file"
[[ -n "${seeds// /}" ]] || die "--seeds: empty list"
for s in $seeds; do is_uint "$s" || die "--seeds: '$s' is not a non-negative integer (got \"$seeds\")"; done
[[ $(tr ' ' '\n' <<<"$seeds" | sed '/^$/d' | sort | uniq -d | wc -l) -eq 0 ]] || die "--seeds: a seed is repeated (\"$seeds\")"
[[ -z "$budget" ]] || positive "$budget" || die "--budget-s must be a number of seconds > 0, got '$budget'"
[[ -z "$interval" ]] || positive "$interval" || die "--interval-s must be a number of seconds > 0, got '$interval'"
if [[ -n "$actors" ]]; then
  [[ $distributed -eq 1 ]] || die "--actors needs --distributed"
  is_uint "$actors" && [[ "$actors" -ge 1 && "$actors" -le 256 ]] || die "--actors must be 1..256, got '$actors'"
fi
is_uint "$trials" && [[ "$trials" -ge 1 && "$trials" -le 100000 ]] || die "--trials must be 1..100000, got '$trials'"
is_uint "$eval_seed" && [[ ${#eval_seed} -lt 20 || ( ${#eval_seed} -eq 20 && "$eval_seed" < "18446744073709551616" ) ]] ||
  die "--eval-seed must be an integer in 0..2^64-1, got '$eval_seed'"
is_num "$target_success" && awk -v v="$target_success" 'BEGIN { exit !(v >= 0 && v <= 1) }' ||
  die "--target-success must be a fraction in 0..1, got '$target_success'"
positive "$target_error" || die "--target-error must be a distance in m > 0, got '$target_error'"
is_num "$target_extreme" && awk -v v="$target_extreme" 'BEGIN { exit !(v >= 0 && v <= 1) }' ||
  die "--target-extreme must be a fraction in 0..1, got '$target_extreme'"
[[ $sweep -eq 0 || $eval_args_given -eq 0 ]] || die "--eval-args and --sweep exclude each other (the sweep sets its own trials)"
read -r -a eval_args <<<"$eval_args_text"
for a in "${eval_args[@]}"; do
  case "$a" in
    --checkpoint|--checkpoint=*|--pid|--pid-payload|-c|--config|--config=*|--trials|--trials=*|--seed|--seed=*|-o|--out|--out=*|--reward-surface*|--no-baselines)
      die "--eval-args: '$a' is set by the benchmark (use --trials, --eval-seed, --out)" ;;
  esac
done
has_eval_opt() { local a; for a in "${eval_args[@]}"; do [[ "$a" == "$1" || "$a" == "$1="* ]] && return 0; done; return 1; }
has_eval_opt --mode || eval_args=(--mode single "${eval_args[@]}")
has_eval_opt --trajectories || eval_args+=(--trajectories 0)
[[ $eval_args_given -eq 1 ]] || eval_args_text="--mode single"

for b in learner/skyforge_train learner/skyforge_eval; do
  [[ -x "$bin/$b" ]] || die "missing $bin/$b: build it (cmake --build build/release --target skyforge_train skyforge_eval) or set SKYFORGE_BIN"
done
if [[ $distributed -eq 1 ]]; then
  for b in replay/skyforge_replay learner/skyforge_learner actor/skyforge_actor monitor/skyforge_monitor; do
    [[ -x "$bin/$b" ]] || die "--distributed: missing $bin/$b (build the distributed system first)"
  done
fi
"$py" -c 'import matplotlib, numpy' 2>/dev/null ||
  die "$py has no matplotlib/numpy (apt-get install python3-matplotlib python3-numpy, or deploy/install_deps.sh)"

tmp="$(mktemp -d)"
helper="$tmp/bench_helper.py"
child="" sampler="" interrupted=0
cleanup() {
  if [[ -n "$child" ]] && kill -0 "$child" 2>/dev/null; then
    kill -INT "$child" 2>/dev/null
    local i; for (( i = 0; i < 300; i++ )); do kill -0 "$child" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$child" 2>/dev/null
    wait "$child" 2>/dev/null
  fi
  if [[ -n "$sampler" ]]; then kill -TERM "$sampler" 2>/dev/null; wait "$sampler" 2>/dev/null; fi
  rm -rf "$tmp"
}
trap cleanup EXIT
on_signal() { interrupted=1; [[ -n "$child" ]] && kill -INT "$child" 2>/dev/null; }
trap on_signal INT TERM

# start_child LOG CMD...: in the background with SIGINT at its default (a script's background
# jobs otherwise ignore it), stdin closed; wait_child: its exit status, through Ctrl-C.
start_child() { local log="$1"; shift; env --default-signal=INT "$@" >"$log" 2>&1 </dev/null & child=$!; }
wait_child() {
  local rc
  while true; do wait "$child"; rc=$?; kill -0 "$child" 2>/dev/null || break; done
  child=""
  return "$rc"
}

# ------------------------------------------------------------------- the Python helper
cat >"$helper" <<'PYEOF'
"""bench_learning.sh's helper: CPU sampler, snapshot reader, per-seed results, summary."""
import csv, glob, json, math, os, re, signal, struct, sys, time

# -- seeds (common/include/skyforge/common/rng.h: derive_seed, splitmix64)
M64 = (1 << 64) - 1
def splitmix64(state):
    state = (state + 0x9E3779B97F4A7C15) & M64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return state, z ^ (z >> 31)
def derive_seed(seed, stream):
    s = (seed ^ ((0xD1B54A32D192ED03 * (stream + 1)) & M64)) & M64
    s, _ = splitmix64(s)
    s, z = splitmix64(s)
    return z

# -- PolicySnapshot (common/proto/skyforge/config/policy.proto) from its wire format
FIELDS = {2: "algorithm", 3: "version", 4: "env_steps", 5: "stage", 12: "experiment", 17: "wall_s", 18: "cpu_s"}
def varint(b, i):
    x = sh = 0
    while True:
        if i >= len(b) or sh > 63:
            raise ValueError("truncated or overlong varint")
        c = b[i]; i += 1
        x |= (c & 0x7F) << sh; sh += 7
        if not c & 0x80:
            return x, i
def wire_fields(b, what):
    # (field number, wire type, value) of each field of a protobuf message's bytes; fixed64
    # values as doubles, fixed32 ones as None.
    i = 0
    while i < len(b):
        key, i = varint(b, i)
        num, wt = key >> 3, key & 7
        if wt == 0:
            v, i = varint(b, i)
        elif wt == 1:
            if i + 8 > len(b): raise ValueError("truncated fixed64")
            v = struct.unpack_from("<d", b, i)[0]; i += 8
        elif wt == 2:
            n, i = varint(b, i)
            if i + n > len(b): raise ValueError("truncated field %d" % num)
            v = b[i:i + n]; i += n
        elif wt == 5:
            if i + 4 > len(b): raise ValueError("truncated fixed32")
            v = None; i += 4
        else:
            raise ValueError("wire type %d (field %d): not a %s" % (wt, num, what))
        yield num, wt, v
def unseal(b, path):
    # A policy file is a CheckpointFile envelope (checkpoint.proto: kind 1, schema_version 2,
    # payload 3, crc32c 4) around the PolicySnapshot; the earlier format was the bare message.
    if not b or b[0] != 0x0A:
        return b
    f = {num: v for num, wt, v in wire_fields(b, "policy file") if wt == 2}
    if f.get(1) != b"policy" or 3 not in f:
        raise ValueError("%s: not a policy file (kind %r)" % (path, f.get(1)))
    return f[3]
def read_snapshot(path):
    out = {}
    for num, wt, v in wire_fields(unseal(open(path, "rb").read(), path), "PolicySnapshot"):
        if num in FIELDS:
            want = {17: 1, 18: 1, 2: 2, 12: 2}.get(num, 0)
            if wt != want:
                raise ValueError("field %s has wire type %d, expected %d" % (FIELDS[num], wt, want))
            out[FIELDS[num]] = v.decode("utf-8", "replace") if isinstance(v, bytes) else v
    if "algorithm" not in out:
        raise ValueError("no algorithm field: not a PolicySnapshot")
    return out

def snapshot_files(run_dir):
    fs = []
    for f in glob.glob(os.path.join(run_dir, "checkpoints", "policy_w*.pb")):
        m = re.fullmatch(r"policy_w(\d+)\.pb", os.path.basename(f))
        if m: fs.append((int(m.group(1)), f))
    return sorted(fs)

# -- CPU sampler: utime+stime of the run's processes every PERIOD s
CLK = os.sysconf("SC_CLK_TCK")
def proc_stat(pid):
    try:
        with open("/proc/%d/stat" % pid, "rb") as f: s = f.read().decode("ascii", "replace")
    except OSError:
        return None
    r = s[s.rfind(")") + 2:].split()
    return r[0], int(r[1]), int(r[11]) + int(r[12]), int(r[19])  # state, ppid, ticks, start time
def on_domain(pid, domain):
    try:
        with open("/proc/%d/cmdline" % pid, "rb") as f: a = f.read().split(b"\0")
    except OSError:
        return False
    if not a or not os.path.basename(a[0]).startswith(b"skyforge_"): return False
    return any(a[k] == b"--domain" and a[k + 1] == domain.encode() for k in range(len(a) - 1))
def cmd_sample(root, domain, timeline, shm_out, period=0.5):
    root = int(root)
    stop = []
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C goes to the run; the script stops us
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    seen, domain_cache, shm, n = {}, {}, set(), 0
    with open(timeline, "w") as f:
        f.write("epoch_s,cpu_s,processes\n")
        while True:
            now = time.time()
            stats = {}
            for name in os.listdir("/proc"):
                if name.isdigit():
                    st = proc_stat(int(name))
                    if st: stats[int(name)] = st
            kids = {}
            for pid, st in stats.items(): kids.setdefault(st[1], []).append(pid)
            members, todo = set(), [root] if root in stats else []
            while todo:
                p = todo.pop()
                if p not in members:
                    members.add(p); todo.extend(kids.get(p, []))
            if domain:  # a process of the run that left the tree (re-parented)
                for pid, st in stats.items():
                    if pid not in members:
                        k = (pid, st[3])
                        if k not in domain_cache: domain_cache[k] = on_domain(pid, domain)
                        if domain_cache[k]: members.add(pid)
            for pid in members:
                seen[(pid, stats[pid][3])] = stats[pid][2]  # a process that exited keeps its last value
                if shm_out and n % 4 == 0:
                    try:
                        with open("/proc/%d/maps" % pid) as m:
                            for line in m:
                                k = line.find("/dev/shm/")
                                if k >= 0: shm.add(line[k:].split()[0])
                    except OSError:
                        pass
            f.write("%.3f,%.3f,%d\n" % (now, sum(seen.values()) / CLK, len(members)))
            f.flush()
            n += 1
            rs = stats.get(root)
            if rs is None or rs[0] in "ZX" or stop: break
            time.sleep(period)
    if shm_out:
        with open(shm_out, "w") as g: g.write("".join(s + "\n" for s in sorted(shm)))

def interp(tl, t):
    """CPU total at epoch time t from the timeline [(epoch, cpu)], clamped at its ends."""
    if not tl: return None
    if t <= tl[0][0]: return tl[0][1]
    if t >= tl[-1][0]: return tl[-1][1]
    lo, hi = 0, len(tl) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tl[mid][0] <= t: lo = mid
        else: hi = mid
    (t0, c0), (t1, c1) = tl[lo], tl[hi]
    return c0 + (c1 - c0) * (t - t0) / (t1 - t0) if t1 > t0 else c1

def fmt_steps(n):
    return "%.1fk" % (n / 1e3) if n < 1e6 else "%.2fM" % (n / 1e6)
def point_text(p):
    return ("success %.0f %%, settled error %.4f m, peak tilt %.1f deg, %d crashes"
            % (100 * p["success_rate"], p["mean_error"], p["peak_tilt_deg"], p["crashes"]))

def cmd_seed(a):
    run, seed, mode = a["run_dir"], a["seed"], a["mode"]
    ts, te = float(a["target_success"]), float(a["target_error"])
    launch = float(a["launch_epoch"])
    problems = []
    tl = []
    try:
        with open(a["timeline"]) as f:
            for r in csv.DictReader(f): tl.append((float(r["epoch_s"]), float(r["cpu_s"])))
    except OSError:
        problems.append("no CPU timeline")
    points = []
    for ms, path in snapshot_files(run):
        s = read_snapshot(path)
        mtime = os.stat(path).st_mtime
        for k in ("wall_s", "cpu_s", "env_steps"):
            if k not in s: problems.append("%s has no %s field" % (os.path.basename(path), k))
        wall = s.get("wall_s", ms / 1000.0)
        if "wall_s" in s and abs(wall - ms / 1000.0) > 0.5:
            problems.append("%s: wall_s %.3f differs from its name" % (os.path.basename(path), wall))
        sampled = interp(tl, mtime)
        cpu_snap = s.get("cpu_s")
        if mode == "single" and cpu_snap is not None:
            cpu = cpu_snap
            if sampled is not None and (sampled < cpu_snap - 1.0 or sampled > cpu_snap + max(2.0, 0.1 * cpu_snap)):
                problems.append("%s: sampled CPU %.1f s vs the trainer's cpu_s %.1f s" % (os.path.basename(path), sampled, cpu_snap))
        else:
            cpu = sampled if sampled is not None else float("nan")
        ev = os.path.join(run, "eval", "w%d" % ms, "summary.json")
        try:
            with open(ev) as f: e = json.load(f)
        except (OSError, ValueError) as x:
            problems.append("no evaluation for %s (%s)" % (os.path.basename(path), x))
            continue
        points.append(dict(seed=seed, wall_s=wall, cpu_s=cpu, env_steps=int(s.get("env_steps", 0)),
                           success_rate=float(e["success_rate"]), mean_error=float(e["mean_error"]),
                           peak_tilt_deg=float(e["peak_tilt_deg"]), crashes=int(e["crashes"]),
                           cpu_s_snapshot=cpu_snap, cpu_s_sampled=sampled, launch_s=mtime - launch,
                           stage=s.get("stage", 0), file=os.path.relpath(path, a["out"]), meets=e.get("meets", True)))
    points.sort(key=lambda p: p["wall_s"])
    res = dict(seed=seed, status="ok", problems=problems, snapshots=len(points), ended_by=a["ended_by"],
               load=a["load"], budget_s=float(a["budget"]), points=points, reached=None, best=None, final=None)
    if not points:
        res["status"] = "failed"
        res["reason"] = "no evaluated snapshot"
    else:
        res["final"] = points[-1]
        res["best"] = max(points, key=lambda p: (p["success_rate"], -p["mean_error"]))
        res["reached"] = next((p for p in points if p["success_rate"] >= ts and p["mean_error"] <= te and p["meets"]),
                              None)
        starts = sorted(p["launch_s"] - p["wall_s"] for p in points)
        res["clock_offset_s"] = starts[len(starts) // 2]
    with open(os.path.join(run, "bench.json"), "w") as f: json.dump(res, f, indent=1)
    print_seed(res)
    return 0

def print_seed(res):
    seed = res["seed"]
    if res["status"] != "ok":
        print("seed %s: FAILED: %s" % (seed, res.get("reason", "?")))
        return
    r, b, fi = res["reached"], res["best"], res["final"]
    if r:
        print("seed %s: target reached at %.1f s wall, %.1f s CPU, %s env steps (%s)"
              % (seed, r["wall_s"], r["cpu_s"], fmt_steps(r["env_steps"]), point_text(r)))
    else:
        print("seed %s: target not reached in %g s (%d snapshots; best at %.1f s wall: success %.0f %%, settled error %.4f m)"
              % (seed, res["budget_s"], res["snapshots"], b["wall_s"], 100 * b["success_rate"], b["mean_error"]))
    print("seed %s: final snapshot at %.1f s wall, %.1f s CPU, %s env steps: %s%s"
          % (seed, fi["wall_s"], fi["cpu_s"], fmt_steps(fi["env_steps"]), point_text(fi),
             "" if res["ended_by"] == "budget" else " (training ended by %s)" % res["ended_by"]))
    print("seed %s: trainer clock started %.2f s after launch; load average at start %s"
          % (seed, res.get("clock_offset_s", float("nan")), res["load"]))
    for p in res["problems"]:
        print("seed %s: PROBLEM: %s" % (seed, p))

def cmd_failed(a):
    res = dict(seed=a["seed"], status="failed", reason=a["reason"], problems=[], points=[], load=a.get("load", ""))
    with open(os.path.join(a["run_dir"], "bench.json"), "w") as f: json.dump(res, f, indent=1)
    print_seed(res)
    return 0

def cmd_summary(a):
    out, seeds = a["out"], a["seeds"].split()
    ts, te = float(a["target_success"]), float(a["target_error"])
    results = []
    for s in seeds:
        try:
            with open(os.path.join(out, "seed%s" % s, "bench.json")) as f: results.append(json.load(f))
        except (OSError, ValueError):
            results.append(dict(seed=s, status="failed", reason="no result (not run)", problems=[], points=[]))
    cols = ["seed", "wall_s", "cpu_s", "env_steps", "success_rate", "mean_error", "peak_tilt_deg", "crashes"]
    with open(os.path.join(out, "curve.csv"), "w") as f:
        f.write(",".join(cols) + "\n")
        for r in results:
            for p in r["points"]:
                f.write("%s,%.3f,%.3f,%d,%.4f,%.6f,%.3f,%d\n" % (r["seed"], p["wall_s"], p["cpu_s"], p["env_steps"],
                        p["success_rate"], p["mean_error"], p["peak_tilt_deg"], p["crashes"]))
    with open(os.path.join(out, "snapshots.csv"), "w") as f:
        f.write("seed,wall_s,launch_s,cpu_s,cpu_s_snapshot,cpu_s_sampled,env_steps,stage,success_rate,mean_error,peak_tilt_deg,crashes,file\n")
        na = lambda v: "" if v is None else "%.3f" % v
        for r in results:
            for p in r["points"]:
                f.write("%s,%.3f,%.3f,%.3f,%s,%s,%d,%d,%.4f,%.6f,%.3f,%d,%s\n" % (r["seed"], p["wall_s"], p["launch_s"],
                        p["cpu_s"], na(p["cpu_s_snapshot"]), na(p["cpu_s_sampled"]), p["env_steps"], p["stage"],
                        p["success_rate"], p["mean_error"], p["peak_tilt_deg"], p["crashes"], p["file"]))
    lines = [open(a["header"]).read().rstrip("\n"), "",
             "| seed | reached at wall s | CPU s | env steps | success | settled error (m) | peak tilt (deg) | final success | final error (m) |",
             "|---|---|---|---|---|---|---|---|---|"]
    notes, all_ok, reached_walls = [], True, []
    for r in results:
        if r["status"] != "ok":
            all_ok = False
            lines.append("| %s | FAILED: %s | | | | | | | |" % (r["seed"], r.get("reason", "?").replace("|", "/")))
            continue
        fi = r["final"]
        fin = "%.0f %% | %.4f" % (100 * fi["success_rate"], fi["mean_error"])
        p = r["reached"]
        if p:
            reached_walls.append(p["wall_s"])
            lines.append("| %s | %.1f | %.1f | %s | %.0f %% | %.4f | %.1f | %s |" % (r["seed"], p["wall_s"], p["cpu_s"],
                         fmt_steps(p["env_steps"]), 100 * p["success_rate"], p["mean_error"], p["peak_tilt_deg"], fin))
        else:
            all_ok = False
            b = r["best"]
            lines.append("| %s | not reached (best at %.1f) | - | - | %.0f %% | %.4f | %.1f | %s |" % (r["seed"], b["wall_s"],
                         100 * b["success_rate"], b["mean_error"], b["peak_tilt_deg"], fin))
        notes.append("- seed %s: %d snapshots, final at %.1f s wall / %.1f s CPU / %s env steps%s; trainer clock started "
                     "%.2f s after launch; load average at start %s" % (r["seed"], r["snapshots"], fi["wall_s"], fi["cpu_s"],
                     fmt_steps(fi["env_steps"]), "" if r["ended_by"] == "budget" else ", training ended by " + r["ended_by"],
                     r.get("clock_offset_s", float("nan")), r.get("load", "")))
        notes += ["- seed %s: PROBLEM: %s" % (r["seed"], x) for x in r["problems"]]
        if r["problems"]: all_ok = False
    n_ok = len(reached_walls)
    w = sorted(reached_walls)
    med = (w[n_ok // 2] if n_ok % 2 else 0.5 * (w[n_ok // 2 - 1] + w[n_ok // 2])) if n_ok else None
    lines += ["", "Reached by %d of %d seeds%s. A row without a wall time gives the best snapshot (highest success, "
              "then lowest error) in place of the first one at the target."
              % (n_ok, len(results), "" if med is None else "; median wall time to the target %.1f s" % med), ""]
    lines += notes + ["", "Files: curve.csv, curve.png, snapshots.csv, command.txt, seed<S>/ (the run, eval/w<ms>/, "
                      "cpu_timeline.csv, bench.json)."]
    with open(os.path.join(out, "summary.md"), "w") as f: f.write("\n".join(lines) + "\n")
    print("%d of %d seeds reached the target (success >= %g, settled error <= %g m)" % (n_ok, len(results), ts, te))
    return 0 if all_ok and n_ok == len(results) else 1

def cmd_sweep_summary(a):
    """summary.json of a snapshot's sweep: the worst nominal point, the worst extreme, and
    whether every point reaches the PID's success there (pid_sweep.json)."""
    rows = json.load(open(a["sweep"]))["rows"]
    pid = {}
    if a.get("pid"):
        for r in json.load(open(a["pid"]))["rows"]: pid[(r["axis"], r["value"])] = r["success_rate"]
    nominal = [r for r in rows if r["nominal"]]
    extreme = [r for r in rows if not r["nominal"]]
    behind = [r for r in rows if r["success_rate"] + 1e-9 < pid.get((r["axis"], r["value"]), 0.0)]
    ext = min((r["success_rate"] for r in extreme), default=1.0)
    ts, te, tx = float(a["target_success"]), float(a["target_error"]), float(a["target_extreme"])
    e = dict(success_rate=min(r["success_rate"] for r in nominal), mean_error=max(r["mean_error"] for r in nominal),
             peak_tilt_deg=max(r["peak_tilt_deg"] for r in rows), crashes=sum(r["crashes"] for r in rows),
             extreme_success=ext, points=len(rows), behind_pid=["%s=%g" % (r["axis"], r["value"]) for r in behind])
    # The hover test's tilt swing on the nominal plants in calm air without noise (wind and noise
    # swing a hovering vehicle by design: those points are gust and noise response, not oscillation).
    calm = [r for r in nominal if not (r["axis"] in ("wind", "noise") and r["value"] > 0)]
    e["hover_swing_deg"] = max((r.get("hover_tilt_p2p_deg") or 0.0 for r in calm), default=0.0)
    e["meets"] = e["success_rate"] >= ts and e["mean_error"] <= te and ext >= tx and not behind
    with open(a["out"], "w") as f: json.dump(e, f, indent=1)
    return 0

def cmd_brief(path):
    e = json.load(open(path))
    print("success %.0f %%, settled error %.4f m, peak tilt %.1f deg, %d crashes"
          % (100 * e["success_rate"], e["mean_error"], e["peak_tilt_deg"], e["crashes"]) +
          ("" if "hover_swing_deg" not in e else "; calm hover swing %.2f deg" % e["hover_swing_deg"]) +
          ("" if "extreme_success" not in e else "; extremes %.0f %%%s%s" % (
              100 * e["extreme_success"], "; behind the PID at %d points (%s%s)" % (
                  len(e["behind_pid"]), ", ".join(e["behind_pid"][:3]), ", ..." if len(e["behind_pid"]) > 3 else "")
              if e["behind_pid"] else "",
              "; MEETS" if e["meets"] else "")))

def kv(args):
    d = {}
    for x in args:
        k, _, v = x.partition("=")
        d[k] = v
    return d

if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "evalseed":    # SEED CONFIGURED -> the in-run evaluations' trial seed
        print(int(args[1]) if int(args[1]) != 0 else derive_seed(int(args[0]), 900))
    elif cmd == "sample":    # ROOT_PID DOMAIN TIMELINE SHM_OUT
        cmd_sample(args[0], args[1], args[2], args[3])
    elif cmd == "snapshots":  # RUN_DIR -> paths, oldest first; checks each parses
        for ms, p in snapshot_files(args[0]):
            try:
                read_snapshot(p)
            except (OSError, ValueError) as e:
                print("bench_learning.sh: %s: %s" % (p, e), file=sys.stderr); sys.exit(1)
            print(p)
    elif cmd == "sweep_summary":
        sys.exit(cmd_sweep_summary(kv(args)))
    elif cmd == "brief":
        cmd_brief(args[0])
    elif cmd == "seed":
        sys.exit(cmd_seed(kv(args)))
    elif cmd == "failed":
        sys.exit(cmd_failed(kv(args)))
    elif cmd == "summary":
        sys.exit(cmd_summary(kv(args)))
    else:
        sys.exit("unknown helper command " + cmd)
PYEOF
helper() { "$py" "$helper" "$@"; }

# ---------------------------------------------------------------- resolve the config
resolve_sets=()
for s in "${user_sets[@]}"; do resolve_sets+=(--set "$s"); done
resolved="$("$bin/learner/skyforge_train" -c "$config" --set 'trainer { eval_interval_steps: 0 }' "${resolve_sets[@]}" \
  --print-config 2>&1)" ||
  die "CONFIG '$config' or a --set snippet is invalid (--set #1 is the benchmark's own, yours count from #2):"$'\n'"$resolved"
# top-level block field: field BLOCK NAME
field() { awk -v b="$1" -v n="$2" '$0 == b " {" { t = 1; next } t && /^}/ { exit } t && $1 == n ":" { print $2; exit }' <<<"$resolved"; }
name=$(awk -F'"' '/^name:/ { print $2; exit }' <<<"$resolved")
name="${name:-skyforge}"
if [[ -z "$budget" ]]; then
  budget=$(field trainer max_wall_time_s)
  awk -v v="${budget:-0}" 'BEGIN { exit !(v > 0) }' || budget=60
fi
if [[ -z "$interval" ]]; then
  interval=$(awk -v b="$budget" 'BEGIN { i = b / 10; if (i < 2) i = 2; printf "%g", i }')
fi
awk -v i="$interval" -v b="$budget" 'BEGIN { exit !(i <= b) }' ||
  die "--interval-s ($interval s) is longer than the budget ($budget s): no snapshot would be written"
configured_eval_seed=$(field trainer eval_seed)
configured_eval_seed="${configured_eval_seed:-0}"
if [[ "$(field curriculum enabled)" != "false" && "$(field curriculum gate)" == "EVALUATION" &&
      "$(field trainer eval_interval_steps)" == "0" ]]; then
  echo "$me: warning: this config's curriculum promotes on in-run evaluations (curriculum.gate: EVALUATION), which the" \
       "benchmark turns off: it will not promote. Turn them back on with --set 'trainer { eval_interval_steps: N }'." >&2
fi
for s in $seeds; do
  inrun=$(helper evalseed "$s" "$configured_eval_seed")
  [[ "$inrun" != "$eval_seed" ]] ||
    die "--eval-seed $eval_seed is the trial seed the in-run evaluations of seed $s use: choose another"
done
# The evaluation arguments, checked now (a PID run of one trial) rather than after training.
check="$("$bin/learner/skyforge_eval" -c "$config" "${resolve_sets[@]}" --pid --trials 1 --seed "$eval_seed" "${eval_args[@]}" 2>&1)" ||
  die "--eval-args \"$eval_args_text\": skyforge_eval refuses them:"$'\n'"$check"

if [[ -z "$out" ]]; then
  out="runs/bench_learning/$name"
  [[ $distributed -eq 1 ]] && out+="_distributed"
fi
existing=""
for f in "$out"/seed* "$out"/summary.md "$out"/curve.csv; do [[ -e "$f" ]] && existing+="${existing:+ }$f"; done
if [[ -n "$existing" ]]; then
  [[ $force -eq 1 ]] || die "--out: $out already holds results ($existing); use another --out, or --force to replace them"
  for s in $seeds; do rm -rf "$out/seed$s"; done
  rm -f "$out"/summary.md "$out"/curve.csv "$out"/curve.png "$out"/snapshots.csv
fi
mkdir -p "$out" || die "--out: cannot create $out"
out="$(cd "$out" && pwd)"

mode=single
[[ $distributed -eq 1 ]] && mode=distributed
bench_set="trainer { max_wall_time_s: $budget snapshot_interval_s: $interval }"
commit="$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?')"
[[ -n "$(git -C "$root" status --porcelain --untracked-files=no 2>/dev/null)" ]] && commit+=" + uncommitted changes"
config_md="\`$config\`"
for u in "${user_sets[@]}"; do config_md+=", --set \`$u\`"; done
how="single process (skyforge_train)"
n_actors_text="${actors:-$(field distributed num_actors)}"
[[ $distributed -eq 1 ]] && how="distributed (deploy/launch.sh, ${n_actors_text:-2} actors)"
{
  echo "# Learning benchmark: $name"
  echo
  echo "- config: $config_md"
  echo "- trainer: $how; budget $budget s of wall time per seed, a policy snapshot every $interval s; seeds $seeds"
  if [[ $sweep -eq 1 ]]; then
    echo "- evaluation: skyforge_eval --sweep (the robustness sweep), $trials trials per point, trial seed $eval_seed, after training"
    echo "- target: at every nominal point success >= $target_success and settled error <= $target_error m; at every extreme success >= $target_extreme; at every point at least the payload-tuned PID's success (pid_sweep/)"
  else
    echo "- evaluation: skyforge_eval $eval_args_text, $trials trials, trial seed $eval_seed, after training"
    echo "- target: success >= $target_success and settled error <= $target_error m"
  fi
  echo "- CPU time: $([[ $mode == single ]] && echo "the trainer's process CPU time (snapshot cpu_s)" ||
                      echo "all run processes (launcher, replay, learner, actors, monitor), sampled from /proc every 0.5 s")"
  echo "- machine: $(nproc) cores, $(awk -F': ' '/^model name/ { print $2; exit }' /proc/cpuinfo); $(date -u '+%Y-%m-%d %H:%M UTC'); commit $commit"
} > "$out/.header.md"
{ printf '%q ' "$0" "$config" --seeds "$seeds" --budget-s "$budget" --interval-s "$interval" --trials "$trials" \
    --eval-seed "$eval_seed" --target-success "$target_success" --target-error "$target_error" --eval-args "$eval_args_text" \
    --out "$out"; [[ $distributed -eq 1 ]] && printf '%q ' --distributed ${actors:+--actors "$actors"}
  [[ $sweep -eq 1 ]] && printf '%q ' --sweep --target-extreme "$target_extreme"
  for s in "${user_sets[@]}"; do printf '%q ' --set "$s"; done; echo; } > "$out/command.txt"

echo "$me: $name, $how, budget $budget s, snapshots every $interval s, seeds: $seeds -> $out"
if [[ $sweep -eq 1 ]]; then
  # The payload-tuned PID's sweep on the run's config (training does not change it), once.
  echo "$me: the payload-tuned PID's sweep ($trials trials per point) -> $out/pid_sweep/"
  mkdir -p "$out/pid_sweep"
  "$bin/learner/skyforge_eval" -c "$config" "${resolve_sets[@]}" --pid-payload --sweep --trials "$trials" \
    --seed "$eval_seed" --out "$out/pid_sweep" > "$out/pid_sweep/eval.log" 2>&1 ||
    { tail -n 5 "$out/pid_sweep/eval.log" >&2; die "the PID's sweep failed (see $out/pid_sweep/eval.log)"; }
fi

# ------------------------------------------------------------------------ the seeds
free_domain() {  # a DDS domain no running process uses
  local used d k
  used=" $(cat /proc/[0-9]*/cmdline 2>/dev/null | tr '\0' '\n' | grep -A1 -x -- --domain | grep -E '^[0-9]+$' | tr '\n' ' ') "
  for (( k = 0; k < 50; k++ )); do
    d=$(( 10 + RANDOM % 200 ))
    [[ "$used" == *" $d "* ]] || { echo "$d"; return; }
  done
  echo $(( 10 + RANDOM % 200 ))
}
strays() {  # Skyforge processes still running on $domain
  grep -l -a -P "skyforge_(replay|learner|actor|monitor)\x00.*--domain\x00${domain}\x00" /proc/[0-9]*/cmdline 2>/dev/null |
    cut -d/ -f3 | tr '\n' ' '
}
failures=0
for s in $seeds; do
  [[ $interrupted -eq 1 ]] && { echo "$me: interrupted" >&2; exit 130; }
  run="$out/seed$s"
  mkdir -p "$run"
  load="$(cut -d' ' -f1-3 /proc/loadavg)"
  domain=""
  if [[ $mode == single ]]; then
    log="$run/train.log"
    cmd=("$bin/learner/skyforge_train" -c "$config" --seed "$s" --run-dir "$run"
         --set 'trainer { eval_interval_steps: 0 }' "${resolve_sets[@]}" --set "$bench_set")
  else
    log="$run/launch.log"
    domain="${SKYFORGE_DOMAIN:-$(free_domain)}"
    cmd=("$root/deploy/launch.sh" -c "$config" --run-dir "$run" --domain "$domain" ${actors:+--actors "$actors"}
         --set 'trainer { eval_interval_steps: 0 }' "${resolve_sets[@]}" --set "seed: $s" --set "$bench_set")
  fi
  printf '%q ' "${cmd[@]}" > "$run/train_command.txt"; echo >> "$run/train_command.txt"
  echo "seed $s: training for at most $budget s (log: $log${domain:+, DDS domain $domain}; load average $load)"
  launch_epoch="$EPOCHREALTIME"
  start_child "$log" "${cmd[@]}"
  "$py" "$helper" sample "$child" "$domain" "$run/cpu_timeline.csv" "$([[ $mode == distributed ]] && echo "$tmp/shm_$s")" &
  sampler=$!
  wait_child; rc=$?
  wait "$sampler" 2>/dev/null; sampler=""
  # 130: the trainer or launcher was interrupted (also when a SIGINT reached it but not us, as
  # when this script was started in the background and so ignores SIGINT).
  if [[ $interrupted -eq 1 || $rc -eq 130 ]]; then
    echo "$me: interrupted: the training of seed $s stopped (exit status $rc); no evaluation" >&2
    exit 130
  fi
  if [[ $mode == distributed ]]; then
    left="$(strays)"
    if [[ -n "$left" ]]; then
      echo "seed $s: PROBLEM: processes of domain $domain still running after the launcher exited: $left; stopping them" >&2
      kill -TERM $left 2>/dev/null; sleep 2; left="$(strays)"; [[ -z "$left" ]] || kill -KILL $left 2>/dev/null
      failures=$(( failures + 1 ))
    fi
    # /dev/shm files the run's processes had mapped and left behind (nobody maps them any more).
    shm_left=()
    while read -r f; do
      [[ -n "$f" && -e "$f" ]] || continue
      grep -q -F -- "$f" /proc/[0-9]*/maps 2>/dev/null && continue
      shm_left+=("$f")
    done < "$tmp/shm_$s"
    if [[ ${#shm_left[@]} -gt 0 ]]; then
      echo "seed $s: PROBLEM: the run left ${#shm_left[@]} shared-memory file(s) it had mapped: ${shm_left[*]}; removed" >&2
      rm -f -- "${shm_left[@]}"
    fi
  fi
  ended_by=budget
  grep -q "max_wall_time_s reached" "$log" "$run/logs/learner.log" 2>/dev/null || ended_by="total_steps or stop_at_success"
  if [[ $rc -ne 0 ]]; then
    echo "seed $s: training FAILED with exit status $rc; last lines of $log:" >&2
    tail -n 8 "$log" | sed 's/^/    /' >&2
    helper failed run_dir="$run" seed="$s" reason="training exited with status $rc (log: $log)" load="$load"
    failures=$(( failures + 1 ))
    continue
  fi
  snaps="$(helper snapshots "$run")" || { helper failed run_dir="$run" seed="$s" reason="an unreadable snapshot"; failures=$(( failures + 1 )); continue; }
  if [[ -z "$snaps" ]]; then
    helper failed run_dir="$run" seed="$s" reason="training wrote no policy_w*.pb snapshot (log: $log)" load="$load"
    failures=$(( failures + 1 ))
    continue
  fi
  n=$(wc -l <<<"$snaps")
  echo "seed $s: evaluating $n snapshots ($trials trials, seed $eval_seed, $eval_args_text)"
  eval_failed=0
  while read -r snap; do
    tag="$(basename "$snap" .pb)"; tag="${tag#policy_}"
    edir="$run/eval/$tag"
    mkdir -p "$edir"
    if [[ $sweep -eq 1 ]]; then
      start_child "$edir/eval.log" "$bin/learner/skyforge_eval" --checkpoint "$snap" -c "$run/config.pbtxt" --trials "$trials" \
        --seed "$eval_seed" --no-baselines --sweep --out "$edir"
      wait_child; erc=$?
      [[ $erc -eq 0 ]] && { helper sweep_summary sweep="$edir/sweep.json" pid="$out/pid_sweep/sweep.json" out="$edir/summary.json" \
        target_success="$target_success" target_error="$target_error" target_extreme="$target_extreme" || erc=1; }
    else
      start_child "$edir/eval.log" "$bin/learner/skyforge_eval" --checkpoint "$snap" -c "$run/config.pbtxt" --trials "$trials" \
        --seed "$eval_seed" --no-baselines "${eval_args[@]}" --out "$edir"
      wait_child; erc=$?
    fi
    if [[ $interrupted -eq 1 || $erc -eq 130 ]]; then echo "$me: interrupted during the evaluation of $snap" >&2; exit 130; fi
    if [[ $erc -ne 0 || ! -s "$edir/summary.json" ]]; then
      echo "seed $s: evaluation of $snap FAILED (exit status $erc):" >&2
      tail -n 5 "$edir/eval.log" | sed 's/^/    /' >&2
      eval_failed=1
      break
    fi
    printf '  %-8s %s\n' "$tag" "$(helper brief "$edir/summary.json")"
  done <<<"$snaps"
  if [[ $eval_failed -eq 1 ]]; then
    helper failed run_dir="$run" seed="$s" reason="an evaluation failed (see $run/eval/*/eval.log)" load="$load"
    failures=$(( failures + 1 ))
    continue
  fi
  helper seed run_dir="$run" out="$out" seed="$s" mode="$mode" timeline="$run/cpu_timeline.csv" launch_epoch="$launch_epoch" \
    target_success="$target_success" target_error="$target_error" budget="$budget" ended_by="$ended_by" load="$load" ||
    failures=$(( failures + 1 ))
done

[[ $interrupted -eq 1 ]] && { echo "$me: interrupted" >&2; exit 130; }
helper summary out="$out" seeds="$seeds" header="$out/.header.md" target_success="$target_success" target_error="$target_error"
status=$?
rm -f "$out/.header.md"
if [[ -s "$out/curve.csv" && $(wc -l < "$out/curve.csv") -gt 1 ]]; then
  "$py" "$root/deploy/plot_learning.py" "$out/curve.csv" -o "$out/curve.png" --target-success "$target_success" \
    --target-error "$target_error" --title "$name: $how, $eval_args_text" >/dev/null || { echo "$me: the plot failed" >&2; status=1; }
fi
made=""
for f in summary.md curve.csv curve.png snapshots.csv; do [[ -s "$out/$f" ]] && made+="${made:+, }$f"; done
echo "$me: results in $out ($made)"
[[ $failures -eq 0 ]] || status=1
exit "$status"
