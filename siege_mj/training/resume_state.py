"""What a bit-exact resume needs beyond SB3's ``model.zip`` and replay buffer: every random
generator the run draws from and the training envs' running episodes.

An env's mid-episode state holds MuJoCo handles, so it is not pickled; it is rebuilt instead. A
siege episode is a function of its scenario seed and the actions since its reset (the task
derives every random draw from the seed, :mod:`siege_mj.task.task`), so :class:`EpisodeLog`
records the two and :func:`restore_envs` replays them, then checks that the replayed observation
equals the one SB3 holds, bit for bit (docs/decisions.md, "Training runs"). Batched worlds
(``n_envs > 1``: one :func:`~siege_mj.envs.vector.SiegeVecEnv`) get the same treatment per world
through :class:`WorldLog` (docs/decisions.md, "Training on batched worlds").
"""

from __future__ import annotations

import dataclasses
import functools
import random
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from siege_mj.training.checkpoints import CheckpointError


@functools.cache
def _world_log_class() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class _WorldLog(VecEnvWrapper):
        """Records, per world of a ``SiegeVecEnv``, the running episode's scenario seed and every
        action since its reset (SB3's ``VecMonitor`` goes around it); forwards the curriculum's
        ``env_method("set_capture", capture)`` to the worlds, which have no per-world env objects."""

        def __init__(self, venv: Any) -> None:
            super().__init__(venv)
            self.episode_seeds = np.full(self.num_envs, -1, dtype=np.int64)
            self.actions: list[list[np.ndarray]] = [[] for _ in range(self.num_envs)]
            self._pending: np.ndarray | None = None

        @property
        def worlds(self) -> Any:
            return self.venv.worlds

        def reset(self) -> Any:
            observations = self.venv.reset()
            self.episode_seeds = self.worlds.seeds.copy()
            self.actions = [[] for _ in range(self.num_envs)]
            return observations

        def step_async(self, actions: np.ndarray) -> None:
            self._pending = np.array(actions, copy=True)
            self.venv.step_async(actions)

        def step_wait(self) -> Any:
            observations, rewards, dones, infos = self.venv.step_wait()
            assert self._pending is not None
            for world, done in enumerate(dones.tolist()):
                if done:  # same-step autoreset: the world already runs its next episode
                    self.episode_seeds[world] = self.worlds.seeds[world]
                    self.actions[world] = []
                else:
                    self.actions[world].append(self._pending[world])
            return observations, rewards, dones, infos

        def set_capture(self, capture: Any) -> None:
            """Change every world's capture condition from the next step on (``SiegeEnv``'s)."""
            venv = self.venv
            venv.config = dataclasses.replace(venv.config, capture=capture)
            venv.runner.config = venv.config
            self.worlds.set_config(venv.config)

        def env_method(
            self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any
        ) -> list[Any]:
            if method_name == "set_capture":
                self.set_capture(*args, **kwargs)
                return [None] * self.num_envs
            return self.venv.env_method(method_name, *args, indices=indices, **kwargs)

        def replay(self, episode_seeds: np.ndarray, actions: list[np.ndarray]) -> np.ndarray:
            """Play world w's scenario ``episode_seeds[w]`` with ``actions[w]`` ((k_w, 2n)) in
            every world at once, a world inactive once its actions run out; returns the worlds'
            observations. The worlds' episode-seed generators are left as they were."""
            from siege_mj.sim.dynamics import vehicle_dynamics

            worlds, config = self.worlds, self.venv.config
            dynamics = vehicle_dynamics(config.vehicle)
            worlds.reset(np.arange(self.num_envs), episode_seeds)
            lengths = np.array([len(a) for a in actions])
            rows = np.zeros((self.num_envs, self.action_space.shape[0]), dtype=np.float32)
            for t in range(int(lengths.max(initial=0))):
                active = lengths > t
                for world in np.flatnonzero(active).tolist():
                    rows[world] = actions[world][t]
                commands = dynamics.actions_to_commands(rows, config.n_pursuers, worlds=True)
                worlds.step(commands, active=active)
            self.episode_seeds = np.array(episode_seeds, dtype=np.int64)
            self.actions = [[row.copy() for row in a] for a in actions]
            return worlds.observations.copy()

    _WorldLog.__name__ = _WorldLog.__qualname__ = "WorldLog"
    return _WorldLog


