"""What a bit-exact resume needs beyond SB3's ``model.zip`` and replay buffer: every random
generator the run draws from and the training envs' running episodes.

An env's mid-episode state holds MuJoCo handles, so it is not pickled; it is rebuilt instead. A
siege episode is a function of its scenario seed and the actions since its reset (the task
derives every random draw from the seed, :mod:`siege_mj.task.task`), so :class:`EpisodeLog`
records the two and :func:`restore_envs` replays them, then checks that the replayed observation
equals the one SB3 holds, bit for bit (docs/decisions.md, "Training runs").
"""

from __future__ import annotations

import random
import time
from typing import Any

import gymnasium as gym
import numpy as np

from siege_mj.training.checkpoints import CheckpointError


class EpisodeLog(gym.Wrapper):
    """Records the running episode's scenario seed and every action since its reset."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.episode_seed: int | None = None
        self.actions: list[np.ndarray] = []

    def reset(self, **kwargs: Any) -> Any:
        result = self.env.reset(**kwargs)
        self.episode_seed = int(self.env.unwrapped.task.seed)
        self.actions = []
        return result

    def step(self, action: Any) -> Any:
        self.actions.append(np.array(action, copy=True))
        return self.env.step(action)

    def replay(self, episode_seed: int, actions: list[np.ndarray]) -> np.ndarray:
        """Play scenario ``episode_seed`` with ``actions``; returns the last observation."""
        base = self.env.unwrapped
        rng_state = base.np_random.bit_generator.state  # the reset below must not reseed it
        obs, _ = base.reset(seed=episode_seed)
        base.np_random.bit_generator.state = rng_state
        for action in actions:
            obs = base.step(action)[0]
        self.episode_seed, self.actions = episode_seed, [np.array(a, copy=True) for a in actions]
        return obs


def _episode_log(env: gym.Env) -> EpisodeLog:
    while not isinstance(env, EpisodeLog):
        if not hasattr(env, "env"):
            raise CheckpointError("the training env has no EpisodeLog wrapper: cannot snapshot it")
        env = env.env
    return env


def snapshot_envs(vec_env: Any) -> dict[str, Any]:
    """The DummyVecEnv's pending seeds and, per env, its generator, episode and Monitor state."""
    envs = []
    for env in vec_env.envs:  # Monitor(EpisodeLog(SiegeEnv))
        log = _episode_log(env)
        envs.append(
            {
                "np_random": env.unwrapped.np_random.bit_generator.state,
                "episode_seed": log.episode_seed,
                "actions": [a.copy() for a in log.actions],
                "monitor": {
                    "rewards": list(env.rewards),
                    "needs_reset": env.needs_reset,
                    "episode_returns": list(env.episode_returns),
                    "episode_lengths": list(env.episode_lengths),
                    "episode_times": list(env.episode_times),
                    "total_steps": env.total_steps,
                    "elapsed_s": time.time() - env.t_start,
                },
            }
        )
    return {"seeds": list(vec_env._seeds), "options": list(vec_env._options), "envs": envs}


def restore_envs(vec_env: Any, snapshot: dict[str, Any], last_obs: np.ndarray) -> None:
    """Rebuild every env's running episode from ``snapshot`` (see :func:`snapshot_envs`)."""
    if len(snapshot["envs"]) != len(vec_env.envs):
        raise CheckpointError(
            f"the checkpoint holds {len(snapshot['envs'])} envs, the run has {len(vec_env.envs)}"
        )
    vec_env._seeds, vec_env._options = list(snapshot["seeds"]), list(snapshot["options"])
    for i, (env, saved) in enumerate(zip(vec_env.envs, snapshot["envs"], strict=True)):
        env.unwrapped.np_random.bit_generator.state = saved["np_random"]
        obs = _episode_log(env).replay(saved["episode_seed"], saved["actions"])
        if not np.array_equal(obs, last_obs[i]):
            raise CheckpointError(
                f"env {i}: replaying its episode did not reproduce the checkpoint's observation"
            )
        monitor = saved["monitor"]
        for key in ("rewards", "episode_returns", "episode_lengths", "episode_times"):
            setattr(env, key, list(monitor[key]))
        env.needs_reset, env.total_steps = monitor["needs_reset"], monitor["total_steps"]
        env.t_start = time.time() - monitor["elapsed_s"]  # the t column continues


def snapshot_rngs(model: Any, generators: dict[str, np.random.Generator]) -> dict[str, Any]:
    """Python's, numpy's global and torch's generators, the model's action space (SB3's random
    actions before ``learning_starts``) and the run's own ``generators``."""
    import torch

    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        "action_space": model.action_space.np_random.bit_generator.state,
        "generators": {name: g.bit_generator.state for name, g in generators.items()},
    }


def restore_rngs(
    model: Any, generators: dict[str, np.random.Generator], saved: dict[str, Any]
) -> None:
    """Set every generator of :func:`snapshot_rngs` back (after loading: SB3's load reseeds)."""
    import torch

    random.setstate(saved["python"])
    np.random.set_state(saved["numpy"])
    torch.set_rng_state(saved["torch"])
    model.action_space.np_random.bit_generator.state = saved["action_space"]
    missing = sorted(set(generators) - set(saved["generators"]))
    if missing:
        raise CheckpointError(f"the checkpoint has no state for the generator(s) {missing}")
    for name, generator in generators.items():
        generator.bit_generator.state = saved["generators"][name]
