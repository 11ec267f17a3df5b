"""``ankle_mppi.sweep``: a grid of settings, as ``ankle-mppi sweep`` runs it, as data."""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence, Union

from . import _core


@dataclass
class SweepResult:
    """What :func:`sweep` returns.

    Attributes:
        csv: the result file, ``sweep.csv`` (one row per run).
        files: the other files written (``summary.csv``, the figures, the provenance).
        rows: ``sweep.csv`` as a list of dicts, its cells as written (strings).
        best: the best settings per scenario, as the CLI prints them.
        grid_points, ran, skipped, threads, seconds: what the run did.
    """

    csv: Path
    files: list[Path]
    rows: list[dict[str, str]]
    best: str
    grid_points: int
    ran: int
    skipped: int
    threads: int
    seconds: float

    def frame(self):
        """``sweep.csv`` as a pandas DataFrame. Needs pandas."""
        import pandas as pd

        return pd.read_csv(self.csv)


def sweep(
    file: Optional[Union[str, os.PathLike]] = None,
    *,
    scenario: Optional[Union[str, Sequence[str]]] = None,
    controller: Optional[str] = None,
    seeds: Optional[Sequence[int]] = None,
    shorten: bool = False,
    metrics: Optional[Sequence[str]] = None,
    name: Optional[str] = None,
    jobs: int = 0,
    fresh: bool = False,
    yes: bool = False,
    out: Optional[Union[str, os.PathLike]] = None,
    **axes: Any,
) -> SweepResult:
    """Runs a sweep as ``ankle-mppi sweep`` does: the sweep file ``file`` (a path or a
    committed sweep's name) and/or the flags' overrides, on ``jobs`` threads (0: every core);
    writes its folder (default ``runs/sweep/<name>/``) and returns the rows.

    ``axes`` are the grid by setting path, a list of values each (``--set``):
    ``**{"mppi.temperature": [0.1, 1.0], "mppi.rollouts": [50, 200]}``. The other arguments
    are the CLI's flags of the same names (``scenario`` is ``--scenario``).

    Raises:
        ValueError: bad input, with the message the CLI prints.
    """
    if isinstance(scenario, (str, os.PathLike)):
        scenario = [os.fspath(scenario)]
    raw = _core.sweep(
        None if file is None else Path(file),
        list(axes.items()),
        scenarios=None if scenario is None else [os.fspath(s) for s in scenario],
        controller=controller,
        seeds=None if seeds is None else list(seeds),
        shorten=shorten,
        metrics=None if metrics is None else list(metrics),
        name=name,
        jobs=jobs,
        fresh=fresh,
        yes=yes,
        out=None if out is None else Path(out),
    )
    path = Path(raw["csv"])
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return SweepResult(
        csv=path,
        files=[Path(p) for p in raw["files"]],
        rows=rows,
        best=raw["best"],
        grid_points=raw["grid_points"],
        ran=raw["ran"],
        skipped=raw["skipped"],
        threads=raw["threads"],
        seconds=raw["seconds"],
    )
