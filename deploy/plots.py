#!/usr/bin/python3
"""Skyforge plots: learning curves, error distributions, 3-D trajectories and reward surfaces.

Reads the files the C++ tools write and renders PNGs (matplotlib, Agg backend, dpi 120):

  curves   episode return / success / final error vs environment steps, one line per group
           (mean over its runs, band = min..max or +-1 std across runs)      RUN/episodes.csv
  kde      kernel density of final positional errors per group              EVAL/trials.csv
  hist     histogram of final distances with a fitted gamma distribution    EVAL/trials.csv
  traj3d   3-D trajectory through its waypoints, coloured by mass           EVAL/trajectory_<k>.csv
  surface  reward surface over x-y around the target                        skyforge_eval --reward-surface
  all      several of the above from a JSON spec (see `plots.py all --help`)

Columns are found by header name; extra columns are ignored. Bad input (missing file or column,
unparsable number) gives a one-line message on stderr and exit status 2. The packages come from
deploy/install_deps.sh (python3-matplotlib python3-numpy python3-scipy).

Examples:
  deploy/plots.py curves -o out/curves.png --group TD3=runs/td3_s1,runs/td3_s2 --group DDPG=runs/ddpg_s1
  deploy/plots.py kde -o out/kde.png --group curriculum=out/eval_c --group none=out/eval_n
  deploy/plots.py hist -o out/hist.png out/eval_c
  deploy/plots.py traj3d -o out/traj.png out/eval_c/trajectory_0.csv
  deploy/plots.py surface -o out/surface.png out/surface.csv
"""

import argparse
import csv
import json
import math
import os
import sys

PROG = "plots.py"
DPI = 120


class PlotError(Exception):
    """Bad input: reported as one line, exit status 2."""


try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors
    from mpl_toolkits.mplot3d.art3d import Line3DCollection
    import numpy as np
    from scipy import stats
except ImportError as e:  # pragma: no cover - depends on the machine
    sys.stderr.write(
        f"{PROG}: error: missing Python package ({e}); install python3-matplotlib python3-numpy "
        "python3-scipy with deploy/install_deps.sh\n"
    )
    sys.exit(1)


# ----------------------------------------------------------------------------- input


def read_csv(path, required, what="file"):
    """Reads a CSV with a header into {column: list of str}; checks the required columns."""
    if not os.path.exists(path):
        raise PlotError(f"{path}: no such {what}")
    if os.path.isdir(path):
        raise PlotError(f"{path}: is a directory, expected a CSV file")
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise PlotError(f"{path}: cannot read: {e}")
    if not rows or not rows[0]:
        raise PlotError(f"{path}: empty file (no header)")
    header = [h.strip() for h in rows[0]]
    index = {}
    for i, h in enumerate(header):
        index.setdefault(h, i)
    missing = [c for c in required if c not in index]
    if missing:
        raise PlotError(f"{path}: missing column(s) {', '.join(missing)} (header: {','.join(header)})")
    data = {c: [] for c in header}
    lines = []
    for line_no, r in enumerate(rows[1:], start=2):
        if not r or all(not v.strip() for v in r):
            continue
        if len(r) < len(header):
            # A partially written last line (a run still in progress) is dropped; others are errors.
            if line_no == len(rows):
                continue
            raise PlotError(f"{path}:{line_no}: {len(r)} fields, header has {len(header)}")
        for c, i in index.items():
            data[c].append(r[i].strip())
        lines.append(line_no)
    data["__path__"] = path
    data["__lines__"] = lines
    return data


def numbers(data, column):
    """Column as a float array ('nan'/'inf' accepted, as the C++ tools write them)."""
    out = np.empty(len(data[column]))
    for k, v in enumerate(data[column]):
        try:
            out[k] = float(v)
        except ValueError:
            raise PlotError(f"{data['__path__']}:{data['__lines__'][k]}: column {column}: not a number: {v!r}")
    return out


def resolve(path, name):
    """A directory argument means the file `name` inside it; a file is taken as is."""
    return os.path.join(path, name) if os.path.isdir(path) else path


def check_exists(path, what):
    if not os.path.exists(path):
        raise PlotError(f"{path}: no such {what}")


