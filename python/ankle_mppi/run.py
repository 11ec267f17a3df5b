"""``ankle_mppi.run``: a scenario's run, as ``ankle-mppi run`` does it, as data."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping as MappingType, Optional, Union

import numpy as np

from . import _core

# The joints and motors of the trace's pair columns, as trace.csv names them.
_JOINTS = ("pitch", "roll")
_MOTORS = ("left", "right")


@dataclass
class RunResult:
    """What :func:`run` returns.

    Attributes:
        scenario: the scenario's name.
        dir: the folder the files went to (``<out>/<scenario>/``).
        files: the files written there.
        metrics: ``metrics.json`` as a dict (per controller under ``"controllers"``).
        timing: ``timing.json`` as a dict (the measured numbers: compute times).
        table: the metrics table the CLI prints.
        t: time of each tick, s, shape ``(n,)``.
        q_desired: the joint reference (pitch, roll), rad, ``(n, 2)``.
        q_dot_desired: its rate, rad/s, ``(n, 2)``.
        traces: per controller name, its signals as arrays: ``q_true``, ``q_dot_true``,
            ``q_estimate``, ``psi`` (what the controller saw), ``psi_true``, ``psi_dot``,
            ``psi_desired``, ``torque`` (applied) as ``(n, 2)``; ``compute_s``, ``saturated``,
            ``timed_out`` as ``(n,)``.
        degraded: the controllers that ran on a fallback for more than 1 % of their ticks.
    """

    scenario: str
    dir: Path
    files: list[str]
    metrics: dict[str, Any]
    timing: dict[str, Any]
    table: str
    t: np.ndarray
    q_desired: np.ndarray
    q_dot_desired: np.ndarray
    traces: dict[str, dict[str, np.ndarray]]
    degraded: list[str] = field(default_factory=list)

    @property
    def controllers(self) -> list[str]:
        """The controllers' names, in the run's order."""
        return list(self.traces)

    def frame(self):
        """The trace as a pandas DataFrame with ``trace.csv``'s column names (full precision,
        not the file's rounding), indexed by time. Needs pandas."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("RunResult.frame() needs pandas (pip install pandas)") from e
        cols: dict[str, np.ndarray] = {
            "pitch_desired_rad": self.q_desired[:, 0],
            "roll_desired_rad": self.q_desired[:, 1],
        }
        for c, tr in self.traces.items():
            for signal, key in (
                ("true_rad", "q_true"),
                ("est_rad", "q_estimate"),
                ("vel_true_rad_s", "q_dot_true"),
            ):
                for k, j in enumerate(_JOINTS):
                    cols[f"{c}_{j}_{signal}"] = tr[key][:, k]
            for signal, key in (
                ("rad", "psi"),
                ("desired_rad", "psi_desired"),
                ("true_rad", "psi_true"),
            ):
                for k, m in enumerate(_MOTORS):
                    cols[f"{c}_psi_{m}_{signal}"] = tr[key][:, k]
            for k, m in enumerate(_MOTORS):
                cols[f"{c}_tau_{m}_nm"] = tr["torque"][:, k]
        return pd.DataFrame(cols, index=pd.Index(self.t, name="t_s"))


def run(
    scenario: Union[str, os.PathLike],
    *,
    out: Union[str, os.PathLike] = "runs",
    seed: Optional[int] = None,
    mapping: Optional[str] = None,
    controllers: Optional[MappingType[str, Any]] = None,
    spread_seeds: int = 10,
    allow_degraded: bool = False,
    **overrides: Any,
) -> RunResult:
    """Runs every controller of ``scenario`` on the same plant and reference, as
    ``ankle-mppi run`` does, writes ``<out>/<scenario>/`` and returns the run as data.

    Args:
        scenario: a committed scenario's name (``"step"``) or a scenario file.
        out: the results root (default ``runs``, as the CLI's ``--out``).
        seed: the scenario's seed instead of its own (``--seed``).
        mapping: ``"network"`` or ``"exact"`` instead of the scenario's (``--mapping``).
        controllers: Python controllers to run after the scenario's own, by name: objects
            with ``reset(measurement)`` and ``tick(measurement, reference) -> torques`` (and
            optionally ``bind(mapping)``, called with the mapping the scenario's controllers
            see). See ``docs/python.md``.
        spread_seeds: seeds of the spread bands (``--spread-seeds``; 1: none).
        allow_degraded: return a degraded run instead of raising (``--allow-degraded``).
        **overrides: settings by the paths of ``--set``: ``**{"mppi.temperature": 0.3}``,
            ``**{"plant.profile": "hardware"}``, ``**{"pd.kp": [1000, 1000]}``.

    Raises:
        ValueError: bad input, with the message the CLI prints (after ``error:``).
        RuntimeError: a degraded run without ``allow_degraded``.
        Any exception a Python controller raised, which stops the run.
    """
    raw = _core.run(
        Path(scenario),
        list(overrides.items()),
        Path(out),
        seed=seed,
        mapping=mapping,
        spread_seeds=spread_seeds,
        allow_degraded=allow_degraded,
        controllers=list((controllers or {}).items()),
    )
    folder = Path(raw["dir"])
    with open(folder / "metrics.json") as f:
        metrics = json.load(f)
    timing: dict[str, Any] = {}
    if (folder / "timing.json").exists():
        with open(folder / "timing.json") as f:
            timing = json.load(f)
    return RunResult(
        scenario=raw["scenario"],
        dir=folder,
        files=list(raw["files"]),
        metrics=metrics,
        timing=timing,
        table=raw["table"],
        t=raw["t"],
        q_desired=raw["q_desired"],
        q_dot_desired=raw["q_dot_desired"],
        traces=dict(raw["traces"]),
        degraded=list(raw["degraded"]),
    )
