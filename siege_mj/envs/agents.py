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
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.envs.vector import _sb3_vec_env_class
from siege_mj.task.observation import ego_observation_bounds, ego_observations_of


def _ego_rows(worlds: Any, world_ids: Any) -> np.ndarray:
    return np.concatenate([ego_observations_of(worlds.state(int(w))) for w in world_ids])


def SiegeAgentVecEnv(
    n_worlds: int,
    backend: str = "kinematic",
    task: TaskConfig | None = None,
    nthread: int | None = None,
    seed: int = 0,
) -> Any:
    """An SB3 ``VecEnv`` of ``n_worlds`` batched worlds x n pursuers (see the module docstring)."""
    from stable_baselines3.common.vec_env import VecEnv

    base = _sb3_vec_env_class()

    class _AgentVecEnv(base):  # type: ignore[misc, valid-type]
        def __init__(self) -> None:
            super().__init__(n_worlds, backend, task, nthread, seed)
            self.n = self.config.n_pursuers
            low, high = ego_observation_bounds(self.n)
            # SB3's bookkeeping (reset infos, seeds, options) is per env: W * n of them.
            VecEnv.__init__(
                self,
                self.runner.n_worlds * self.n,
                gym.spaces.Box(low, high, dtype=np.float32),
                gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
            )
            self._seeds = seed  # the worlds' first seed, as in SiegeVecEnv

        def _all_ego(self) -> np.ndarray:
            return _ego_rows(self.worlds, range(self.runner.n_worlds))

        def reset(self) -> np.ndarray:
            super().reset()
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
                final = _ego_rows(self.worlds, ended)  # before the restart replaces the states
                for k, world in enumerate(ended.tolist()):
                    cut = bool(truncated[world] and not terminated[world])
                    success = self.worlds.outcome(world) == "captured"
                    for i in range(n):
                        infos[world * n + i] = {
                            "terminal_observation": final[k * n + i],
                            "TimeLimit.truncated": cut,
                            "is_success": success,
                        }
            runner.restart(ended)
            dones = np.repeat(terminated | truncated, n)
            return self._all_ego(), rewards, dones, infos

    _AgentVecEnv.__name__ = _AgentVecEnv.__qualname__ = "SiegeAgentVecEnv"
    return _AgentVecEnv()