def parse_group(text):
    """LABEL=PATH1,PATH2,... -> (label, [paths])."""
    label, sep, paths = text.partition("=")
    label = label.strip()
    items = [p.strip() for p in paths.split(",") if p.strip()]
    if not sep or not label or not items:
        raise argparse.ArgumentTypeError(f"expected LABEL=PATH[,PATH...], got {text!r}")
    return label, items


def run_series(run, metric):
    """(env_steps, per-episode value) of one run directory, sorted by env_steps."""
    check_exists(run, "run directory")
    column = {"return": "return", "success": "end", "error": "final_distance"}[metric]
    d = read_csv(resolve(run, "episodes.csv"), ["env_steps", column], "episodes file")
    steps = numbers(d, "env_steps")
    if metric == "success":
        values = np.array([1.0 if v == "success" else 0.0 for v in d["end"]])
    else:
        values = numbers(d, column)
    ok = np.isfinite(steps) & np.isfinite(values)
    steps, values = steps[ok], values[ok]
    if len(steps) < 2:
        raise PlotError(f"{d['__path__']}: fewer than 2 episodes to plot")
    order = np.argsort(steps, kind="stable")
    return steps[order], values[order]


def moving_average(values, n):
    """Trailing mean over the last n values (fewer at the start)."""
    c = np.concatenate(([0.0], np.cumsum(values)))
    i = np.arange(1, len(values) + 1)
    lo = np.maximum(0, i - n)
    return (c[i] - c[lo]) / (i - lo)


def eval_errors(path):
    """Final positional errors (m) of one evaluation directory (or its trials.csv)."""
    check_exists(path, "evaluation directory")
    d = read_csv(resolve(path, "trials.csv"), ["final_error"], "trials file")
    e = numbers(d, "final_error")
    e = e[np.isfinite(e)]
    if len(e) == 0:
        raise PlotError(f"{d['__path__']}: no finite final_error values")
    return e


# ----------------------------------------------------------------------------- output


def save(fig, out):
    parent = os.path.dirname(os.path.abspath(out))
    try:
        os.makedirs(parent, exist_ok=True)
        fig.savefig(out, dpi=DPI, format="png", metadata={"Software": None})
    except OSError as e:
        raise PlotError(f"{out}: cannot write: {e.strerror or e}")
    finally:
        plt.close(fig)
    print(f"{PROG}: wrote {out}")


def fmt_steps(ax):
    ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3), useMathText=True)


# ----------------------------------------------------------------------------- plots

METRIC_LABEL = {
    "return": ("episode return", "Episode return"),
    "success": ("success rate (fraction of episodes)", "Success rate"),
    "error": ("final distance to target (m)", "Final distance to target"),
}


