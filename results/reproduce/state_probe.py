"""The first step at which two codes' task states differ, in the demonstration loop of
``demonstrations.py`` (kinematic twin, the attn_sac config's controller and noise): the state the
Traditional controller reads, field by field, bit for bit.

    PYTHONPATH=TREE python results/reproduce/state_probe.py STEPS OUT.npy
    python results/reproduce/state_probe.py --compare A.npy B.npy
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np


def record(steps: int, out: str) -> None:
    from siege_mj.config import load_train_config
    from siege_mj.control.traditional import TraditionalController
    from siege_mj.envs.gym_env import SiegeEnv
    from siege_mj.sim.dynamics import vehicle_dynamics

    train, task = load_train_config("baselines/attn_sac.toml")
    env = SiegeEnv("kinematic", task=task)
    controller = TraditionalController(task, shrink_speed_mps=train.demo_shrink_speed_mps)
    rng = np.random.default_rng(0)
    noise_rng = np.random.default_rng([0, 1])
    env.reset(seed=int(rng.integers(2**31 - 1)))
    controller.reset()
    rows = []
    for _ in range(steps):
        state = env.task.state()
        rows.append(
            {
                key: np.asarray(value, dtype=float).ravel()
                for key, value in dataclasses.asdict(state).items()
                if np.asarray(value).dtype.kind == "f"
            }
        )
        action = vehicle_dynamics(env.task.vehicle_spec).commands_to_action(
            controller.commands(state)
        )
        noise = noise_rng.normal(0.0, train.demo_action_noise_std, action.shape)
        action = np.clip(action + noise, -1.0, 1.0).astype(action.dtype)
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=int(rng.integers(2**31 - 1)))
            controller.reset()
    np.save(out, np.array(rows, dtype=object), allow_pickle=True)


def compare(a_path: str, b_path: str) -> None:
    a = np.load(a_path, allow_pickle=True)
    b = np.load(b_path, allow_pickle=True)
    for step, (x, y) in enumerate(zip(a, b, strict=True)):
        fields = [key for key in x if not np.array_equal(x[key], y[key])]
        if fields:
            sizes = ", ".join(f"{k} by {np.abs(x[k] - y[k]).max():.3g}" for k in fields)
            print(f"first step whose state differs: {step} ({sizes})")
            return
    print(f"the same state at all {len(a)} steps")


if __name__ == "__main__":
    if sys.argv[1] == "--compare":
        compare(sys.argv[2], sys.argv[3])
    else:
        record(int(sys.argv[1]), sys.argv[2])
