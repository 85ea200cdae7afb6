"""Fingerprints of every per-step output of the task, to show a refactor changed no behaviour.

For each configuration (3 rewards × 2 collision credits × 3 observations × n = 3, 5 on the
kinematic twin; pose noise; a mid-run ``set_config`` of the capture band and reward weights; two
MuJoCo ones; ``observe_worlds``) it plays seeded random commands in a few worlds, resetting each
world as its episode ends, and hashes the observations, rewards, reward terms and weights,
individual and cooperative splits, outcomes, the shaped reward's potential, every info dict and
every episode's metrics. Run it before and after a change and compare the outputs line by line
(it runs on the code of 31113fd too: ``PYTHONPATH=<old checkout> python ...``).

    python benchmarks/task_fingerprint.py > results/task/fingerprint.txt
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json

import numpy as np

from siege_mj.config import CaptureConfig, RewardConfig, TaskConfig
from siege_mj.task import suite
from siege_mj.task.observation import observation_parts, observe_worlds
from siege_mj.task.worlds import SiegeWorlds


def fingerprint(task: TaskConfig, backend: str, n_worlds: int, steps: int,
                switch: TaskConfig | None = None) -> str:  # fmt: skip
    """The first 16 hex digits of the sha256 of every output of ``steps`` steps."""
    digest = hashlib.sha256()
    worlds = SiegeWorlds(task, backend, n_worlds)
    rng = np.random.default_rng(1)
    worlds.reset(np.arange(n_worlds), list(range(n_worlds)))
    next_seed = n_worlds
    digest.update(worlds.observations.tobytes())
    for t in range(steps):
        if switch is not None and t == steps // 2:
            worlds.set_config(switch)
        shape = (n_worlds, task.n_pursuers)
        worlds.step(np.stack([rng.uniform(0, 0.5, shape), rng.uniform(-2, 2, shape)], -1))
        j = worlds.judgement
        named = len(worlds.info(0)["reward_terms"])
        outputs = [worlds.observations, j.reward, j.terms[:, :named], j.weights[:, :named],
                   j.individual, j.cooperative, j.outcome]  # fmt: skip
        if worlds.config.reward.kind == "shaped":
            # the shaped potential; 31113fd and before called it previous_dense
            outputs.append(getattr(worlds, "reward_state", getattr(worlds, "previous_dense", None)))
        for array in outputs:
            digest.update(np.ascontiguousarray(array).tobytes())
        for w in range(n_worlds):
            digest.update(json.dumps(worlds.info(w), sort_keys=True, default=str).encode())
        ended = np.flatnonzero(worlds.ended)
        if len(ended):
            for w in ended:
                metrics = worlds.episode_metrics(w)
                digest.update(json.dumps(metrics, sort_keys=True, default=str).encode())
            worlds.reset(ended, list(range(next_seed, next_seed + len(ended))))
            next_seed += len(ended)
            digest.update(worlds.observations.tobytes())
    return digest.hexdigest()[:16]


def main() -> None:
    kinds = ("paper", "shaped", "traditional"), ("team", "involved")
    for kind, credit, observation in itertools.product(
        *kinds, ("paper", "paper_bearing", "relative")
    ):
        for n in (3, 5):
            unit = "degrees" if observation == "paper" else "radians"
            reward = RewardConfig(kind=kind, collision_credit=credit, angle_unit=unit)
            task = TaskConfig(n_pursuers=n, observation=observation, reward=reward)
            print(f"{kind}-{credit}-{observation}-n{n}", fingerprint(task, "kinematic", 6, 400))
    noisy = dataclasses.replace(suite.get("NoisySensing").task, reward=RewardConfig(kind="shaped"))
    print("noisy", fingerprint(noisy, "kinematic", 6, 400))
    for kind in ("paper", "shaped"):
        later = TaskConfig(
            capture=CaptureConfig(d_max_m=0.9, angle_tol_deg=30.0),
            reward=RewardConfig(kind=kind, distance_weight=0.7, capture_reward=20.0),
        )
        print(f"switch-{kind}", fingerprint(TaskConfig(reward=RewardConfig(kind=kind)),
                                            "kinematic", 4, 300, switch=later))  # fmt: skip
    shaped = RewardConfig(kind="shaped", collision_credit="involved")
    print("mujoco-shaped-relative",
          fingerprint(TaskConfig(observation="relative", reward=shaped), "mujoco", 3, 200))  # fmt: skip
    print("mujoco-paper", fingerprint(TaskConfig(), "mujoco", 2, 200))
    draws = np.random.default_rng(3)
    target, pursuers = draws.normal(size=(5, 3)), draws.normal(size=(5, 4, 3))
    speeds = draws.normal(size=5), draws.normal(size=(5, 4))
    for kind in ("paper", "paper_bearing", "relative"):
        vectors = observe_worlds(kind, target, pursuers, *speeds)
        digest = hashlib.sha256(vectors.tobytes()).hexdigest()[:16]
        print(f"observe_worlds-{kind}", digest, observation_parts(kind, 4))


if __name__ == "__main__":
    main()
