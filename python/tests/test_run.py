"""`ankle_mppi.run` against the CLI: the same files, byte for byte; bad input raises with the
CLI's message."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ankle_mppi

# Every file of a run that no clock moves (timing.* and compute_time.png are measured).
DETERMINISTIC = ["trace.csv", "metrics.json", "band.csv"]


def cli_error(cli: Path, *args: str) -> str:
    p = subprocess.run([str(cli), *args], capture_output=True, text=True)
    assert p.returncode != 0, p.stdout
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("error: "), p.stderr
    return line[len("error: ") :]


def test_run_writes_the_same_files_as_the_cli(short, cli):
    args = ["--set", "mppi.temperature=0.5", "--set", "pd.kp=[1400,1400]", "--seed", "3"]
    subprocess.run(
        [str(cli), "run", str(short), "--out", "cli", "--spread-seeds", "3", *args],
        check=True,
        capture_output=True,
    )
    r = ankle_mppi.run(
        short,
        out="py",
        seed=3,
        spread_seeds=3,
        **{"mppi.temperature": 0.5, "pd.kp": [1400, 1400]},
    )
    assert r.dir == Path("py/short")
    for name in DETERMINISTIC:
        a, b = Path("cli/short", name).read_bytes(), (r.dir / name).read_bytes()
        assert a == b, f"{name} differs between the CLI and the module"
    # The provenance record too, less the commit each build baked in (the binary and the
    # module may be built at different commits of a working tree).
    cli_prov = json.loads(Path("cli/short/provenance.json").read_text())
    py_prov = json.loads((r.dir / "provenance.json").read_text())
    assert cli_prov.pop("program")["name"] == py_prov.pop("program")["name"] == "ankle-mppi"
    assert cli_prov == py_prov
    assert py_prov["overrides"] == [
        "--seed 3",
        "--set mppi.temperature=0.5",
        "--set pd.kp=[1400, 1400]",
    ]
    assert set(r.files) >= {"trace.csv", "metrics.json", "response.png", "band.csv"}
    assert r.metrics == json.loads(Path("cli/short/metrics.json").read_text())
    assert r.metrics["seed"] == 3
    assert r.controllers == ["mppi", "pd"]


def test_the_arrays_are_the_trace(short):
    r = ankle_mppi.run(short, out="py", spread_seeds=1)
    n = 600
    assert r.t.shape == (n,) and r.q_desired.shape == (n, 2)
    for c in ("mppi", "pd"):
        tr = r.traces[c]
        for key in ("q_true", "q_estimate", "psi", "torque", "psi_true"):
            assert tr[key].shape == (n, 2), key
        assert tr["compute_s"].shape == (n,)
    # The file holds the arrays to its 6 decimals (micro-radians).
    header = Path("py/short/trace.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt("py/short/trace.csv", delimiter=",", skiprows=1)
    col = header.index("pd_pitch_true_rad")
    assert np.max(np.abs(table[:, col] - r.traces["pd"]["q_true"][:, 0])) <= 5e-7
    # MPPI holds the limit the PD runs through.
    upper = 0.15
    assert r.traces["mppi"]["q_true"].max() < upper + 5e-3
    assert r.traces["pd"]["q_true"].max() > upper + 0.01


def test_the_frame_has_the_trace_files_columns(short):
    pd = pytest.importorskip("pandas")
    r = ankle_mppi.run(short, out="py", spread_seeds=1)
    frame = r.frame()
    assert isinstance(frame, pd.DataFrame) and len(frame) == 600
    header = Path("py/short/trace.csv").read_text().splitlines()[0].split(",")
    assert set(header[1:]) <= set(frame.columns)
    assert np.array_equal(frame["mppi_roll_true_rad"].to_numpy(), r.traces["mppi"]["q_true"][:, 1])


def test_a_bundled_scenario_by_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = ankle_mppi.run(
        "step", out="py", spread_seeds=1, **{"mppi.rollouts": 20, "mppi.threads": 1}
    )
    assert r.scenario == "step"
    assert "pd" in r.metrics["controllers"]
    assert "step" in ankle_mppi.scenario_names()


@pytest.mark.parametrize(
    "args, kwargs",
    [
        (["no_such_scenario"], {}),
        (["SHORT", "--set", "mppi.nonsense=1"], {"mppi.nonsense": 1}),
        (["SHORT", "--set", "mppi.temperature=-1"], {"mppi.temperature": -1}),
        (["SHORT", "--set", "nobody.kp=1"], {"nobody.kp": 1}),
        (["SHORT", "--set", "plant.profile=\"nowhere\""], {"plant.profile": "nowhere"}),
    ],
)
def test_bad_input_raises_with_the_clis_message(short, cli, args, kwargs):
    args = [str(short) if a == "SHORT" else a for a in args]
    expected = cli_error(cli, "run", *args, "--out", "cli")
    with pytest.raises(ValueError) as e:
        ankle_mppi.run(args[0], out="py", **kwargs)
    assert str(e.value) == expected
