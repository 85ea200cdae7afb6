"""Speed of the task's step over its components (evader, rules, reward, observation kernels),
in env-steps/s of ``SiegeWorlds``: the kinematic twin at W = 1 and 256, MuJoCo at W = 1. Episodes
that end are reset. Run it on two checkouts back to back to compare them (the machine is noisy):

    python benchmarks/bench_task_step.py
    PYTHONPATH=<other checkout> python benchmarks/bench_task_step.py
"""

from __future__ import annotations

import time

import numpy as np

from siege_mj.config import RewardConfig, TaskConfig
from siege_mj.task.worlds import SiegeWorlds

CASES = (("kinematic", 1, 20_000), ("kinematic", 256, 1_000), ("mujoco", 1, 2_000))


def rate(backend: str, n_worlds: int, steps: int) -> float:
    """Env-steps/s of ``steps`` steps of ``n_worlds`` worlds, after 20 steps of warm-up."""
    worlds = SiegeWorlds(TaskConfig(reward=RewardConfig(kind="shaped")), backend, n_worlds)
    worlds.reset(np.arange(n_worlds), list(range(n_worlds)))
    commands = np.zeros((n_worlds, 3, 2))

    def play(count: int) -> None:
        for _ in range(count):
            worlds.step(commands)
            ended = np.flatnonzero(worlds.ended)
            if len(ended):
                worlds.reset(ended, ended.tolist())

    play(20)
    start = time.perf_counter()
    play(steps)
    return steps * n_worlds / (time.perf_counter() - start)


if __name__ == "__main__":
    for backend, n_worlds, steps in CASES:
        print(f"{backend:<9} W = {n_worlds:<4} {rate(backend, n_worlds, steps):9.0f} env-steps/s")
