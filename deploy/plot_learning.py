#!/usr/bin/python3
"""Learning curve of a deploy/bench_learning.sh run: success and settled error vs wall time.

Reads CURVE (bench_learning.sh's curve.csv: seed,wall_s,cpu_s,env_steps,success_rate,
mean_error,peak_tilt_deg,crashes; one row per evaluated policy snapshot) and writes a PNG with
two panels, success rate and settled error (log scale), against wall time (or CPU time or env
steps with --x). Each seed's curve is interpolated linearly onto a common grid, only inside the
range that seed covers (no extrapolation, but for 2 % of the x range at either end, where
snapshots of different seeds differ by milliseconds); the line is the median over the seeds that cover a
grid point and the band their min..max. Each seed's own points are drawn faintly. Dashed
horizontal lines mark the targets.

  deploy/plot_learning.py runs/bench_learning/td3_small/curve.csv -o curve.png \\
      [--target-success 0.99] [--target-error 0.02] [--x wall|cpu|steps] [--title TEXT]
  deploy/plot_learning.py --self-check     # plots a synthetic curve.csv in a temp dir, checks the PNG

matplotlib and numpy from Debian (python3-matplotlib python3-numpy; deploy/install_deps.sh),
Agg backend. Bad input (missing file or column, unparsable number, no rows) gives a one-line
message on stderr and exit status 2.
"""

import argparse
import csv
import math
import os
import sys
import tempfile

COLUMNS = ["seed", "wall_s", "cpu_s", "env_steps", "success_rate", "mean_error", "peak_tilt_deg", "crashes"]
X_AXES = {"wall": ("wall_s", "wall time (s)"), "cpu": ("cpu_s", "CPU time, all run processes (s)"),
          "steps": ("env_steps", "environment steps")}
ERROR_FLOOR = 1e-4  # log axis: a settled error of 0 is drawn here


class InputError(Exception):
    pass


def read_curve(path):
    """{seed: [row dict with float values, sorted by wall_s]} from a curve.csv."""
    try:
        f = open(path, newline="")
    except OSError as e:
        raise InputError(f"cannot read {path}: {e.strerror}")
    with f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise InputError(f"{path}: missing column(s) {', '.join(missing)} (header: {reader.fieldnames})")
        seeds = {}
        for line, row in enumerate(reader, start=2):
            try:
                vals = {c: float(row[c]) for c in COLUMNS[1:]}
            except (TypeError, ValueError):
                raise InputError(f"{path}:{line}: not a number in {row}")
            seeds.setdefault(row["seed"], []).append(vals)
    if not seeds:
        raise InputError(f"{path}: no rows")
    for rows in seeds.values():
        rows.sort(key=lambda r: r["wall_s"])
    return seeds


def band(seeds, xcol, ycol, grid, np):
    """median, min, max over seeds of each seed's curve interpolated onto grid (NaN outside)."""
    stack = []
    for rows in seeds.values():
        pts = sorted((r[xcol], r[ycol]) for r in rows)
        xs = np.array([p[0] for p in pts])
        ys = np.array([p[1] for p in pts])
        y = np.interp(grid, xs, ys)  # holds the end values outside [xs[0], xs[-1]] ...
        tol = 0.02 * (grid[-1] - grid[0])  # ... only this far: snapshots of seeds differ by milliseconds
        y[(grid < xs[0] - tol) | (grid > xs[-1] + tol)] = np.nan
        stack.append(y)
    a = np.vstack(stack)
    covered = ~np.all(np.isnan(a), axis=0)
    med = np.full(grid.shape, np.nan)
    lo = np.full(grid.shape, np.nan)
    hi = np.full(grid.shape, np.nan)
    med[covered] = np.nanmedian(a[:, covered], axis=0)
    lo[covered] = np.nanmin(a[:, covered], axis=0)
    hi[covered] = np.nanmax(a[:, covered], axis=0)
    return med, lo, hi


