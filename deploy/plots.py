#!/usr/bin/python3
"""Skyforge plots: learning curves, error distributions, flight envelope, 3-D trajectories, reward surfaces.

Reads the files the C++ tools write and renders PNGs (matplotlib, Agg backend, dpi 120):

  curves   episode return / success / final error vs environment steps, one line per group
           (mean over its runs, band = min..max or +-1 std across runs)      RUN/episodes.csv
  kde      kernel density of final positional errors per group              EVAL/trials.csv
  hist     histogram of final distances with a fitted gamma distribution    EVAL/trials.csv
  peaks    per-trial peak tilt, peak speed and actuator saturation, a box   EVAL/trials.csv
           plot per group over the trials (optional envelope lines)
  traj3d   3-D trajectories through their waypoints, coloured by mass, or   EVAL/trajectory_<k>.csv
           one colour per labelled trajectory (--label, e.g. TD3 vs PID)
  surface  reward surface over x-y around the target                        skyforge_eval --reward-surface
  sweep    robustness sweep: success and settled error along each plant or   EVAL/sweep.csv
           condition axis, one line per controller, the trained range shaded (skyforge_eval --sweep)
  all      several of the above from a JSON spec (see `plots.py all --help`)

Columns are found by header name; extra columns are ignored. Bad input (missing file or column,
unparsable number) gives a one-line message on stderr and exit status 2. The packages come from
deploy/install_deps.sh (python3-matplotlib python3-numpy python3-scipy).

Examples:
  deploy/plots.py curves -o out/curves.png --group TD3=runs/td3_s1,runs/td3_s2 --group DDPG=runs/ddpg_s1
  deploy/plots.py kde -o out/kde.png --group curriculum=out/eval_c --group none=out/eval_n
  deploy/plots.py hist -o out/hist.png out/eval_c
  deploy/plots.py peaks -o out/peaks.png --group TD3=out/eval_c --group PID=out/eval_pid \
      --limit peak_tilt_deg=35 --limit peak_speed_mps=2
  deploy/plots.py traj3d -o out/traj.png out/eval_c/trajectory_0.csv
  deploy/plots.py traj3d -o out/vs.png out/eval_c/trajectory_0.csv out/eval_pid/trajectory_0.csv \
      --label TD3 --label PID
  deploy/plots.py surface -o out/surface.png out/surface.csv
  deploy/plots.py sweep -o out/sweep.png out/sweep_s1 out/sweep_s2 --label seed1 --label seed2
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
    cols, file = eval_columns(path, ["final_error"])
    e = cols["final_error"]
    e = e[np.isfinite(e)]
    if len(e) == 0:
        raise PlotError(f"{file}: no finite final_error values")
    return e


def eval_columns(path, columns):
    """{column: float array} of one evaluation directory (or its trials.csv), and the file's path."""
    check_exists(path, "evaluation directory")
    d = read_csv(resolve(path, "trials.csv"), columns, "trials file")
    return {c: numbers(d, c) for c in columns}, d["__path__"]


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


# trials.csv column -> (axis label, panel title, format of a value with its unit)
PEAK_METRICS = {
    "peak_tilt_deg": ("peak tilt over the trial (deg)", "Peak tilt", "{:g}°"),
    "peak_speed_mps": ("peak speed over the trial (m/s)", "Peak speed", "{:g} m/s"),
    "saturated_fraction": ("fraction of control steps with a saturated action", "Actuator saturation", "{:g}"),
}


