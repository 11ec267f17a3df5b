"""The ankle-mppi testbed from Python.

The Rust library is the source of truth; this package is a front on it:

- :func:`run` runs a scenario as ``ankle-mppi run`` does (the same files, the same numbers)
  and returns its traces as NumPy arrays, its metrics as a dict and where the files went;
  Python controllers run beside the built-in ones (``controllers={"mine": obj}``);
- :func:`sweep` runs a grid of settings as ``ankle-mppi sweep`` does, and returns its rows;
- :class:`AnkleEnv` is a Gymnasium environment of the robot, :class:`AnkleVecEnv` many of
  them stepped in one call across threads;
- :class:`Mapping` is the actuator-joint mapping (the network or the exact kinematics).

Paths are read as the CLI reads them: a scenario name is ``scenarios/<name>.toml`` under the
working directory if it exists, else the copy compiled in; the model and the weights likewise.
"""

from __future__ import annotations

from ._core import Mapping, Measurement, Reference, __version__, scenario_names
from .env import AnkleEnv, AnkleVecEnv
from .run import RunResult, run
from .sweep import SweepResult, sweep

__all__ = [
    "AnkleEnv",
    "AnkleVecEnv",
    "Mapping",
    "Measurement",
    "Reference",
    "RunResult",
    "__version__",
    "run",
    "scenario_names",
    "sweep",
    "SweepResult",
]
