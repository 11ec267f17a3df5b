"""The robot as a Gymnasium environment (:class:`AnkleEnv`), and many of them stepped in one
call across threads (:class:`AnkleVecEnv`).

Observation, ``float64``, shape ``(8,)``: what the robot measures through its sensor stage
(``src/plant/robot.rs``) and the reference, ``[psi_left, psi_right, psi_dot_left,
psi_dot_right, q_d_pitch, q_d_roll, q_dot_d_pitch, q_dot_d_roll]`` (rad, rad/s). Under an
encoder dropout fault the lost motor reads NaN, as the robot delivers it.

Action: the two motor torques (left, right), N m, a ``Box`` bounded by the actuators' range;
the plant saturates at it as it does for every controller.

Reward: minus MPPI's running cost on the true joint angles after the step,
``-(w_track |q^d - q|^2 + [q outside the limits] P (1 + s excess))``, MPPI's defaults
``w_track = 1000``, ``P = 1e6``, ``s = 0`` unless given.

``info``: ``t`` (s), the true joint angles ``q_true`` and velocities ``q_dot_true``, the true
motor angles ``psi_true`` (for evaluation: a controller must not use them); after a step also
the applied ``torque`` and whether it was ``saturated``.

An episode is the scenario's ``duration_s`` at 1 kHz; then ``truncated`` is True. Nothing
terminates it earlier.
"""

from __future__ import annotations

import os
from typing import Any, Iterable, Mapping, Optional, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _core

PathLike = Union[str, os.PathLike]

#: The observation's length: motor angles and velocities, the reference and its rate.
OBS = 8


def _spaces(core) -> tuple[spaces.Box, spaces.Box]:
    lim = np.asarray(core.torque_limit, dtype=np.float64)
    action = spaces.Box(low=lim[:, 0].copy(), high=lim[:, 1].copy(), dtype=np.float64)
    obs = spaces.Box(low=-np.inf, high=np.inf, shape=(OBS,), dtype=np.float64)
    return action, obs


class AnkleEnv(gym.Env):
    """One scenario's robot, stepped with the torques the agent gives.

    Args:
        scenario: a committed scenario's name (``"step"``) or a scenario file: its reference,
            limits, duration, ``[plant]`` table and faults (its controllers are not used).
        profile: a plant profile instead of the scenario's (``"ideal"``, ``"hardware"``).
        faults: fault tables added to the scenario's, as dicts
            (``{"kind": "encoder_dropout", "motor": "left", "start_s": 1.5, "duration_s": 0.05}``).
        seed: the robot's random draws (sensor noise, disturbances); default the scenario's.
            ``reset(seed=...)`` seeds them anew.
        overrides: settings by path, as ``run``'s (``{"plant.sensor.delay_ticks": 2}``).
        tracking_weight, limit_penalty, limit_slope: the reward's weights (MPPI's defaults).
        render_mode: None, or ``"rgb_array"``: ``render()`` returns the ankle in its true pose
            now as an RGB array ``(render_height, render_width, 3)``, drawn by MuJoCo's
            renderer offscreen (EGL; Mesa's software rasteriser where there is no GPU).
        render_width, render_height: the picture's size, px.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        scenario: PathLike = "step",
        profile: Optional[str] = None,
        faults: Iterable[Mapping[str, Any]] = (),
        seed: Optional[int] = None,
        overrides: Optional[Mapping[str, Any]] = None,
        tracking_weight: Optional[float] = None,
        limit_penalty: Optional[float] = None,
        limit_slope: Optional[float] = None,
        render_mode: Optional[str] = None,
        render_width: int = 480,
        render_height: int = 360,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: the one mode is 'rgb_array'")
        self._core = _core.Env(
            os.fspath(scenario),
            profile=profile,
            faults=[dict(f) for f in faults],
            seed=seed,
            overrides=list((overrides or {}).items()),
            tracking_weight=tracking_weight,
            limit_penalty=limit_penalty,
            limit_slope=limit_slope,
        )
        self.render_mode = render_mode
        self._render_size = (render_width, render_height)
        self._renderer = None
        self.action_space, self.observation_space = _spaces(self._core)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Back to the start pose; with ``seed`` the robot's draws seeded anew.
        Returns ``(observation, info)``."""
        super().reset(seed=seed)
        return self._core.reset(seed)

    def step(self, action):
        """One 1 ms tick with motor torques ``action`` (left, right, N m).
        Returns ``(observation, reward, terminated, truncated, info)``."""
        return self._core.step(action)

    def render(self):
        """The ankle in its true pose now, an RGB ``uint8`` array ``(height, width, 3)``
        (``render_mode="rgb_array"``); None without a render mode. Raises RuntimeError where
        no EGL display opens, saying what to install."""
        if self.render_mode is None:
            return None
        if self._renderer is None:
            width, height = self._render_size
            self._renderer = _core.Renderer(width, height)
        psi, q = self._core.pose()
        return self._renderer.render(psi, q)

    def close(self):
        self._renderer = None

    @property
    def dt(self) -> float:
        """The control period, s."""
        return self._core.dt

    @property
    def ticks(self) -> int:
        """The ticks of an episode."""
        return self._core.ticks

    @property
    def limits(self):
        """The joint limits ``(lower, upper)`` (pitch, roll, rad), or None."""
        return self._core.limits

    @property
    def mapping(self) -> _core.Mapping:
        """The mapping the scenario's controllers see the joints through."""
        return self._core.mapping


class AnkleVecEnv:
    """``num_envs`` environments of one scenario stepped in one call, across ``threads``
    (default: every core), with the interpreter released while they step.

    Environment ``i`` draws from seed ``seed + i`` (default the scenario's seed + i). No
    automatic reset: call :meth:`reset` when ``truncated`` says the episode is over.
    """

    def __init__(
        self,
        scenario: PathLike = "step",
        num_envs: int = 8,
        profile: Optional[str] = None,
        faults: Iterable[Mapping[str, Any]] = (),
        seed: Optional[int] = None,
        overrides: Optional[Mapping[str, Any]] = None,
        threads: Optional[int] = None,
    ) -> None:
        self._core = _core.VecEnv(
            os.fspath(scenario),
            num_envs,
            profile=profile,
            faults=[dict(f) for f in faults],
            seed=seed,
            overrides=list((overrides or {}).items()),
            threads=threads,
        )
        self.single_action_space, self.single_observation_space = _spaces(self._core)
        self.num_envs = num_envs

    @property
    def threads(self) -> int:
        """The threads a step runs on."""
        return self._core.threads

    def reset(self) -> np.ndarray:
        """Every environment back to its start: observations ``(num_envs, 8)``."""
        return self._core.reset()

    def step(self, actions):
        """One tick of every environment with ``actions`` ``(num_envs, 2)`` (N m):
        ``(observations (num_envs, 8), rewards (num_envs,), truncated (num_envs,),
        q_true (num_envs, 2))``."""
        return self._core.step(np.ascontiguousarray(actions, dtype=np.float64))