def peak_options(metrics, limits):
    """Checks the panels (trials.csv columns) and the envelope limits {column: value}."""
    if metrics is None:
        metrics = list(PEAK_METRICS)
    if isinstance(metrics, str):
        metrics = [metrics]
    if not isinstance(metrics, list) or not metrics:
        raise PlotError(f'"metrics" must be a non-empty list of {", ".join(PEAK_METRICS)}, got {metrics!r}')
    for m in metrics:
        if m not in PEAK_METRICS:
            raise PlotError(f"unknown peaks metric {m!r} (one of {', '.join(PEAK_METRICS)})")
    if len(set(metrics)) != len(metrics):
        raise PlotError(f"peaks metrics repeated: {', '.join(metrics)}")
    limits = {} if limits is None else limits
    if not isinstance(limits, dict):
        raise PlotError(f'"limits" must be an object {{column: value}}, got {limits!r}')
    for m, v in limits.items():
        if m not in PEAK_METRICS:
            raise PlotError(f"limit for unknown metric {m!r} (one of {', '.join(PEAK_METRICS)})")
        if m not in metrics:
            raise PlotError(f"limit for {m}, which is not one of the panels ({', '.join(metrics)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise PlotError(f"limit for {m} must be a finite number, got {v!r}")
    return metrics, {m: float(v) for m, v in limits.items()}


def plot_peaks(out, groups, metrics=None, limits=None, title=None):
    metrics, limits = peak_options(metrics, limits)
    pooled = []  # (label, {metric: finite values}, number of evals)
    for label, evals in groups:
        cols = {m: [] for m in metrics}
        paths = []
        for path in evals:
            c, f = eval_columns(path, metrics)
            paths.append(f)
            for m in metrics:
                cols[m].append(c[m])
        vals = {}
        for m in metrics:
            v = np.concatenate(cols[m])
            v = v[np.isfinite(v)]
            if len(v) == 0:
                raise PlotError(f"group {label}: no finite {m} values in {', '.join(paths)}")
            vals[m] = v
        pooled.append((label, vals, len(evals)))
    prop = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    pos = np.arange(1, len(pooled) + 1)
    fig, axes = plt.subplots(1, len(metrics), figsize=(1.2 + (2.2 + 1.1 * len(pooled)) * len(metrics), 5.8),
                             squeeze=False)
    for ax, m in zip(axes[0], metrics):
        ylabel, name, fmt = PEAK_METRICS[m]
        data = [vals[m] for _, vals, _ in pooled]
        bp = ax.boxplot(data, positions=pos, widths=0.55, showfliers=False, patch_artist=True,
                        medianprops={"color": "black", "lw": 1.8}, zorder=2)
        for g, box in enumerate(bp["boxes"]):
            box.set_facecolor(prop[g % len(prop)])
            box.set_alpha(0.35)
        # Every trial as a light jittered strip; a fixed seed per group keeps the PNG deterministic and
        # puts each trial at the same x in every panel.
        for g, v in enumerate(data):
            jitter = np.random.default_rng(1000 + g).uniform(-0.17, 0.17, len(v))
            ax.scatter(pos[g] + jitter, v, s=9, color=prop[g % len(prop)], alpha=0.45, lw=0, zorder=3)
        ticks = []
        for (label, vals, k), v in zip(pooled, data):
            t = f"{label}\nn={len(v)}" + (f" ({k} evals)" if k > 1 else "")
            if m in limits:
                t += f"\n{100 * np.mean(v > limits[m]):.0f}% above"
            ticks.append(t)
        ax.set_xticks(pos)
        ax.set_xticklabels(ticks)
        ax.set_xlim(0.4, len(pooled) + 0.6)
        top = max(float(np.max(v)) for v in data)
        if m in limits:
            lim = limits[m]
            ax.axhline(lim, color="#c44e52", ls="--", lw=1.6, zorder=4, label=f"envelope: {fmt.format(lim)}")
            top = max(top, lim)
            ax.legend(loc="lower right", fontsize=8)
        top = top * 1.08 if top > 0 else 1.0
        ax.set_ylim(-0.03 * top, top)
        ax.set_ylabel(ylabel)
        ax.set_title(name)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(title or "Per-trial flight envelope: " + ", ".join(PEAK_METRICS[m][1].lower() for m in metrics)
                 + "\n(box: quartiles and median, whiskers 1.5 IQR; dots: trials)")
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


TRAJ_COLOURS = ["tab:blue", "tab:red", "tab:purple", "tab:green", "tab:brown", "tab:pink", "tab:cyan",
                "tab:olive", "tab:gray"]  # no orange: that is the waypoints' colour
TRAJ_STYLES = ["solid", "dashed", "dotted", "dashdot"]


def traj_options(files, labels, color_by):
    """Checks the labels (one per file, distinct) and the colouring (mass or trajectory)."""
    if labels is not None:
        if isinstance(labels, str):
            labels = [labels]
        if not isinstance(labels, list) or not all(isinstance(x, str) and x.strip() for x in labels):
            raise PlotError(f'"labels" must be a list of non-empty strings, got {labels!r}')
        labels = [x.strip() for x in labels]
        if len(labels) != len(files):
            raise PlotError(f"{len(labels)} label(s) for {len(files)} trajectory file(s); give one label per file")
        if len(set(labels)) != len(labels):
            raise PlotError(f"labels must be distinct, got {', '.join(labels)}")
    if color_by is None:
        color_by = "trajectory" if labels else "mass"
    if color_by not in ("mass", "trajectory"):
        raise PlotError(f'"color_by" must be mass or trajectory, got {color_by!r}')
    return labels, color_by


def plot_traj3d(out, files, title=None, labels=None, color_by=None):
    """Trajectories in one 3-D plot. Without labels each line is coloured by mass (legend: start/end per file);
    with labels (one per file) each trajectory gets its own colour and legend entry, unless color_by="mass",
    which keeps the mass colouring and tells the trajectories apart by line style."""
    labels, color_by = traj_options(files, labels, color_by)
    trajs = [(f, read_trajectory(f)) for f in files]
    by_mass = color_by == "mass"
    names = labels or [os.path.basename(f) for f, _ in trajs]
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
    first = []  # legend entries before the labelled artists: one per trajectory
    for k, (f, t) in enumerate(trajs):
        pts = np.stack([t["x"], t["y"], t["z"]], axis=1)
        allpts.append(pts)
        name = names[k]
        if by_mass:
            seg = np.stack([pts[:-1], pts[1:]], axis=1)
            if labels:
                style = TRAJ_STYLES[k % len(TRAJ_STYLES)]
                lc = Line3DCollection(seg, cmap=cmap, norm=norm, linewidths=2, linestyles=style)
                first.append(plt.Line2D([], [], color="dimgray", lw=2, ls=style, label=name))
            else:
                lc = Line3DCollection(seg, cmap=cmap, norm=norm, linewidths=2)
            lc.set_array(0.5 * (t["mass"][:-1] + t["mass"][1:]))
            ax.add_collection3d(lc)
            m = markers[k % len(markers)]
            ax.scatter(*pts[0], color="tab:green", marker=m, s=70, edgecolor="black", depthshade=False,
                       label=f"start ({name})" if len(trajs) > 1 or labels else "start")
            ax.scatter(*pts[-1], color="tab:red", marker="X", s=60, depthshade=False,
                       label=f"end ({name})" if len(trajs) > 1 or labels else "end")
        else:
            colour = TRAJ_COLOURS[k % len(TRAJ_COLOURS)]
            first += ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=colour, lw=2, label=name)
            ax.scatter(*pts[0], color=colour, marker="o", s=70, edgecolor="black", depthshade=False)
            ax.scatter(*pts[-1], color=colour, marker="X", s=80, edgecolor="black", depthshade=False)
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
    if not by_mass:
        first += [plt.Line2D([], [], marker="o", ls="none", mfc="white", mec="black", ms=8, label="start"),
                  plt.Line2D([], [], marker="X", ls="none", mfc="white", mec="black", ms=8, label="end")]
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
    if by_mass:
        sm = cm.ScalarMappable(norm=norm, cmap=cmap)
        sm.set_array([])
        cb = fig.colorbar(sm, ax=ax, shrink=0.65, pad=0.1)
        cb.set_label("mass (kg)")
    n = len(trajs)
    nwp = len(trajs[0][1]["waypoints"])
    if labels:
        through = f"{nwp} waypoint{'s' if nwp != 1 else ''}" if len(wp_done) == 1 else "their waypoints"
        default = f"{' vs '.join(labels)}: 3-D trajector{'y' if n == 1 else 'ies'} through {through}"
    else:
        default = (f"3-D trajectory through {nwp} waypoints"
                   if n == 1 else f"{n} 3-D trajectories through their waypoints")
    suffix = ("\n(line colour = vehicle mass" + (", line style = trajectory)" if labels else ")")
              if by_mass else "")
    ax.set_title(title or default + suffix)  # a given title is used as is
    handles, texts = ax.get_legend_handles_labels()
    rest = [(h, x) for h, x in zip(handles, texts) if h not in first]
    handles = first + [h for h, _ in rest]
    texts = [h.get_label() for h in first] + [x for _, x in rest]
    ax.legend(handles, texts, loc="upper left", fontsize=8)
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