def WorldLog(venv: Any) -> Any:
    """A ``SiegeVecEnv`` whose worlds' running episodes can be snapshot and replayed."""
    return _world_log_class()(venv)


def find_world_log(vec_env: Any) -> Any | None:
    """The :func:`WorldLog` inside ``vec_env``'s wrappers, None for a DummyVecEnv of single envs."""
    while vec_env is not None:
        if isinstance(vec_env, _world_log_class()):
            return vec_env
        vec_env = getattr(vec_env, "__dict__", {}).get("venv")  # no VecEnvWrapper.__getattr__
    return None


def monitor_rows(vec_env: Any) -> dict[str, int]:
    """Episodes written so far to each monitor CSV of the training env (file name: rows)."""
    rows: dict[str, int] = {}
    if vec_env is None:
        return rows
    if find_world_log(vec_env) is not None:  # VecMonitor(WorldLog(SiegeVecEnv))
        if vec_env.results_writer is not None:
            name = Path(vec_env.results_writer.file_handler.name).name
            rows[name] = int(vec_env.episode_count)
        return rows
    for env in vec_env.envs:  # Monitor(EpisodeLog(SiegeEnv))
        if env.results_writer is not None:
            rows[Path(env.results_writer.file_handler.name).name] = len(env.episode_returns)
    return rows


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
    """The DummyVecEnv's pending seeds and, per env, its generator, episode and Monitor state
    (batched worlds: :func:`snapshot_worlds`)."""
    if find_world_log(vec_env) is not None:
        return snapshot_worlds(vec_env)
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
    if ("worlds" in snapshot) != (find_world_log(vec_env) is not None):
        raise CheckpointError("the checkpoint's envs and the run's differ (batched worlds or not)")
    if "worlds" in snapshot:
        restore_worlds(vec_env, snapshot, last_obs)
        return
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


def snapshot_worlds(vec_env: Any) -> dict[str, Any]:
    """``VecMonitor(WorldLog(SiegeVecEnv))``: its pending seeds, each world's episode-seed
    generator, running episode (seed, (k, 2n) actions) and the VecMonitor's counters."""
    log = find_world_log(vec_env)
    base = log.venv
    return {
        "worlds": {
            "seeds": base._seeds,
            "options": list(base._options),
            "rngs": [rng.bit_generator.state for rng in base.runner.rngs],
            "episode_seeds": log.episode_seeds.tolist(),
            "actions": [
                np.array(a, dtype=np.float32).reshape(len(a), base.action_space.shape[0])
                for a in log.actions
            ],
        },
        "monitor": {
            "episode_returns": vec_env.episode_returns.copy(),
            "episode_lengths": vec_env.episode_lengths.copy(),
            "episode_count": int(vec_env.episode_count),
            "elapsed_s": time.time() - vec_env.t_start,
        },
    }


def restore_worlds(vec_env: Any, snapshot: dict[str, Any], last_obs: np.ndarray) -> None:
    """Replay every world's running episode (:func:`snapshot_worlds`) and check each world's
    observation against the one SB3 holds, bit for bit."""
    log = find_world_log(vec_env)
    base, saved = log.venv, snapshot["worlds"]
    if len(saved["episode_seeds"]) != base.num_envs:
        raise CheckpointError(
            f"the checkpoint holds {len(saved['episode_seeds'])} worlds, the run has {base.num_envs}"
        )
    observations = log.replay(np.array(saved["episode_seeds"]), list(saved["actions"]))
    for world in range(base.num_envs):
        if not np.array_equal(observations[world], last_obs[world]):
            raise CheckpointError(
                f"world {world}: replaying its episode did not reproduce the checkpoint's observation"
            )
    for rng, state in zip(base.runner.rngs, saved["rngs"], strict=True):
        rng.bit_generator.state = state
    base._seeds, base._options = saved["seeds"], list(saved["options"])
    monitor = snapshot["monitor"]
    vec_env.episode_returns = monitor["episode_returns"].copy()
    vec_env.episode_lengths = monitor["episode_lengths"].copy()
    vec_env.episode_count = monitor["episode_count"]
    vec_env.t_start = time.time() - monitor["elapsed_s"]  # the t column continues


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
