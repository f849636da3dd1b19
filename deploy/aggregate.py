#!/usr/bin/env python3
"""Aggregates an experiment's evaluations (deploy/experiment.sh) into a Markdown table:
mean +- std over seeds (sample std, n-1) of the paper's metrics per arm, and the PID baseline
evaluated on the same trials.

  aggregate.py EXPDIR --arms ARM [ARM ...] [--runs RUNSDIR]
EXPDIR/<arm>_seed<S>/summary.json, EXPDIR/pid/summary.json and EXPDIR/pid_payload/summary.json
are read; with --runs, the training wall time and steps come from RUNSDIR/<arm>/seed<S>/metrics.csv.
A metric missing from a summary (an evaluation older than the metric) is shown as "-".
"""
import argparse
import csv
import glob
import json
import math
import os
import re
import sys

METRICS = [  # (key, header, format); returns are per arm (each arm has its own reward)
    ("success_rate", "success", "{:.2f}"),
    ("mean_error", "settled error (m)", "{:.4f}"),
    ("precision", "precision (m)", "{:.4f}"),
    ("crossing_error", "crossing error (m)", "{:.4f}"),
    ("crashes", "crashes", "{:.1f}"),
    ("waypoint_completion", "waypoints reached", "{:.2f}"),
    ("mean_waypoint_time_s", "s per waypoint", "{:.2f}"),
    ("peak_tilt_deg", "peak tilt (deg)", "{:.1f}"),
    ("peak_speed_mps", "peak speed (m/s)", "{:.2f}"),
    ("saturated_fraction", "saturated", "{:.2f}"),
    ("mean_return", "avg return", "{:.1f}"),
]
BASELINES = [("pid", "PID (nominal mass)"), ("pid_payload", "PID (payload-tuned)")]


def fail(msg):
    print(f"aggregate.py: {msg}", file=sys.stderr)
    sys.exit(2)


def mean_std(xs):
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return m, float("nan")
    return m, math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


def training_info(runs, arm, seed):
    path = os.path.join(runs, arm, f"seed{seed}", "metrics.csv")
    try:
        with open(path) as f:
            rows = list(csv.DictReader(f))
        return float(rows[-1]["env_steps"]), float(rows[-1]["wall_s"])
    except (OSError, KeyError, IndexError, ValueError):
        return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("expdir")
    ap.add_argument("--arms", nargs="+", required=True)
    ap.add_argument("--runs", default=None)
    a = ap.parse_args()
    header = ["arm", "seeds"] + [h for _, h, _ in METRICS] + ["train steps", "train wall (s)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    cond = None
    for arm in a.arms:
        files = sorted(glob.glob(os.path.join(a.expdir, f"{arm}_seed*", "summary.json")))
        if not files:
            fail(f"no evaluations of arm '{arm}' in {a.expdir}")
        seeds, rows = [], []
        for f in files:
            with open(f) as fh:
                s = json.load(fh)
            rows.append(s)
            seeds.append(re.search(r"_seed(\d+)", f).group(1))
            cond = cond or s
        cells = [arm, ",".join(seeds)]
        for key, _, fmt in METRICS:
            if any(key not in r for r in rows):
                cells.append("-")
                continue
            m, sd = mean_std([float(r[key]) for r in rows])
            cells.append(fmt.format(m) + ("" if math.isnan(sd) else " ± " + fmt.format(sd)))
        info = [training_info(a.runs, arm, s) for s in seeds] if a.runs else []
        info = [i for i in info if i]
        if info:
            cells.append("{:.0f}".format(sum(i[0] for i in info) / len(info)))
            cells.append("{:.0f}".format(sum(i[1] for i in info) / len(info)))
        else:
            cells += ["-", "-"]
        lines.append("| " + " | ".join(cells) + " |")
    for sub, label in BASELINES:
        pid = os.path.join(a.expdir, sub, "summary.json")
        if os.path.exists(pid):
            with open(pid) as fh:
                s = json.load(fh)
            cells = [fmt.format(float(s[k])) if k in s else "-" for k, _, fmt in METRICS]
            lines.append(f"| {label} | - | " + " | ".join(cells) + " | - | - |")
    if cond:
        print(f"Condition: {cond['mode']} waypoint ({cond['waypoints']}), noise {cond['noise']}, "
              f"variable mass {cond['variable_mass']}, wind {cond['wind']}; {cond['trials']} trials, trial seed {cond['seed']}.\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
