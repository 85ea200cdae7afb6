"""The siege task as a PettingZoo environment, version 1, in PettingZoo's module convention:
``parallel_env()``, ``env()`` (AEC, order-enforcing) and ``raw_env()`` (AEC, unwrapped)::

    from siege_mj.envs import siege_v1
    env = siege_v1.parallel_env(n_pursuers=4, agent_observation="ego")

What changed from :class:`~siege_mj.envs.pettingzoo_env.SiegeParallelEnv` (``siege_mj.parallel_env``,
kept as it was):

- agents are ``pursuer_0 .. pursuer_{n-1}`` (PettingZoo's naming, which TorchRL groups by);
- infos are flat (:mod:`siege_mj.envs.infos`): the same keys at reset and every step, numbers and
  fixed-shape arrays only, ``TimeLimit.truncated`` at a timeout (SuperSuit's SB3 path keeps only
  ``dones``), the episode metrics as ``siege_*`` keys, plus ``team_reward``;
- ``max_cycles``: the episode's step limit (default the task's ``max_steps``);
- per-agent observations for every ``observation`` variant (``agent_observation="rolled"``: the
  global vector computed with the pursuers in cyclic order from the agent, plus its own bearing
  for ``paper``), or ``agent_observation="ego"``: the target and the teammates in the agent's own
  frame, the teammates as a set of equal blocks (:func:`siege_mj.task.observation.ego_observations`),
  so that one network runs at any team size;
- ``render_mode="human"`` shows frames in a matplotlib window where a display exists; on a machine
  without one it warns once and draws nothing (``rgb_array`` works everywhere).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pettingzoo.utils import conversions, wrappers

from siege_mj.config import TaskConfig
from siege_mj.envs.infos import flat_info
from siege_mj.envs.pettingzoo_env import SiegeParallelEnv
from siege_mj.sim.rendering import HumanWindow
from siege_mj.task.observation import (
    ego_observation_bounds,
    ego_observations_of,
    observation_bounds,
    observation_size,
)
from siege_mj.task.task import SiegeState

AGENT_OBSERVATIONS = ("rolled", "ego")


class SiegeParallelEnvV1(SiegeParallelEnv):
    """``siege_v1.parallel_env``: see the module docstring; rewards, actions, seeding and the
    episode end are those of :class:`SiegeParallelEnv`."""

    metadata: ClassVar[dict[str, Any]] = {
        **SiegeParallelEnv.metadata,
        "name": "siege_mj_v1",
        "render_modes": ["human", "rgb_array"],
    }

    def __init__(
        self,
        backend: str = "mujoco",
        task: TaskConfig | None = None,
        render_mode: str | None = None,
        agent_observation: str = "rolled",
        max_cycles: int | None = None,
        **overrides: Any,
    ) -> None:
        if agent_observation not in AGENT_OBSERVATIONS:
            raise ValueError(
                f"agent_observation must be one of {AGENT_OBSERVATIONS}, got {agent_observation!r}"
            )
        self.agent_observation_kind = agent_observation
        if max_cycles is not None:
            if isinstance(max_cycles, bool) or not isinstance(max_cycles, int) or max_cycles < 1:
                raise ValueError(f"max_cycles must be an integer >= 1, got {max_cycles!r}")
            overrides = {**overrides, "max_steps": max_cycles}
        super().__init__(backend, task, render_mode, **overrides)  # checks render_mode
        self._window = (
            HumanWindow(self.task, self.metadata["render_fps"]) if render_mode == "human" else None
        )
        self.reward_term_names = self.task.worlds.reward.term_names

    @staticmethod
    def agent_name(index: int) -> str:
        return f"pursuer_{index}"

    def _agent_observation_bounds(self, config: TaskConfig) -> tuple[np.ndarray, np.ndarray]:
        if self.agent_observation_kind == "ego":
            return ego_observation_bounds(self.n)
        # The global vector computed with the pursuers in cyclic order from the agent; eq. (12)
        # has no direction to the target, so "paper" gets the agent's own bearing from
        # "paper_bearing".
        self._rolled_kind = "paper_bearing" if config.observation == "paper" else config.observation
        low, high = observation_bounds(self._rolled_kind, self.n)
        self._agent_obs_size = (
            observation_size("paper", self.n) + 2 if config.observation == "paper" else low.size
        )
        return low[: self._agent_obs_size], high[: self._agent_obs_size]

    def agent_observation(self, agent: str, state: SiegeState | None = None) -> np.ndarray:
        if self.agent_observation_kind == "ego":
            return ego_observations_of(state or self.task.state())[self._index[agent]]
        return super().agent_observation(agent, state)

    def _observations(self) -> dict[str, np.ndarray]:
        state = self.task.state()
        if self.agent_observation_kind == "ego":
            rows = ego_observations_of(state)
            return {agent: rows[i] for i, agent in enumerate(self.possible_agents)}
        return {agent: self.agent_observation(agent, state) for agent in self.possible_agents}

    def _reset_info(self, info: dict[str, Any]) -> dict[str, Any]:
        return {**flat_info(self.task.worlds, 0, at_reset=True), "team_reward": 0.0}

    def _step_info(self, result: Any) -> dict[str, Any]:
        return {
            **flat_info(self.task.worlds, 0, at_reset=False),
            "team_reward": float(result.reward),
        }

    def close(self) -> None:
        super().close()
        if self._window is not None:
            self._window.close()

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the frame; ``human``: the frame shown in a window (None returned)."""
        if self.render_mode == "rgb_array":
            return self._renderer.render()
        if self._window is not None:
            self._window.show()
        return None


def parallel_env(**kwargs: Any) -> SiegeParallelEnvV1:
    """The ``ParallelEnv`` (keyword arguments: backend, task, render_mode, agent_observation,
    max_cycles and task options such as ``n_pursuers=4``)."""
    return SiegeParallelEnvV1(**kwargs)


def raw_env(**kwargs: Any) -> Any:
    """The AEC form of :func:`parallel_env`, with no wrapper."""
    return conversions.parallel_to_aec_wrapper(parallel_env(**kwargs))


def env(**kwargs: Any) -> Any:
    """The AEC env, order-enforcing (PettingZoo's ``env()``)."""
    return wrappers.OrderEnforcingWrapper(raw_env(**kwargs))