def plot(curve, out, target_success, target_error, x="wall", title=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    seeds = read_curve(curve)
    xcol, xlabel = X_AXES[x]
    xmin = min(r[xcol] for rows in seeds.values() for r in rows)
    xmax = max(r[xcol] for rows in seeds.values() for r in rows)
    grid = np.linspace(min(0.0, xmin), xmax, 400) if xmax > xmin else np.array([xmin])

    fig, (ax_s, ax_e) = plt.subplots(2, 1, figsize=(8, 7), sharex=True, dpi=120)
    n = len(seeds)
    label = f"median of {n} seeds, band = min..max" if n > 1 else f"seed {next(iter(seeds))}"
    for ax, ycol, scale, target, ylabel in (
            (ax_s, "success_rate", 100.0, target_success, "success rate (%)"),
            (ax_e, "mean_error", 1.0, target_error, "settled error (m)")):
        for seed, rows in seeds.items():
            xs = [r[xcol] for r in rows]
            ys = [max(r[ycol] * scale, ERROR_FLOOR) if ycol == "mean_error" else r[ycol] * scale for r in rows]
            ax.plot(xs, ys, "o", ms=3, alpha=0.35, color="tab:gray")
        med, lo, hi = band(seeds, xcol, ycol, grid, np)
        if ycol == "mean_error":
            med, lo, hi = (np.maximum(v, ERROR_FLOOR) for v in (med, lo, hi))
        if n > 1:
            ax.fill_between(grid, lo * scale, hi * scale, color="tab:blue", alpha=0.2, linewidth=0)
        ax.plot(grid, med * scale, color="tab:blue", lw=2, label=label)
        ax.axhline(target * scale, color="tab:red", ls="--", lw=1.2,
                   label=f"target {target * scale:g}{' %' if ycol == 'success_rate' else ' m'}")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    ax_s.set_ylim(-3, 103)
    ax_e.set_xlim(left=min(0.0, xmin))
    ax_e.set_yscale("log")
    ax_e.set_xlabel(xlabel)
    ax_s.set_title(title or os.path.basename(os.path.dirname(os.path.abspath(curve))) or curve)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.savefig(out)
    plt.close(fig)


def self_check():
    """Synthetic curve.csv (3 seeds of different lengths, one reaching 0 error) -> PNG, checked."""
    with tempfile.TemporaryDirectory(prefix="plot_learning_") as d:
        curve = os.path.join(d, "curve.csv")
        with open(curve, "w") as f:
            f.write(",".join(COLUMNS) + "\n")
            for seed, n, rate in ((1, 10, 0.30), (2, 8, 0.20), (3, 12, 0.45)):
                for k in range(1, n + 1):
                    t = 2.0 * k + 0.1 * seed
                    succ = 1.0 - math.exp(-rate * k) if k > 2 else 0.0
                    err = 0.0 if (seed == 3 and k == n) else 0.5 * math.exp(-rate * k)
                    f.write(f"{seed},{t:.3f},{1.9 * t:.3f},{int(7000 * t)},{succ:.3f},{err:.5f},{30 - k},0\n")
        outs = []
        for x in X_AXES:
            out = os.path.join(d, f"curve_{x}.png")
            plot(curve, out, 0.99, 0.02, x=x)
            with open(out, "rb") as g:
                head = g.read(8)
            if head != b"\x89PNG\r\n\x1a\n" or os.path.getsize(out) < 10000:
                print(f"plot_learning.py self-check: FAIL: {out} is not a plausible PNG", file=sys.stderr)
                return 1
            outs.append(os.path.getsize(out))
        # A bad file must be refused with a clear message.
        bad = os.path.join(d, "bad.csv")
        with open(bad, "w") as f:
            f.write("seed,wall_s\n1,2\n")
        try:
            read_curve(bad)
            print("plot_learning.py self-check: FAIL: a curve without columns was accepted", file=sys.stderr)
            return 1
        except InputError:
            pass
    print(f"plot_learning.py self-check: OK (3 synthetic seeds, x = wall/cpu/steps, PNGs of {outs} bytes; "
          "bad input refused)")
    return 0


def main(argv):
    p = argparse.ArgumentParser(prog="plot_learning.py", description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("curve", nargs="?", help="curve.csv written by deploy/bench_learning.sh")
    p.add_argument("-o", "--out", help="output PNG (default: curve.png beside CURVE)")
    p.add_argument("--target-success", type=float, default=0.99, help="success target, 0..1 (default 0.99)")
    p.add_argument("--target-error", type=float, default=0.02, help="settled error target, m (default 0.02)")
    p.add_argument("--x", choices=sorted(X_AXES), default="wall", help="x axis (default wall)")
    p.add_argument("--title", help="title of the figure (default: the folder of CURVE)")
    p.add_argument("--self-check", action="store_true", help="plot a synthetic curve.csv in a temp dir and check it")
    a = p.parse_args(argv)
    if a.self_check:
        return self_check()
    if not a.curve:
        p.error("give CURVE (a curve.csv) or --self-check")
    if not 0 <= a.target_success <= 1:
        p.error(f"--target-success must be in 0..1, got {a.target_success}")
    if not a.target_error > 0:
        p.error(f"--target-error must be > 0, got {a.target_error}")
    out = a.out or os.path.join(os.path.dirname(a.curve) or ".", "curve.png")
    try:
        plot(a.curve, out, a.target_success, a.target_error, x=a.x, title=a.title)
    except InputError as e:
        print(f"plot_learning.py: {e}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
