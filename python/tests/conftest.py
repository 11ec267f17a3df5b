"""Shared fixtures: a short scenario (a step into a limit, MPPI and the PD, 0.6 s) and the
CLI binary the module is compared with."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

# The step of Fig. 5c-d shortened to 0.6 s: the target beyond the limit, so that MPPI's limit
# penalty and the PD's overshoot both show; MPPI on one thread, 100 rollouts, to keep it quick.
SHORT = """
name = "short"
description = "0.2 rad step at 0.2 s into limits at 0.15 rad, 0.6 s"
duration_s = 0.6
seed = 1
mapping = "network"

[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.2, 0.2]
time_s = 0.2

[limits]
lower = [-0.3, -0.3]
upper = [0.15, 0.15]

[[controller]]
kind = "mppi"
temperature = 1.0
rollouts = 100
threads = 1

[[controller]]
kind = "pd"
"""


@pytest.fixture
def short(tmp_path, monkeypatch) -> Path:
    """The short scenario as `short.toml` in a fresh working directory (the run's cwd)."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return Path("short.toml")


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `ankle-mppi` binary: $ANKLE_MPPI_BIN, else the release build of this checkout
    (`make test` builds it first)."""
    candidates = []
    if os.environ.get("ANKLE_MPPI_BIN"):
        candidates.append(Path(os.environ["ANKLE_MPPI_BIN"]))
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    candidates.append(target / "release" / "ankle-mppi")
    for c in candidates:
        if c.is_file():
            return c
    found = shutil.which("ankle-mppi")
    if found:
        return Path(found)
    pytest.fail(
        "no ankle-mppi binary to compare with: run `cargo build --release` (make test does) "
        f"or set ANKLE_MPPI_BIN; looked at {', '.join(map(str, candidates))}"
    )


class PD:
    """The paper's Jacobian-transpose PD, Eq. (9), in ten lines: the built-in PD's law and
    gains."""

    def __init__(self, kp=(1500.0, 1500.0), kd=(16.0, 12.0)):
        self.kp, self.kd = np.array(kp), np.array(kd)

    def bind(self, mapping):
        self.mapping = mapping

    def reset(self, measurement):
        pass

    def tick(self, m, r):
        q, J = self.mapping.joint_and_jacobian(m.psi)
        effort = self.kp * (r.q - q) + self.kd * (r.q_dot - J @ m.psi_dot)
        return J.T @ effort


@pytest.fixture
def pd_class():
    return PD