def plot_curves(out, groups, metric="return", smooth=100, band="minmax", title=None):
    if smooth < 1:
        raise PlotError(f"--smooth must be >= 1, got {smooth}")
    fig, ax = plt.subplots(figsize=(9, 5.5))
    prop = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for g, (label, runs) in enumerate(groups):
        series = []
        for run in runs:
            s, v = run_series(run, metric)
            series.append((s, moving_average(v, smooth)))
        lo = max(s[0] for s, _ in series)
        hi = min(s[-1] for s, _ in series)
        if not hi > lo:  # runs do not overlap: use the union, each held at its ends
            lo, hi = min(s[0] for s, _ in series), max(s[-1] for s, _ in series)
        grid = np.linspace(lo, hi, 400)
        ys = np.array([np.interp(grid, s, v) for s, v in series])
        mean = ys.mean(axis=0)
        color = prop[g % len(prop)]
        n = len(series)
        ax.plot(grid, mean, color=color, lw=2, label=f"{label}: mean of {n} run{'s' if n > 1 else ''}")
        if n > 1:
            if band == "std":
                sd = ys.std(axis=0)
                lower, upper, what = mean - sd, mean + sd, "±1 std across runs"
            else:
                lower, upper, what = ys.min(axis=0), ys.max(axis=0), "min..max across runs"
            ax.fill_between(grid, lower, upper, color=color, alpha=0.25, lw=0, label=f"{label}: {what}")
    ylabel, name = METRIC_LABEL[metric]
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    if metric == "success":
        ax.set_ylim(-0.02, 1.02)
    fmt_steps(ax)
    ax.set_title(title or f"{name} vs environment steps (moving average over {smooth} episodes)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    save(fig, out)


def plot_kde(out, groups, title=None):
    pooled = []
    for label, evals in groups:
        e = np.concatenate([eval_errors(p) for p in evals])
        if len(e) < 2 or np.ptp(e) == 0:
            raise PlotError(f"group {label}: need at least 2 distinct final errors for a density estimate")
        pooled.append((label, e, len(evals)))
    top = max(e.max() for _, e, _ in pooled)
    grid = np.linspace(0.0, top * 1.15, 500)
    fig, ax = plt.subplots(figsize=(9, 5.5))
    prop = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    densities = [stats.gaussian_kde(e)(grid) for _, e, _ in pooled]
    top_d = max(float(d.max()) for d in densities)
    for g, ((label, e, k), dens) in enumerate(zip(pooled, densities)):
        color = prop[g % len(prop)]
        ax.plot(grid, dens, color=color, lw=2,
                label=f"{label} (n={len(e)}, {k} eval{'s' if k > 1 else ''}, median {np.median(e):.3g} m)")
        ax.fill_between(grid, dens, color=color, alpha=0.15, lw=0)
        # Rug of the trials below zero (deterministic: every value, no jitter).
        ax.plot(e, np.full_like(e, -0.04 * top_d * (g + 1)), "|", color=color, ms=9, mew=1)
    ax.axhline(0, color="black", lw=0.6)
    ax.set_ylim(-0.04 * top_d * (len(pooled) + 1), top_d * 1.08)
    ax.set_xlim(0, grid[-1])
    ax.set_xlabel("final positional error (m)")
    ax.set_ylabel("density (1/m); ticks below 0: trials")
    ax.set_title(title or "Final positional error: kernel density estimate (Gaussian KDE)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    save(fig, out)


def plot_hist(out, evals, bins="auto", title=None):
    e = np.concatenate([eval_errors(p) for p in evals])
    if len(e) < 2:
        raise PlotError("need at least 2 trials for a histogram with a fit")
    fig, ax = plt.subplots(figsize=(9, 5.5))
    ax.hist(e, bins=bins, density=True, color="#4c72b0", alpha=0.6, edgecolor="white",
            label=f"trials (n={len(e)}, {len(evals)} eval{'s' if len(evals) > 1 else ''})")
    pos = e[e > 0]
    if len(pos) >= 2 and np.ptp(pos) > 0:
        shape, _, scale = stats.gamma.fit(pos, floc=0)
        x = np.linspace(0, e.max() * 1.15, 500)
        ax.plot(x, stats.gamma.pdf(x, shape, loc=0, scale=scale), color="#c44e52", lw=2,
                label=f"gamma fit: shape k={shape:.3g}, scale θ={scale:.3g} m (mean {shape * scale:.3g} m)")
    else:
        sys.stderr.write(f"{PROG}: warning: too few positive distances for a gamma fit; histogram only\n")
    ax.set_xlim(left=0)
    ax.set_xlabel("final distance to target (m)")
    ax.set_ylabel("density (1/m)")
    ax.set_title(title or "Final distance to target: histogram and gamma fit")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    save(fig, out)


TRAJ_COLS = ["t", "x", "y", "z", "mass", "target_x", "target_y", "target_z"]


def read_trajectory(path):
    d = read_csv(path, TRAJ_COLS, "trajectory file")
    cols = {c: numbers(d, c) for c in TRAJ_COLS}
    if len(cols["t"]) < 2:
        raise PlotError(f"{path}: fewer than 2 samples")
    targets = np.stack([cols["target_x"], cols["target_y"], cols["target_z"]], axis=1)
    waypoints = []
    seen = set()
    for p in targets:
        key = tuple(p)
        if key not in seen and np.all(np.isfinite(p)):
            seen.add(key)
            waypoints.append(p)
    cols["waypoints"] = np.array(waypoints).reshape(-1, 3)
    return cols


def plot_traj3d(out, files, title=None):
    trajs = [(f, read_trajectory(f)) for f in files]
    masses = np.concatenate([t["mass"] for _, t in trajs])
    mlo, mhi = float(np.nanmin(masses)), float(np.nanmax(masses))
    if not mhi > mlo:
        mlo, mhi = mlo - 0.01, mhi + 0.01
    norm = colors.Normalize(vmin=mlo, vmax=mhi)
    cmap = plt.get_cmap("viridis")
    fig = plt.figure(figsize=(9, 7.5))
    ax = fig.add_subplot(projection="3d")
    allpts = []
    wp_done = set()
    wp_labelled = False
    markers = ["o", "s", "^", "D", "v", "P"]
    for k, (f, t) in enumerate(trajs):
        pts = np.stack([t["x"], t["y"], t["z"]], axis=1)
        allpts.append(pts)
        seg = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = Line3DCollection(seg, cmap=cmap, norm=norm, linewidths=2)
        lc.set_array(0.5 * (t["mass"][:-1] + t["mass"][1:]))
        ax.add_collection3d(lc)
        name = os.path.basename(f)
        m = markers[k % len(markers)]
        ax.scatter(*pts[0], color="tab:green", marker=m, s=70, edgecolor="black", depthshade=False,
                   label=f"start ({name})" if len(trajs) > 1 else "start")
        ax.scatter(*pts[-1], color="tab:red", marker="X", s=60, depthshade=False,
                   label=f"end ({name})" if len(trajs) > 1 else "end")
        wp = t["waypoints"]
        key = tuple(map(tuple, wp))
        if key in wp_done:
            continue
        wp_done.add(key)
        allpts.append(wp)
        ax.scatter(wp[:, 0], wp[:, 1], wp[:, 2], color="tab:orange", marker="*", s=180, edgecolor="black",
                   depthshade=False, label=None if wp_labelled else "waypoints (numbered in order)")
        wp_labelled = True
        for i, p in enumerate(wp, start=1):
            ax.text(p[0], p[1], p[2], f"  {i}", fontsize=11, fontweight="bold", color="black")
    # Equal scale on all three axes so the path is not distorted.
    allp = np.concatenate(allpts)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    c = 0.5 * (allp.min(axis=0) + allp.max(axis=0))
    r = max(0.5 * float(np.max(allp.max(axis=0) - allp.min(axis=0))), 0.05) * 1.1
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    sm.set_array([])
    cb = fig.colorbar(sm, ax=ax, shrink=0.65, pad=0.1)
    cb.set_label("mass (kg)")
    n = len(trajs)
    ax.set_title(title or (f"3-D trajectory through {len(trajs[0][1]['waypoints'])} waypoints"
                           if n == 1 else f"{n} 3-D trajectories through their waypoints")
                 + "\n(line colour = vehicle mass)")
    ax.legend(loc="upper left", fontsize=8)
    save(fig, out)


def plot_surface(out, path, title=None):
    d = read_csv(path, ["x", "y", "reward"], "reward surface file")
    x, y, r = numbers(d, "x"), numbers(d, "y"), numbers(d, "reward")
    if len(x) < 4:
        raise PlotError(f"{path}: too few points for a surface")
    xs, ys = np.unique(x), np.unique(y)
    if len(xs) < 2 or len(ys) < 2:
        raise PlotError(f"{path}: points do not span a 2-D grid")
    z = np.full((len(ys), len(xs)), np.nan)
    z[np.searchsorted(ys, y), np.searchsorted(xs, x)] = r
    holes = int(np.isnan(z).sum())
    if holes:
        sys.stderr.write(f"{PROG}: warning: {path}: {holes} grid points missing (left blank)\n")
    fig, ax = plt.subplots(figsize=(8, 6.5))
    zz = np.ma.masked_invalid(z)
    cf = ax.contourf(xs, ys, zz, levels=30, cmap="viridis")
    ax.contour(xs, ys, zz, levels=10, colors="white", linewidths=0.5, alpha=0.6, linestyles="solid")
    cb = fig.colorbar(cf, ax=ax)
    cb.set_label("reward")
    ax.plot(0, 0, marker="*", color="red", ms=18, mec="black", ls="none", label="target (origin)")
    ax.set_aspect("equal")
    ax.set_xlabel("x relative to target (m)")
    ax.set_ylabel("y relative to target (m)")
    ax.set_title(title or f"Reward surface over x-y ({len(xs)}x{len(ys)} grid)")
    ax.legend(loc="upper right")
    fig.tight_layout()
    save(fig, out)


# ----------------------------------------------------------------------------- all

SPEC_HELP = """\
SPEC.json is a list of plots (or {"plots": [...]}); each is an object with "kind" and "out"
(a PNG path relative to OUTDIR) plus the arguments of that kind. Relative input paths are taken
relative to the directory of SPEC.json. Keys per kind:
  curves : "groups" ({"TD3": ["run1", "run2"], ...} or ["TD3=run1,run2", ...]),
           optional "metric" (return|success|error), "smooth" (episodes), "band" (minmax|std)
  kde    : "groups" (as for curves, of evaluation directories)
  hist   : "evals"  (list of evaluation directories), optional "bins"
  traj3d : "files"  (list of trajectory_<k>.csv)
  surface: "file"   (reward surface CSV)
Every kind also takes an optional "title". Example:
  [{"kind": "curves", "out": "curves.png", "groups": {"TD3": ["../runs/td3_s1"]}, "smooth": 50},
   {"kind": "surface", "out": "surface.png", "file": "surface.csv"}]
"""


def run_spec(spec_path, outdir):
    check_exists(spec_path, "spec file")
    try:
        with open(spec_path) as f:
            spec = json.load(f)
    except json.JSONDecodeError as e:
        raise PlotError(f"{spec_path}: invalid JSON: {e}")
    except OSError as e:
        raise PlotError(f"{spec_path}: cannot read: {e.strerror or e}")
    if isinstance(spec, dict) and "plots" in spec:
        spec = spec["plots"]
    if not isinstance(spec, list) or not spec:
        raise PlotError(f"{spec_path}: expected a non-empty list of plots")
    base = os.path.dirname(os.path.abspath(spec_path))

    def p(v):
        if not isinstance(v, str) or not v:
            raise PlotError(f"expected a path string, got {v!r}")
        return v if os.path.isabs(v) else os.path.join(base, v)

    def plist(v, key):
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not v:
            raise PlotError(f'"{key}" must be a non-empty list of paths')
        return [p(x) for x in v]

    def groups(v):
        if isinstance(v, dict):
            items = list(v.items())
        elif isinstance(v, list):
            items = []
            for g in v:
                try:
                    items.append(parse_group(g) if isinstance(g, str) else (None, None))
                except argparse.ArgumentTypeError as e:
                    raise PlotError(str(e))
                if items[-1][0] is None:
                    raise PlotError(f'"groups" entries must be "LABEL=PATH,..." strings, got {g!r}')
        else:
            raise PlotError('"groups" must be an object {label: [paths]} or a list of "LABEL=PATH,..."')
        if not items:
            raise PlotError('"groups" is empty')
        return [(str(k), plist(vals, f"groups.{k}")) for k, vals in items]

    def need(entry, key):
        if key not in entry:
            raise PlotError(f'missing key "{key}"')
        return entry[key]

    for n, entry in enumerate(spec, start=1):
        kind = entry.get("kind") if isinstance(entry, dict) else None
        try:
            if not isinstance(entry, dict):
                raise PlotError("entry is not an object")
            out = need(entry, "out")
            if not isinstance(out, str) or not out:
                raise PlotError('"out" must be a file name')
            out = out if os.path.isabs(out) else os.path.join(outdir, out)
            title = entry.get("title")
            if kind == "curves":
                metric = entry.get("metric", "return")
                if metric not in METRIC_LABEL:
                    raise PlotError(f'"metric" must be one of {", ".join(METRIC_LABEL)}, got {metric!r}')
                band = entry.get("band", "minmax")
                if band not in ("minmax", "std"):
                    raise PlotError(f'"band" must be minmax or std, got {band!r}')
                smooth = entry.get("smooth", 100)
                if not isinstance(smooth, int) or isinstance(smooth, bool):
                    raise PlotError(f'"smooth" must be an integer, got {smooth!r}')
                plot_curves(out, groups(need(entry, "groups")), metric, smooth, band, title)
            elif kind == "kde":
                plot_kde(out, groups(need(entry, "groups")), title)
            elif kind == "hist":
                plot_hist(out, plist(need(entry, "evals"), "evals"), entry.get("bins", "auto"), title)
            elif kind == "traj3d":
                plot_traj3d(out, plist(need(entry, "files"), "files"), title)
            elif kind == "surface":
                plot_surface(out, p(need(entry, "file")), title)
            else:
                raise PlotError(f"unknown kind {kind!r} (curves, kde, hist, traj3d, surface)")
        except PlotError as e:
            raise PlotError(f"{spec_path}: plot {n} ({kind or '?'}): {e}")


# ----------------------------------------------------------------------------- CLI


def bins_arg(v):
    if v.isdigit() and int(v) > 0:
        return int(v)
    if v in ("auto", "fd", "doane", "scott", "stone", "rice", "sturges", "sqrt"):
        return v
    raise argparse.ArgumentTypeError(f"expected a positive integer or a numpy bin rule, got {v!r}")


def main(argv=None):
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[1:]))
    sub = ap.add_subparsers(dest="cmd", metavar="COMMAND")
    sub.required = True

    def add(name, help_, desc=None):
        sp = sub.add_parser(name, help=help_, description=desc or help_,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
        sp.add_argument("-o", "--out", required=True, metavar="OUT.png", help="output PNG")
        sp.add_argument("--title", help="replace the default title")
        return sp

    c = add("curves", "learning curves (episodes.csv) vs environment steps, one line per group",
            "Learning curves from RUN/episodes.csv: a moving average over --smooth episodes vs environment\n"
            "steps; each group is the mean over its runs on a common step grid, with a band across runs.")
    c.add_argument("--group", action="append", type=parse_group, required=True, metavar="LABEL=RUN1,RUN2,...",
                   help="a labelled group of run directories (repeatable), e.g. TD3=runs/a,runs/b")
    c.add_argument("--metric", choices=list(METRIC_LABEL), default="return",
                   help="return (episode return), success (fraction ending in success) or error "
                        "(final_distance, m); default return")
    c.add_argument("--smooth", type=int, default=100, metavar="N", help="moving average over N episodes (100)")
    c.add_argument("--band", choices=["minmax", "std"], default="minmax",
                   help="band across the runs of a group: min..max (default) or ±1 std")

    k = add("kde", "kernel density of final errors (trials.csv) per group",
            "Gaussian KDE (scipy.stats.gaussian_kde) of trials.csv final_error, pooled over each group's\n"
            "evaluation directories, e.g. --group curriculum=EVAL1,EVAL2 --group none=EVAL3.")
    k.add_argument("--group", action="append", type=parse_group, required=True, metavar="LABEL=EVAL1,EVAL2,...",
                   help="a labelled group of evaluation directories (repeatable)")

    h = add("hist", "histogram of final distances with a gamma fit",
            "Histogram of trials.csv final_error pooled over the evaluation directories, with a gamma\n"
            "distribution fitted by maximum likelihood (scipy.stats.gamma.fit, floc=0).")
    h.add_argument("evals", nargs="+", metavar="EVAL", help="evaluation directories (or trials.csv files)")
    h.add_argument("--bins", type=bins_arg, default="auto", help="number of bins or a numpy rule (auto)")

    t = add("traj3d", "3-D trajectory through its waypoints, coloured by mass",
            "3-D trajectory from trajectory_<k>.csv: waypoints (distinct targets, in order) marked and\n"
            "numbered, start and end marked, the line coloured by mass (kg).")
    t.add_argument("files", nargs="+", metavar="TRAJ.csv", help="trajectory files from skyforge_eval")

    s = add("surface", "reward surface over x-y (skyforge_eval --reward-surface)",
            "Filled contours of a reward surface CSV (x,y,reward on a regular grid, target at the origin).")
    s.add_argument("file", metavar="SURFACE.csv")

    a = sub.add_parser("all", help="several plots from a JSON spec", description=SPEC_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--spec", required=True, metavar="SPEC.json")
    a.add_argument("-o", "--out", required=True, metavar="OUTDIR", help="directory for the PNGs")

    args = ap.parse_args(argv)
    try:
        if args.cmd == "curves":
            plot_curves(args.out, args.group, args.metric, args.smooth, args.band, args.title)
        elif args.cmd == "kde":
            plot_kde(args.out, args.group, args.title)
        elif args.cmd == "hist":
            plot_hist(args.out, args.evals, args.bins, args.title)
        elif args.cmd == "traj3d":
            plot_traj3d(args.out, args.files, args.title)
        elif args.cmd == "surface":
            plot_surface(args.out, args.file, args.title)
        elif args.cmd == "all":
            run_spec(args.spec, args.out)
    except PlotError as e:
        sys.stderr.write(f"{PROG}: error: {e}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
