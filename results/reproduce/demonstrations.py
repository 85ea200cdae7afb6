"""The demonstration rollouts of a training run (the Traditional controller, its commands as
actions, Gaussian noise, the run's seeded generators: the loop of
``siege_mj.training.demonstrations.add_demonstrations``), saved as arrays; with two files,
compares them value by value. Runs on the old tree too (its module names).

    python results/reproduce/demonstrations.py CONFIG.toml BACKEND TRANSITIONS OUT.npz
    python results/reproduce/demonstrations.py --compare A.npz B.npz
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np


def record(config: str, backend: str, transitions: int, out: str, seed: int = 0) -> None:
    import importlib

    def first(*names: str) -> Any:
        """The first ``module:attribute`` that imports: module names moved between versions."""
        for name in names:
            module, _, attribute = name.partition(":")
            try:
                return getattr(importlib.import_module(module), attribute)
            except (ImportError, AttributeError):
                continue
        raise ImportError(names)

    load_train_config = first(
        "siege_mj.config:load_train_config",
        "siege_mj.training.run:load_train_config",
        "siege_mj.train:load_train_config",
    )
    TraditionalController = first(
        "siege_mj.control.traditional:TraditionalController",
        "siege_mj.controllers:TraditionalController",
    )
    SiegeEnv = first("siege_mj.envs.gym_env:SiegeEnv", "siege_mj.env:SiegeEnv")
    try:
        from siege_mj.sim.dynamics import vehicle_dynamics

        def commands_to_action(commands: Any, spec: Any) -> Any:
            return vehicle_dynamics(spec).commands_to_action(commands)

    except ImportError:  # the tree before the vehicle dynamics interface
        commands_to_action = first(
            "siege_mj.sim.drive:commands_to_action", "siege_mj.drive:commands_to_action"
        )

    train, task = load_train_config(config)
    env = SiegeEnv(backend, task=task)
    controller = TraditionalController(task, shrink_speed_mps=train.demo_shrink_speed_mps)
    rng = np.random.default_rng(seed)
    noise_rng = np.random.default_rng([seed, 1])
    env.reset(seed=int(rng.integers(2**31 - 1)))
    controller.reset()
    commands, actions, observations = [], [], []
    for _ in range(transitions):
        command = np.asarray(controller.commands(env.task.state()), dtype=np.float64)
        action = commands_to_action(command, env.task.vehicle_spec)
        commands.append(command.ravel())
        noise = noise_rng.normal(0.0, train.demo_action_noise_std, action.shape)
        action = np.clip(action + noise, -1.0, 1.0).astype(action.dtype)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        if terminated or truncated:
            env.reset(seed=int(rng.integers(2**31 - 1)))
            controller.reset()
    np.savez(
        out, commands=np.array(commands), actions=np.array(actions), obs=np.array(observations)
    )


def compare(a_path: str, b_path: str) -> None:
    a, b = np.load(a_path), np.load(b_path)
    for name in ("commands", "actions", "obs"):
        x, y = a[name], b[name]
        rows = np.flatnonzero((x != y).reshape(len(x), -1).any(axis=1))
        first = f", first at step {rows[0]}, largest {np.abs(x - y).max():.3g}" if len(rows) else ""
        print(f"{name} ({x.dtype}): {len(rows)} of {len(x)} steps differ{first}")


if __name__ == "__main__":
    if sys.argv[1] == "--compare":
        compare(sys.argv[2], sys.argv[3])
    else:
        record(sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4])
