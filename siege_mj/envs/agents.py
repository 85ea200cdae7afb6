"""Parameter sharing on batched worlds: every pursuer of every world as one env of an SB3 ``VecEnv``.

``SiegeAgentVecEnv(n_worlds, ...)`` steps ``n_worlds`` batched worlds (:class:`WorldRunner`, same
seeding and same-step autoreset as :func:`~siege_mj.envs.vector.SiegeVecEnv`) and presents them as
``n_worlds * n`` single-agent envs, env ``w * n + i`` being pursuer i of world w. Each sees its ego
observation (:func:`siege_mj.task.observation.ego_observations`), acts with its own (v, ω) in
[-1, 1]², and is rewarded with its individual term plus the shared cooperative one (the
PettingZoo env's per-agent reward). When a world's episode ends, its n envs are done together, each
info carrying ``terminal_observation`` and ``TimeLimit.truncated``. Any SB3 algorithm then trains
one shared policy for all pursuers (IPPO-style for PPO); SuperSuit does the same for any
PettingZoo env, one world at a time.

With ``privileged=True`` each observation is the ego observation of the measured state followed by
that of the true state (the same under no pose noise): the actor reads the first half, a critic
with privileged information (``mappo``'s) the second.

``MixedTeamVecEnv(team_sizes, n_worlds, ...)`` puts agent envs of several team sizes into one
``VecEnv``: every observation is padded with all-zero teammate blocks to the largest team's size,
which :class:`~siege_mj.policies.ego_set.EgoSetEncoder` ignores, so one policy trains on all of
them in one batch.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.envs.vector import _flat_vec_env, _sb3_vec_env_class
from siege_mj.task.observation import ego_observation_bounds, ego_observations_of


def _ego_rows(worlds: Any, world_ids: Any, privileged: bool = False) -> np.ndarray:
    rows = [ego_observations_of(worlds.state(int(w))) for w in world_ids]
    if privileged:
        noisy = worlds.measured_poses is not worlds.poses  # else both halves are the same
        rows = [
            np.concatenate(
                [row, ego_observations_of(worlds.state(int(w), measured=False)) if noisy else row],
                1,
            )
            for row, w in zip(rows, world_ids, strict=True)
        ]
    return np.concatenate(rows)


def SiegeAgentVecEnv(
    n_worlds: int,
    backend: str = "kinematic",
    task: TaskConfig | None = None,
    nthread: int | None = None,
    seed: int = 0,
    privileged: bool = False,
) -> Any:
    """An SB3 ``VecEnv`` of ``n_worlds`` batched worlds x n pursuers (see the module docstring)."""
    from stable_baselines3.common.vec_env import VecEnv

    base = _sb3_vec_env_class()

    class _AgentVecEnv(base):  # type: ignore[misc, valid-type]
        def __init__(self) -> None:
            super().__init__(n_worlds, backend, task, nthread, seed)
            self.n = self.config.n_pursuers
            low, high = ego_observation_bounds(self.n)
            if privileged:
                low, high = np.tile(low, 2), np.tile(high, 2)
            # SB3's bookkeeping (reset infos, seeds, options) is per env: W * n of them.
            VecEnv.__init__(
                self,
                self.runner.n_worlds * self.n,
                gym.spaces.Box(low, high, dtype=np.float32),
                gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
            )
            self._seeds = seed  # the worlds' first seed, as in SiegeVecEnv

        def _all_ego(self) -> np.ndarray:
            return _ego_rows(self.worlds, range(self.runner.n_worlds), privileged)

        def reset(self) -> np.ndarray:
            super().reset()
            # SB3's bookkeeping left one None per agent env: later resets seed nothing, per world
            self._seeds = None
            return self._all_ego()

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
            assert self._actions is not None, "step_async first"
            runner, n = self.runner, self.n
            flat = np.asarray(self._actions, dtype=float).reshape(runner.n_worlds, 2 * n)
            _, _, terminated, truncated, ended, _ = runner.step(flat)
            j = self.worlds.judgement
            rewards = (j.individual + j.cooperative[:, None]).reshape(-1).astype(np.float32)
            infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
            if ended.size:
                # before the restart replaces the states
                final = _ego_rows(self.worlds, ended, privileged)
                for k, world in enumerate(ended.tolist()):
                    cut = bool(truncated[world] and not terminated[world])
                    outcome = self.worlds.outcome(world)
                    for i in range(n):
                        infos[world * n + i] = {
                            "terminal_observation": final[k * n + i],
                            "TimeLimit.truncated": cut,
                            "is_success": outcome == "captured",
                            "outcome": outcome,
                        }
            runner.restart(ended)
            dones = np.repeat(terminated | truncated, n)
            return self._all_ego(), rewards, dones, infos

    _AgentVecEnv.__name__ = _AgentVecEnv.__qualname__ = "SiegeAgentVecEnv"
    return _AgentVecEnv()


def pad_ego(observations: np.ndarray, size: int, halves: int = 1) -> np.ndarray:
    """Ego observations (rows) padded with zeros (empty teammate blocks) to ``size`` values; with
    ``halves=2`` (privileged rows) each half is padded to ``size``."""
    out = np.zeros((len(observations), halves * size), dtype=np.float32)
    width = observations.shape[1] // halves
    for h in range(halves):
        out[:, h * size : h * size + width] = observations[:, h * width : (h + 1) * width]
    return out


def MixedTeamVecEnv(
    team_sizes: tuple[int, ...],
    n_worlds: int,
    backend: str = "kinematic",
    task: TaskConfig | None = None,
    nthread: int | None = None,
    seed: int = 0,
    privileged: bool = False,
) -> Any:
    """One SB3 ``VecEnv`` of :func:`SiegeAgentVecEnv` envs, ``n_worlds`` worlds of each team size
    (the k-th size's worlds seeded from ``seed + 100_000 k``), observations padded to the largest.
    Env indices run through the first size's agents, then the next size's."""
    import dataclasses

    task = task or TaskConfig()
    parts = [
        SiegeAgentVecEnv(
            n_worlds,
            backend,
            dataclasses.replace(task, n_pursuers=n),
            nthread,
            seed + 100_000 * k,
            privileged,
        )
        for k, n in enumerate(team_sizes)
    ]
    halves = 2 if privileged else 1
    size = max(p.observation_space.shape[0] for p in parts) // halves
    bounds = tuple(np.tile(b, halves) for b in ego_observation_bounds(max(team_sizes)))
    starts = np.cumsum([0] + [p.num_envs for p in parts])

    class _MixedTeamVecEnv(_flat_vec_env()):  # type: ignore[misc]
        def __init__(self) -> None:
            self.num_envs = int(starts[-1])
            self.parts = parts
            super().__init__(
                self.num_envs,
                gym.spaces.Box(*bounds, dtype=np.float32),
                gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
            )

        def reset(self) -> np.ndarray:
            return np.concatenate([pad_ego(p.reset(), size, halves) for p in parts])

        def seed(self, seed: int | None = None) -> list[int | None]:
            return [
                s
                for k, p in enumerate(parts)
                for s in p.seed(None if seed is None else seed + 100_000 * k)
            ]

        def step_async(self, actions: np.ndarray) -> None:
            for k, p in enumerate(parts):
                p.step_async(actions[starts[k] : starts[k + 1]])

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
            observations, rewards, dones, infos = [], [], [], []
            for p in parts:
                o, r, d, i = p.step_wait()
                observations.append(pad_ego(o, size, halves))
                rewards.append(r)
                dones.append(d)
                for info in i:
                    if "terminal_observation" in info:
                        info["terminal_observation"] = pad_ego(
                            info["terminal_observation"][None], size, halves
                        )[0]
                infos += i
            return (
                np.concatenate(observations),
                np.concatenate(rewards),
                np.concatenate(dones),
                infos,
            )

        def close(self) -> None:
            for p in parts:
                p.close()

    _MixedTeamVecEnv.__name__ = _MixedTeamVecEnv.__qualname__ = "MixedTeamVecEnv"
    return _MixedTeamVecEnv()


def TeamWorldVecEnv(
    team_sizes: tuple[int, ...],
    n_worlds: int,
    backend: str = "kinematic",
    task: TaskConfig | None = None,
    nthread: int | None = None,
    seed: int = 0,
) -> Any:
    """One SB3 ``VecEnv`` env per world, ``n_worlds`` worlds of each team size, for a centralized
    critic: the observation is every pursuer's ego observation (padded to the largest team's size)
    stacked, absent pursuers as all-zero rows, ``(n_max * size,)``; the action is every pursuer's
    (v, ω), ``(2 n_max,)``, of which a world of n uses the first 2n; the reward is the mean over its
    pursuers of their individual plus the cooperative term. It steps the worlds of
    :func:`MixedTeamVecEnv`, seeded the same way."""
    agents = MixedTeamVecEnv(team_sizes, n_worlds, backend, task, nthread, seed)
    n_max = max(team_sizes)
    size = agents.observation_space.shape[0]
    # agent rows of each world, in MixedTeamVecEnv's order
    starts = np.cumsum([0] + [n_worlds * n for n in team_sizes])
    members = [
        (int(start) + w * n, n)
        for start, n in zip(starts, team_sizes, strict=False)
        for w in range(n_worlds)
    ]
    low, high = ego_observation_bounds(n_max)

    class _TeamWorldVecEnv(_flat_vec_env()):  # type: ignore[misc]
        def __init__(self) -> None:
            self.num_envs = len(members)
            self.agents = agents
            super().__init__(
                self.num_envs,
                gym.spaces.Box(np.tile(low, n_max), np.tile(high, n_max), dtype=np.float32),
                gym.spaces.Box(-1.0, 1.0, shape=(2 * n_max,), dtype=np.float32),
            )

        def _stack(self, rows: np.ndarray) -> np.ndarray:
            out = np.zeros((self.num_envs, n_max, size), dtype=np.float32)
            for w, (first, n) in enumerate(members):
                out[w, :n] = rows[first : first + n]
            return out.reshape(self.num_envs, -1)

        def reset(self) -> np.ndarray:
            return self._stack(agents.reset())

        def seed(self, seed: int | None = None) -> list[int | None]:
            agents.seed(seed)
            return [None] * self.num_envs

        def step_async(self, actions: np.ndarray) -> None:
            per_agent = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, n_max, 2)
            agents.step_async(
                np.concatenate([per_agent[w, :n] for w, (_, n) in enumerate(members)])
            )

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
            rows, rewards, dones, infos = agents.step_wait()
            world_infos: list[dict[str, Any]] = []
            for first, n in members:
                info = dict(infos[first])
                if "terminal_observation" in info:
                    final = np.zeros((n_max, size), dtype=np.float32)
                    final[:n] = [infos[first + i]["terminal_observation"] for i in range(n)]
                    info["terminal_observation"] = final.reshape(-1)
                world_infos.append(info)
            team_rewards = np.array([rewards[f : f + n].mean() for f, n in members], np.float32)
            world_dones = np.array([dones[first] for first, _ in members])
            return self._stack(rows), team_rewards, world_dones, world_infos

        def close(self) -> None:
            agents.close()

    _TeamWorldVecEnv.__name__ = _TeamWorldVecEnv.__qualname__ = "TeamWorldVecEnv"
    return _TeamWorldVecEnv()