SWEEP_COLUMNS = ["axis", "value", "unit", "nominal", "controller", "success_rate", "mean_error"]


def read_sweep(path):
    """Rows of one sweep.csv (or a directory holding it) as dicts with numbers parsed."""
    check_exists(path, "sweep directory or file")
    d = read_csv(resolve(path, "sweep.csv"), SWEEP_COLUMNS, "sweep file")
    value, nominal = numbers(d, "value"), numbers(d, "nominal")
    success, error = numbers(d, "success_rate"), numbers(d, "mean_error")
    rows = [dict(axis=d["axis"][k], unit=d["unit"][k], controller=d["controller"][k], value=value[k],
                 nominal=nominal[k] > 0.5, success=success[k], error=error[k]) for k in range(len(value))]
    if not rows:
        raise PlotError(f"{d['__path__']}: no rows")
    return rows


def plot_sweep(out, files, labels=None, title=None):
    """Per axis two panels: success rate (%) and settled error (mm) against the axis value, a line
    per controller (and per file when several are given), the points inside the trained ranges on
    a shaded band."""
    if labels and len(labels) != len(files):
        raise PlotError(f"{len(labels)} --label for {len(files)} files: give one per file or none")
    rows = []
    for n, f in enumerate(files):
        tag = labels[n] if labels else (os.path.basename(os.path.dirname(os.path.abspath(resolve(f, "sweep.csv"))))
                                        if len(files) > 1 else "")
        for r in read_sweep(f):
            r["series"] = f"{r['controller']} ({tag})" if tag else r["controller"]
            rows.append(r)
    axes = list(dict.fromkeys(r["axis"] for r in rows))
    series = list(dict.fromkeys(r["series"] for r in rows))
    ncol = min(4, len(axes))
    nblock = (len(axes) + ncol - 1) // ncol
    fig, grid = plt.subplots(2 * nblock, ncol, figsize=(3.6 * ncol, 5.2 * nblock), squeeze=False)
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, axis in enumerate(axes):
        top, bottom = grid[2 * (i // ncol)][i % ncol], grid[2 * (i // ncol) + 1][i % ncol]
        mine = [r for r in rows if r["axis"] == axis]
        inside = [r["value"] for r in mine if r["nominal"]]
        for ax in (top, bottom):
            if inside:
                lo, hi = min(inside), max(inside)
                ax.axvspan(lo, hi if hi > lo else lo + 1e-9, color="0.9", zorder=0)
            ax.grid(alpha=0.3)
        for k, name in enumerate(series):
            pts = sorted((r["value"], r["success"], r["error"]) for r in mine if r["series"] == name)
            if not pts:
                continue
            x, ok, err = (np.array(v) for v in zip(*pts))
            style = dict(color=palette[k % len(palette)], marker="o", ms=3, lw=1.2, label=name)
            top.plot(x, 100.0 * ok, **style)
            bottom.plot(x, 1000.0 * err, **style)
        unit = mine[0]["unit"]
        top.set_title(axis, fontsize=10)
        top.set_ylim(-3, 103)
        bottom.set_xlabel(f"{axis} ({unit})" if unit else axis, fontsize=8)
        if i % ncol == 0:
            top.set_ylabel("success (%)")
            bottom.set_ylabel("settled error (mm)")
        bottom.set_ylim(bottom=0)
    for j in range(len(axes), nblock * ncol):
        grid[2 * (j // ncol)][j % ncol].axis("off")
        grid[2 * (j // ncol) + 1][j % ncol].axis("off")
    handles, names = grid[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=min(4, len(names)), fontsize=8, frameon=False)
    fig.suptitle(title or "Robustness sweep (shaded: inside the trained ranges)")
    fig.tight_layout(rect=(0, 0.03 + 0.02 * ((len(names) - 1) // 4), 1, 0.97))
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
  peaks  : "groups" (as for kde: evaluation directories or trials.csv files, trials pooled per group),
           optional "metrics" (panels, trials.csv columns; default all of peak_tilt_deg,
           peak_speed_mps, saturated_fraction) and "limits" ({"peak_tilt_deg": 35,
           "peak_speed_mps": 2}: dashed envelope lines, with the share of trials above per group)
  traj3d : "files"  (list of trajectory_<k>.csv), optional "labels" (one per file, e.g. ["TD3", "PID"]:
           one colour and legend entry per trajectory) and "color_by" (mass|trajectory; default
           trajectory with labels, else mass)
  surface: "file"   (reward surface CSV)
  sweep  : "files"  (list of sweep directories or sweep.csv files), optional "labels" (one per file)
Every kind also takes an optional "title". Example:
  [{"kind": "curves", "out": "curves.png", "groups": {"TD3": ["../runs/td3_s1"]}, "smooth": 50},
   {"kind": "peaks", "out": "peaks.png", "groups": {"TD3": ["eval_td3"], "PID": ["eval_pid"]},
    "limits": {"peak_tilt_deg": 35, "peak_speed_mps": 2}},
   {"kind": "traj3d", "out": "vs.png", "files": ["eval_td3/trajectory_0.csv", "eval_pid/trajectory_0.csv"],
    "labels": ["TD3", "PID"]},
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
            elif kind == "peaks":
                plot_peaks(out, groups(need(entry, "groups")), entry.get("metrics"), entry.get("limits"), title)
            elif kind == "traj3d":
                plot_traj3d(out, plist(need(entry, "files"), "files"), title, entry.get("labels"),
                            entry.get("color_by"))
            elif kind == "surface":
                plot_surface(out, p(need(entry, "file")), title)
            elif kind == "sweep":
                plot_sweep(out, plist(need(entry, "files"), "files"), entry.get("labels"), title)
            else:
                raise PlotError(f"unknown kind {kind!r} (curves, kde, hist, peaks, traj3d, surface, sweep)")
        except PlotError as e:
            raise PlotError(f"{spec_path}: plot {n} ({kind or '?'}): {e}")


# ----------------------------------------------------------------------------- CLI


def bins_arg(v):
    if v.isdigit() and int(v) > 0:
        return int(v)
    if v in ("auto", "fd", "doane", "scott", "stone", "rice", "sturges", "sqrt"):
        return v
    raise argparse.ArgumentTypeError(f"expected a positive integer or a numpy bin rule, got {v!r}")


def limit_arg(v):
    """COLUMN=VALUE -> (column, value)."""
    name, sep, value = v.partition("=")
    try:
        x = float(value)
    except ValueError:
        x = None
    if not sep or name.strip() not in PEAK_METRICS or x is None or not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected COLUMN=VALUE with COLUMN one of {', '.join(PEAK_METRICS)} "
                                         f"and a finite number, got {v!r}")
    return name.strip(), x


def metrics_arg(v):
    items = [m.strip() for m in v.split(",") if m.strip()]
    bad = [m for m in items if m not in PEAK_METRICS]
    if not items or bad:
        raise argparse.ArgumentTypeError(f"expected a comma list of {', '.join(PEAK_METRICS)}, got {v!r}")
    return items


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

    pk = add("peaks", "per-trial peak tilt, peak speed and saturation (trials.csv), a box plot per group",
             "Side-by-side panels of trials.csv peak_tilt_deg, peak_speed_mps and saturated_fraction: per group\n"
             "a box plot over the trials of its evaluation directories, every trial as a jittered dot, and\n"
             "optional dashed envelope lines (--limit), e.g. --group TD3=EVAL1,EVAL2 --group PID=EVAL3\n"
             "--limit peak_tilt_deg=35 --limit peak_speed_mps=2.")
    pk.add_argument("--group", action="append", type=parse_group, required=True, metavar="LABEL=EVAL1,EVAL2,...",
                    help="a labelled group of evaluation directories or trials.csv files (repeatable)")
    pk.add_argument("--metrics", type=metrics_arg, metavar="COL,COL,...",
                    help=f"panels, in order (default {','.join(PEAK_METRICS)})")
    pk.add_argument("--limit", action="append", type=limit_arg, default=[], metavar="COLUMN=VALUE",
                    help="envelope line for a panel (repeatable), e.g. peak_tilt_deg=35")

    t = add("traj3d", "3-D trajectories through their waypoints, coloured by mass or per --label",
            "3-D trajectories from trajectory_<k>.csv in one plot: waypoints (distinct targets, in order)\n"
            "marked and numbered, start and end marked. Without --label the lines are coloured by mass (kg);\n"
            "with one --label per file (e.g. --label TD3 --label PID) each trajectory gets its own colour and\n"
            "legend entry (--color-by mass keeps the mass colouring and varies the line style instead).")
    t.add_argument("files", nargs="+", metavar="TRAJ.csv", help="trajectory files from skyforge_eval")
    t.add_argument("--label", action="append", metavar="LABEL",
                   help="legend label of the next file (repeatable, one per file, in order)")
    t.add_argument("--color-by", choices=["mass", "trajectory"],
                   help="line colour: mass or trajectory (default trajectory with --label, else mass)")

    s = add("surface", "reward surface over x-y (skyforge_eval --reward-surface)",
            "Filled contours of a reward surface CSV (x,y,reward on a regular grid, target at the origin).")
    s.add_argument("file", metavar="SURFACE.csv")

    w = add("sweep", "robustness sweep (sweep.csv): success and settled error along each axis",
            "Per axis of a robustness sweep (skyforge_eval --sweep) the success rate and the settled error\n"
            "against the axis value, a line per controller; the values inside the trained ranges shaded.\n"
            "Several sweeps (e.g. one per training seed) are drawn together, named by --label or their directory.")
    w.add_argument("files", nargs="+", metavar="SWEEP", help="sweep directories or sweep.csv files")
    w.add_argument("--label", action="append", metavar="LABEL", help="the lines of the SWEEPs in order: the i-th --label names the i-th SWEEP (repeatable, after the SWEEPs)")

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
        elif args.cmd == "peaks":
            limits = {}
            for name, value in args.limit:
                if name in limits:
                    raise PlotError(f"--limit {name} given twice")
                limits[name] = value
            plot_peaks(args.out, args.group, args.metrics, limits, args.title)
        elif args.cmd == "traj3d":
            plot_traj3d(args.out, args.files, args.title, args.label, args.color_by)
        elif args.cmd == "surface":
            plot_surface(args.out, args.file, args.title)
        elif args.cmd == "sweep":
            plot_sweep(args.out, args.files, args.label, args.title)
        elif args.cmd == "all":
            run_spec(args.spec, args.out)
    except PlotError as e:
        sys.stderr.write(f"{PROG}: error: {e}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
