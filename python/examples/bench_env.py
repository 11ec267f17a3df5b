"""Steps per second of `AnkleEnv.step` (one core) and of `AnkleVecEnv.step` (every core) on
the ideal plant: `python python/examples/bench_env.py [seconds]`.

Pin it to one core for the single environment's number: `taskset -c 0 python ...`.
"""

from __future__ import annotations

import sys
import time

import numpy as np

import ankle_mppi


def single(seconds: float) -> tuple[float, float]:
    """Steps per wall-clock second and per CPU second of this process (on a loaded machine
    the second is the step's own cost)."""
    env = ankle_mppi.AnkleEnv("step")
    env.reset(seed=1)
    action = np.zeros(2)
    step = env.step
    n, start, cpu = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - start < seconds:
        for _ in range(1000):
            _, _, _, truncated, _ = step(action)
            if truncated:
                env.reset()
        n += 1000
    return n / (time.perf_counter() - start), n / (time.process_time() - cpu)


def batched(num_envs: int, seconds: float, threads=None) -> float:
    vec = ankle_mppi.AnkleVecEnv("step", num_envs=num_envs, threads=threads)
    vec.reset()
    actions = np.zeros((num_envs, 2))
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(100):
            _, _, truncated, _ = vec.step(actions)
            if truncated.any():
                vec.reset()
        n += 100 * num_envs
    return n / (time.perf_counter() - start)


if __name__ == "__main__":
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 3.0
    wall, cpu = single(seconds)
    print(f"AnkleEnv.step: {wall:,.0f} steps/s ({cpu:,.0f} per CPU second)")
    for n, threads in [(64, 1), (64, None)]:
        vec = ankle_mppi.AnkleVecEnv("step", num_envs=n, threads=threads)
        print(
            f"AnkleVecEnv.step, {n} envs on {vec.threads} thread(s): "
            f"{batched(n, seconds, threads):,.0f} env steps/s"
        )
