"""The Gymnasium environment: check_env, the same loop as a scenario's run, the batched form."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ankle_mppi


def test_check_env_passes():
    env = ankle_mppi.AnkleEnv("step_limit_below")
    check_env(env, skip_render_check=True)


def test_the_spaces_are_the_robots():
    env = ankle_mppi.AnkleEnv("step")
    lim = env._core.torque_limit
    assert np.array_equal(env.action_space.low, lim[:, 0])
    assert np.array_equal(env.action_space.high, lim[:, 1])
    assert np.all(env.action_space.high > 0)
    obs, info = env.reset()
    assert obs.shape == (8,) and obs.dtype == np.float64
    # At rest at the start pose: the reference is the start, the joints at zero.
    assert np.allclose(obs[4:], 0.0) and np.allclose(info["q_true"], 0.0, atol=1e-9)
    assert env.ticks == 10_000 and env.dt == pytest.approx(1e-3)


def test_stepping_with_a_controller_is_the_scenarios_run(short, pd_class):
    """The env driven by the Python PD from its observations runs the episode the scenario's
    run gives that PD: the same plant, robot and order, bit for bit."""
    r = ankle_mppi.run(short, out="py", spread_seeds=1, controllers={"mypd": pd_class()})
    env = ankle_mppi.AnkleEnv(short)
    pd = pd_class()
    pd.bind(env.mapping)
    obs, info = env.reset(seed=1)
    qs = [info["q_true"]]
    torques = []
    truncated = False
    while not truncated:
        m = ankle_mppi.Measurement(obs[0:2], obs[2:4])
        ref = ankle_mppi.Reference(obs[4:6], obs[6:8], env.limits)
        tau = pd.tick(m, ref)
        obs, reward, terminated, truncated, info = env.step(tau)
        assert not terminated
        qs.append(info["q_true"])
        torques.append(info["torque"])
    q = np.array(qs[:-1])
    assert len(q) == 600
    assert np.array_equal(q, r.traces["mypd"]["q_true"])
    assert np.array_equal(np.array(torques), r.traces["mypd"]["torque"])


def test_the_reward_is_minus_the_tracking_cost_with_the_limit_penalty(short):
    env = ankle_mppi.AnkleEnv(short)
    env.reset()
    _, reward, _, _, info = env.step(np.zeros(2))
    q = info["q_true"]
    assert reward == pytest.approx(-1000.0 * float(np.sum(q**2)), rel=1e-12, abs=1e-300)
    # Pushed through the upper pitch limit (0.15 rad) the penalty P = 1e6 comes on.
    env.reset()
    for _ in range(400):
        _, reward, _, _, info = env.step(np.array([15.0, 15.0]))
        if info["q_true"].max() > 0.16:
            break
    assert info["q_true"].max() > 0.15
    assert reward <= -1e6


def test_faults_and_profiles_reach_the_robot():
    env = ankle_mppi.AnkleEnv(
        "step",
        faults=[{"kind": "encoder_dropout", "motor": "left", "start_s": 0.002, "duration_s": 0.002}],
    )
    obs, _ = env.reset()
    reads = [obs[0]]
    for _ in range(5):
        obs, *_ = env.step(np.zeros(2))
        reads.append(obs[0])
    assert np.isnan(reads).sum() == 2
    noise = {"plant.sensor.noise_rad": [1e-4, 1e-4]}
    noisy = ankle_mppi.AnkleEnv("step", profile="hardware", seed=5, overrides=noise)

    def readings(seed):
        obs, _ = noisy.reset(seed=seed)
        out = [obs]
        for _ in range(20):
            out.append(noisy.step(np.zeros(2))[0])
        return np.array(out)

    a, b, c = readings(5), readings(6), readings(5)
    # The encoders' noise: another seed, other readings; the same, the same.
    assert np.array_equal(a, c) and not np.array_equal(a, b)


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="nowhere"):
        ankle_mppi.AnkleEnv("step", profile="nowhere")
    with pytest.raises(ValueError, match="faults\\[0\\]"):
        ankle_mppi.AnkleEnv("step", faults=[{"kind": "gremlin"}])
    env = ankle_mppi.AnkleEnv("step")
    env.reset()
    with pytest.raises(ValueError, match="two numbers"):
        env.step([1.0, 2.0, 3.0])
    with pytest.raises(RuntimeError, match="not finite|non-finite|NaN|nan"):
        env.step([float("nan"), 0.0])
    with pytest.raises(RuntimeError, match="reset"):
        env.step([0.0, 0.0])
    env.reset()
    env.step([0.0, 0.0])


def singles_high(short):
    return ankle_mppi.AnkleEnv(short, profile="hardware").action_space.high


def test_the_batched_form_steps_each_env_as_one(short):
    n = 5
    noise = {"plant.sensor.noise_rad": [1e-4, 1e-4]}
    vec = ankle_mppi.AnkleVecEnv(
        short, num_envs=n, threads=2, profile="hardware", seed=10, overrides=noise
    )
    obs = vec.reset()
    assert obs.shape == (n, 8) and vec.threads == 2
    assert np.array_equal(vec.single_action_space.high, singles_high(short))
    rng = np.random.default_rng(0)
    actions = rng.uniform(-2.0, 2.0, size=(20, n, 2))
    singles = [
        ankle_mppi.AnkleEnv(short, profile="hardware", seed=10 + i, overrides=noise)
        for i in range(n)
    ]
    first = [s.reset()[0] for s in singles]
    assert np.array_equal(np.array(first), obs)
    seen = []
    for a in actions:
        obs, rewards, truncated, q = vec.step(a)
        for i, s in enumerate(singles):
            o, rew, _, tr, info = s.step(a[i])
            assert np.array_equal(o, obs[i]) and rew == rewards[i] and tr == truncated[i]
            assert np.array_equal(info["q_true"], q[i])
        seen.append(obs)
    # Each its own draws: environment i is seeded 10 + i.
    seen = np.array(seen)
    assert not np.array_equal(seen[:, 0], seen[:, 1])
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((n + 1, 2)))


def test_render_draws_the_true_pose():
    env = ankle_mppi.AnkleEnv(
        "step", render_mode="rgb_array", render_width=160, render_height=120
    )
    env.reset()
    try:
        rest = env.render()
    except RuntimeError as e:  # no EGL display on this machine: the library says what to install
        pytest.skip(f"MuJoCo's offscreen renderer is unavailable here: {e}")
    assert rest.shape == (120, 160, 3) and rest.dtype == np.uint8
    assert rest.std() > 1.0, "a picture, not a blank"
    assert np.array_equal(rest, env.render()), "the same pose, the same picture"
    for _ in range(300):
        env.step([8.0, 8.0])
    moved = env.render()
    assert np.mean(np.any(moved != rest, axis=2)) > 0.001, "the foot moved, so did the picture"
    assert ankle_mppi.AnkleEnv("step").render() is None
    check_env(ankle_mppi.AnkleEnv("step", render_mode="rgb_array", render_width=64, render_height=48))
