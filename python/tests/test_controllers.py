"""Python controllers in a scenario: behind the same guard, in the same loop and files as a
built-in; their exceptions raised, never a crash."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import ankle_mppi

# The Python PD and the built-in PD compute Eq. (9) in the same order; NumPy's matrix products
# may fuse a multiply-add where nalgebra does not, a rounding apart per tick (~1e-16 rad), and
# a stable loop keeps it there. 1e-12 rad is four orders above that, far below any effect.
PD_TOLERANCE_RAD = 1e-12


def test_a_python_pd_gives_the_built_in_pds_trace(short, pd_class):
    r = ankle_mppi.run(short, out="py", spread_seeds=1, controllers={"mypd": pd_class()})
    ours, theirs = r.traces["mypd"], r.traces["pd"]
    diff = np.max(np.abs(ours["q_true"] - theirs["q_true"]))
    print(f"max |q_python_pd - q_pd| = {diff:.3e} rad")
    assert diff <= PD_TOLERANCE_RAD
    assert np.max(np.abs(ours["torque"] - theirs["torque"])) <= 1e-6
    # It is a controller of the run like the others: metrics, table, figure, provenance.
    assert r.controllers == ["mppi", "pd", "mypd"]
    m = r.metrics["controllers"]["mypd"]
    assert abs(m["max_violation_rad"] - r.metrics["controllers"]["pd"]["max_violation_rad"]) < 1e-9
    assert "mypd" in r.table
    assert (r.dir / "response.png").is_file()
    prov = json.loads((r.dir / "provenance.json").read_text())
    assert "mypd" in json.dumps(prov)


def test_the_reading_guard_stands_before_a_python_controller(short, pd_class):
    seen = []

    class Spy(pd_class):
        def tick(self, m, r):
            seen.append(m.psi.copy())
            return super().tick(m, r)

    dropout = {"kind": "encoder_dropout", "motor": "left", "start_s": 0.3, "duration_s": 0.05}
    text = Path(short).read_text() + "\n[[faults]]\n" + "\n".join(
        f"{k} = {v!r}".replace("'", '"') for k, v in dropout.items()
    )
    Path("dropout.toml").write_text(text.replace('name = "short"', 'name = "dropout"'))
    r = ankle_mppi.run(
        "dropout.toml", out="py", spread_seeds=1, allow_degraded=True, controllers={"spy": Spy()}
    )
    # The robot read NaN on the left motor for 50 ticks; the controller never saw one.
    assert np.isnan(r.traces["spy"]["psi"][:, 0]).sum() == 50
    assert len(seen) == 600 and np.isfinite(np.array(seen)).all()
    # Safe torque off on the lost motor, as for every controller.
    lost = np.isnan(r.traces["spy"]["psi"][:, 0])
    assert np.all(r.traces["spy"]["torque"][lost, 0] == 0.0)


def test_an_exception_in_tick_is_raised(short, pd_class):
    class Fails(pd_class):
        def tick(self, m, r):
            raise ZeroDivisionError("tick 0 of 0")

    with pytest.raises(ZeroDivisionError, match="tick 0 of 0"):
        ankle_mppi.run(short, out="py", spread_seeds=1, controllers={"bad": Fails()})


def test_an_exception_in_reset_or_bind_is_raised(short, pd_class):
    class BadReset(pd_class):
        def reset(self, m):
            raise KeyError("reset")

    class BadBind(pd_class):
        def bind(self, mapping):
            raise OSError("bind")

    with pytest.raises(KeyError):
        ankle_mppi.run(short, out="py", spread_seeds=1, controllers={"bad": BadReset()})
    with pytest.raises(OSError, match="bind"):
        ankle_mppi.run(short, out="py", spread_seeds=1, controllers={"bad": BadBind()})


@pytest.mark.parametrize(
    "value, error",
    [((1.0, 2.0, 3.0), "two numbers"), ("left", "two numbers"), ({"tau": 1}, "without 'torque'")],
)
def test_a_bad_torque_raises(short, value, error):
    class Odd:
        def reset(self, m):
            pass

        def tick(self, m, r):
            return value

    with pytest.raises(ValueError, match=error):
        ankle_mppi.run(short, out="py", spread_seeds=1, controllers={"odd": Odd()})


def test_a_non_finite_torque_stops_the_run_as_for_a_built_in(short):
    class Nan:
        def reset(self, m):
            pass

        def tick(self, m, r):
            return [float("nan"), 0.0]

    with pytest.raises(ValueError, match="nan"):
        ankle_mppi.run(short, out="py", spread_seeds=1, controllers={"nan": Nan()})


def test_bad_controllers_are_refused_before_the_run(short, pd_class):
    with pytest.raises(TypeError, match="no method `reset`"):
        ankle_mppi.run(short, out="py", controllers={"x": object()})
    with pytest.raises(ValueError, match="already has a controller of that name"):
        ankle_mppi.run(short, out="py", controllers={"pd": pd_class()})
    with pytest.raises(ValueError, match="letters, digits"):
        ankle_mppi.run(short, out="py", controllers={"my pd": pd_class()})
