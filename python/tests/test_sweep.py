"""`ankle_mppi.sweep` against the CLI's `sweep`: the same result files, byte for byte."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import ankle_mppi

# The files no clock moves (sweep.timing.csv and summary.timing.csv are measured).
DETERMINISTIC = ["sweep.csv", "summary.csv"]


def test_sweep_writes_the_same_files_as_the_cli(short, cli):
    subprocess.run(
        [
            str(cli), "sweep", "--scenario", str(short), "--controller", "pd",
            "--set", "pd.kp=1000,1500", "--seeds", "1,2",
            "--jobs", "2", "--out", "cli",
        ],
        check=True,
        capture_output=True,
    )
    r = ankle_mppi.sweep(
        scenario=short, controller="pd", seeds=[1, 2], jobs=2, out="py",
        **{"pd.kp": [1000, 1500]},
    )
    assert r.csv == Path("py/sweep.csv")
    for name in DETERMINISTIC:
        assert Path("cli", name).read_bytes() == Path("py", name).read_bytes(), name
    assert len(r.rows) == 4 and r.grid_points == 4 and r.ran == 4
    # The scenario's MPPI once per seed beside the PD's grid, the PD once per point (the seed
    # cannot move it on the ideal plant).
    pd_rows = [row for row in r.rows if row["controller"] == "pd"]
    assert sorted(row["kp"] for row in pd_rows) == ["1000", "1500"]
    assert Path("py/summary.csv") in r.files


def test_bad_sweeps_raise_with_the_clis_message(short, cli):
    p = subprocess.run(
        [str(cli), "sweep", "--scenario", str(short), "--controller", "pd",
         "--set", "pd.nonsense=1,2", "--out", "cli"],
        capture_output=True, text=True,
    )
    expected = p.stderr.strip().splitlines()[-1].removeprefix("error: ")
    with pytest.raises(ValueError) as e:
        ankle_mppi.sweep(scenario=short, controller="pd", out="py", **{"pd.nonsense": [1, 2]})
    assert str(e.value) == expected
    with pytest.raises(ValueError, match="sweep file or --scenario"):
        ankle_mppi.sweep()
