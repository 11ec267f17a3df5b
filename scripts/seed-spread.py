#!/usr/bin/env python3
"""Whether a change that moves every random draw leaves MPPI's closed-loop metrics inside the
seed spread.

Usage: scripts/seed-spread.py BEFORE/sweep.csv AFTER/sweep.csv [--controller mppi] [--z 3]

Both files are `ankle-mppi sweep ... --seeds 1,...,K` results over the same scenarios, one
made before the change and one after. Per scenario and metric it prints the mean and standard
deviation over the seeds before and after, Welch's z = (mean_after - mean_before) /
sqrt(sd_b^2 / n_b + sd_a^2 / n_a), and whether |z| <= Z (default 3): the change moved the
metric by less than the seeds themselves do. A metric equal for every seed on both sides
(e.g. 0 violation) must be equal after. Exits 1 if any metric is outside.
"""

import argparse
import csv
import math
import statistics
import sys
from collections import defaultdict

METRICS = [
    ("settling_time_s", 1e3, "settling [ms]"),
    ("overshoot_rad", 1e3, "overshoot [mrad]"),
    ("steady_state_error_rad", 1e3, "steady-state error [mrad]"),
    ("rmse_rad", 1e3, "RMSE [mrad]"),
    ("max_violation_rad", 1e3, "max violation [mrad]"),
    ("time_beyond_limit_s", 1e3, "time beyond limit [ms]"),
    ("vibration_rad", 1e3, "vibration [mrad]"),
]


def load(path, controller):
    runs = defaultdict(lambda: defaultdict(list))
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["controller"] != controller or row.get("status", "ok") != "ok":
                continue
            for key, _, _ in METRICS:
                value = row.get(key, "")
                if value not in ("", "nan", "NaN"):
                    runs[row["scenario"]][key].append(float(value))
    return runs


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--controller", default="mppi")
    parser.add_argument("--z", type=float, default=3.0)
    args = parser.parse_args(argv)
    z_max = args.z
    before, after = load(args.before, args.controller), load(args.after, args.controller)
    outside = 0
    print(f"| scenario | metric | before (mean +- sd, n) | after (mean +- sd, n) | z | within |")
    print("|---|---|---|---|---|---|")
    for scenario in sorted(set(before) & set(after)):
        for key, scale, label in METRICS:
            b, a = before[scenario].get(key, []), after[scenario].get(key, [])
            if len(b) < 2 or len(a) < 2:
                continue
            mb, ma = statistics.fmean(b), statistics.fmean(a)
            sb, sa = statistics.stdev(b), statistics.stdev(a)
            se = math.sqrt(sb * sb / len(b) + sa * sa / len(a))
            if se == 0.0:
                z = 0.0 if ma == mb else math.inf
            else:
                z = (ma - mb) / se
            ok = abs(z) <= z_max
            outside += not ok
            print(
                f"| {scenario} | {label} | {mb * scale:.4g} +- {sb * scale:.2g} ({len(b)}) "
                f"| {ma * scale:.4g} +- {sa * scale:.2g} ({len(a)}) | {z:+.2f} | "
                f"{'yes' if ok else '**no**'} |"
            )
    print(f"\n{outside} metric(s) outside |z| <= {z_max:g}")
    return 1 if outside else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
