#!/usr/bin/env python3
"""Compares two results folders (e.g. the committed results/ and a fresh
`ankle-mppi reproduce --out /tmp/r`) on what a seed decides.

- Every `*/trace.csv` (the scenarios' and the mapping report's), the PD gain search's
  `pd_tuning/trials.csv` and, under `hardware/`, every scenario's `trace.csv` and both gain
  searches' `trials.csv` must be the same bytes.
- Every sweep's `sweep.csv` and `summary.csv` must have the same header and the same cells in
  every column that is not measured: the measured compute-time columns (MEASURED below, and
  their `_mean` / `_std` in the summary), the grid hash (`grid`, a fingerprint of the code's
  description of the grid) and the row's checksum over its cells, the grid hash among them
  (`check`), may differ.

Prints one line per file and exits 1 if anything else differs, 2 on a missing file.

    python3 scripts/compare-results.py results /tmp/r
"""
import csv
import sys
from pathlib import Path

# The measured columns of a sweep row: src/study/sweep/rows.rs MEASURED_COLUMNS (a test checks
# that every name there is listed here).
MEASURED = [
    "compute_ms_mean",
    "compute_ms_median",
    "compute_ms_p99",
    "compute_ms_max",
    "ticks_over_1ms",
    "threads",
]
# Not a result: the hash of the grid's description, which changes when the code's
# representation of a grid does, and the row checksum, which covers it.
FINGERPRINT = ["grid", "check"]


def measured(column):
    base = column
    for suffix in ("_mean", "_std"):
        if column.endswith(suffix):
            base = column[: -len(suffix)]
    return column in FINGERPRINT or column in MEASURED or base in MEASURED


def compare_csv(a, b):
    """Same cells in every column that is not measured; a file may hold its measured columns
    itself (an older sweep's) or beside it in `*.timing.csv`."""
    ra, rb = list(csv.reader(open(a))), list(csv.reader(open(b)))
    if not ra or not rb:
        return "empty"
    keep_a = [i for i, h in enumerate(ra[0]) if not measured(h)]
    keep_b = [i for i, h in enumerate(rb[0]) if not measured(h)]
    header = [ra[0][i] for i in keep_a]
    if header != [rb[0][i] for i in keep_b]:
        return "header differs"
    if len(ra) != len(rb):
        return f"{len(ra) - 1} vs {len(rb) - 1} rows"
    bad = sorted(
        {
            h
            for x, y in zip(ra[1:], rb[1:])
            for h, u, v in zip(header, [x[i] for i in keep_a], [y[i] for i in keep_b])
            if u != v
        }
    )
    return f"columns differ: {', '.join(bad)}" if bad else None


def main():
    if len(sys.argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    a, b = Path(sys.argv[1]), Path(sys.argv[2])
    failures = 0
    traces = sorted(p.relative_to(a) for p in a.glob("*/trace.csv"))
    traces += [p.relative_to(a) for p in a.glob("pd_tuning/trials.csv")]
    traces += sorted(p.relative_to(a) for p in a.glob("hardware/*/trace.csv"))
    traces += sorted(p.relative_to(a) for p in a.glob("hardware/*/trials.csv"))
    sweeps = sorted(
        p.relative_to(a) for p in a.glob("sweep/*/*.csv") if not p.name.endswith(".timing.csv")
    )
    if not traces:
        print(f"no */trace.csv under {a}", file=sys.stderr)
        return 2
    for rel in traces + sweeps:
        other = b / rel
        if not other.is_file():
            print(f"MISSING {rel} in {b}")
            failures += 1
            continue
        if rel.parts[0] != "sweep":
            problem = None if (a / rel).read_bytes() == other.read_bytes() else "bytes differ"
        else:
            problem = compare_csv(a / rel, other)
        print(f"{'DIFFERS' if problem else 'same   '} {rel}{': ' + problem if problem else ''}")
        failures += problem is not None
    print(f"{len(traces) + len(sweeps) - failures} of {len(traces) + len(sweeps)} files agree")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
