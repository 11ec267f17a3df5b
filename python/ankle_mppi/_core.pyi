"""Type stubs of the compiled core, ``ankle_mppi._core`` (use the package, not this module)."""

from os import PathLike
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike[str]]
_Pair = Union[npt.ArrayLike, Sequence[float]]

def run(
    scenario: _Path,
    overrides: list[tuple[str, Any]],
    out: _Path,
    seed: Optional[int] = None,
    mapping: Optional[str] = None,
    spread_seeds: int = 10,
    allow_degraded: bool = False,
    controllers: list[tuple[str, Any]] = ...,
) -> dict[str, Any]:
    """A scenario's run as ``ankle-mppi run`` does it; see ``ankle_mppi.run``."""

def scenario_names() -> list[str]:
    """The committed scenarios' names (``scenarios/`` and ``scenarios/faults/``)."""

class Measurement:
    """What the robot measures at one tick."""

    def __init__(self, psi: _Pair, psi_dot: _Pair) -> None: ...

    @property
    def psi(self) -> np.ndarray:
        """The motor angles (left, right), rad."""
    @property
    def psi_dot(self) -> np.ndarray:
        """The motor velocities (left, right), rad/s."""

class Reference:
    """The joint reference at one tick and the scenario's limits."""

    def __init__(
        self, q: _Pair, q_dot: _Pair, limits: Optional[tuple[_Pair, _Pair]] = None
    ) -> None: ...

    @property
    def q(self) -> np.ndarray:
        """The desired joint angles (pitch, roll), rad."""
    @property
    def q_dot(self) -> np.ndarray:
        """The desired joint velocities (pitch, roll), rad/s."""
    @property
    def limits(self) -> Optional[tuple[np.ndarray, np.ndarray]]:
        """The joint limits ``(lower, upper)``, each (pitch, roll) in rad, or None."""

class Mapping:
    """The actuator-joint mapping q = f(psi) and its Jacobian J = dq/dpsi."""

    @staticmethod
    def network(weights: Optional[_Path] = None, model: Optional[_Path] = None) -> Mapping:
        """The trained network (default: the bundled 2-32-16-2 weights)."""
    @staticmethod
    def exact(model: Optional[_Path] = None) -> Mapping:
        """The exact kinematics of the model."""
    @property
    def name(self) -> str:
        """``"network"`` or ``"exact"`` (or a fault's wrapper's name)."""
    def joint(self, psi: _Pair) -> np.ndarray:
        """q = f(psi); ValueError outside the workspace."""
    def joint_and_jacobian(self, psi: _Pair) -> tuple[np.ndarray, np.ndarray]:
        """``(q, J)``, J 2x2 (rows pitch, roll; columns left, right); ValueError outside."""

class Env:
    """One scenario's plant and robot stepped from Python; see ``ankle_mppi.AnkleEnv``."""

    def __init__(
        self,
        scenario: _Path,
        profile: Optional[str] = None,
        faults: list[dict[str, Any]] = ...,
        seed: Optional[int] = None,
        overrides: list[tuple[str, Any]] = ...,
        model: _Path = ...,
        tracking_weight: Optional[float] = None,
        limit_penalty: Optional[float] = None,
        limit_slope: Optional[float] = None,
    ) -> None: ...
    def reset(self, seed: Optional[int] = None) -> tuple[np.ndarray, dict[str, Any]]: ...
    def step(self, action: _Pair) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]: ...
    @property
    def torque_limit(self) -> np.ndarray:
        """Rows (left, right), columns (lower, upper), N m."""
    @property
    def dt(self) -> float: ...
    @property
    def ticks(self) -> int: ...
    @property
    def scenario(self) -> str: ...
    @property
    def limits(self) -> Optional[tuple[np.ndarray, np.ndarray]]: ...
    @property
    def mapping(self) -> Mapping: ...
    @property
    def cost_weights(self) -> tuple[float, float, float]: ...
    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The true ``(psi, q)`` now, rad."""

class VecEnv:
    """Many environments stepped in one call; see ``ankle_mppi.AnkleVecEnv``."""

    def __init__(
        self,
        scenario: _Path,
        num_envs: int,
        profile: Optional[str] = None,
        faults: list[dict[str, Any]] = ...,
        seed: Optional[int] = None,
        overrides: list[tuple[str, Any]] = ...,
        model: _Path = ...,
        threads: Optional[int] = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @property
    def torque_limit(self) -> np.ndarray: ...
    def reset(self) -> np.ndarray: ...
    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...

def sweep(
    file: Optional[_Path],
    axes: list[tuple[str, Any]],
    scenarios: Optional[list[str]] = None,
    controller: Optional[str] = None,
    seeds: Optional[list[int]] = None,
    shorten: bool = False,
    metrics: Optional[list[str]] = None,
    name: Optional[str] = None,
    jobs: int = 0,
    fresh: bool = False,
    yes: bool = False,
    out: Optional[_Path] = None,
) -> dict[str, Any]:
    """A sweep as ``ankle-mppi sweep`` runs it; see ``ankle_mppi.sweep``."""

class Renderer:
    """An offscreen view of the model through MuJoCo's renderer (EGL)."""

    def __init__(self, width: int = 480, height: int = 360, model: _Path = ...) -> None: ...
    def render(self, psi: _Pair, q: _Pair) -> np.ndarray:
        """The ankle at ``psi`` (motors) and ``q`` (joints): RGB ``uint8 (height, width, 3)``."""
