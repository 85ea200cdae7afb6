"""PettingZoo ``ParallelEnv`` of the siege task: one agent per pursuer (``siege_mj.parallel_env``).

The environment is a thin layer over :class:`siege_mj.task.task.SiegeTask`, the same core the Gymnasium
env uses, so physics, evader, terminations and reward are identical; only the per-agent split of
actions, observations and rewards lives here.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from siege_mj.config import TaskConfig
from siege_mj.envs.access import TaskAccess
from siege_mj.sim.rendering import TaskFrameRenderer
from siege_mj.sim.scene import pursuer_name
from siege_mj.task.observation import observation_bounds, observation_size, observe
from siege_mj.task.task import SiegeState
from siege_mj.task.worlds import check_reset_seed


class SiegeParallelEnv(TaskAccess, ParallelEnv):
    """n pursuer agents ``pursuer0..pursuer{n-1}`` against one scripted evader.

    **Actions.** Each agent sends ``Box(-1, 1, (2,), float32)`` = (a_v, a_ω), mapped exactly as in
    the Gymnasium env (:meth:`siege_mj.sim.dynamics.VehicleDynamics.actions_to_commands`): v =
    (a_v + 1)/2 · v_max (-1 is standstill), ω = a_ω · ω_max; out-of-range values are clipped. Every live agent must act each
    step; a missing or unknown agent, a wrong shape or a NaN/inf raises ``ValueError`` naming it.

    **Observations (ego-centric).** The global eq. (12) vector is the same for every pursuer, so
    agent i sees it *re-ordered around itself*: eq. (12) computed with the pursuers in the cyclic
    order (i, i+1, ..., n-1, 0, ..., i-1). Its first distance is its own, its first n-1 pair
    entries are its pairs with the others, its first yaw its own (the target's yaw stays last).
    Then follow sin and cos of the target's bearing in agent i's own frame
    (:func:`siege_mj.task.observation.target_bearing_in_pursuer_frame`), which eq. (12) lacks. With
    ``observation="paper_bearing"`` the other pursuers' bearings follow in the same cyclic order
    (that vector already ends with every pursuer's bearing). Agent 0's observation therefore starts
    with the global vector itself. The rotation keeps the layout identical for every agent, so one
    shared (parameter-sharing) policy serves all of them, and breaks the symmetry a shared policy
    would otherwise face on identical inputs. Layout, with m = ``observation_size("paper", n)``:
    ``obs[:m]`` ego-ordered eq. (12), ``obs[m:m+2]`` own (sin β, cos β), then (``paper_bearing``
    only) 2(n-1) bearings of the others. ``state()`` is the global, un-rotated vector of the
    configured observation (``state_space``).

    **Rewards.** The paper's individual/cooperative split: agent i receives
    ``individual_rewards[i] + cooperative_reward`` from the task's step info (the dense per-pursuer
    term plus the shared capture/collision/too-far events and time penalty; with
    ``[task.reward] collision_credit = "involved"`` the colliding pursuers share the collision
    penalty in their individual terms instead). The team reward of the
    Gymnasium env is ``sum(individual) + cooperative``, so
    ``sum(rewards.values()) == team_reward + (n - 1) * cooperative_reward``. Every agent's info has
    the task's step info (``reward_terms``, ``reward_weights``, ``individual_rewards``,
    ``cooperative_reward``, ``outcome`` and ``episode`` at the end, ...) plus ``team_reward``.

    **Episode end.** Terminations and truncations of the task apply to every agent; on the step
    that ends the episode all agents get the flag and ``agents`` becomes empty. Stepping again
    without ``reset()`` raises ``RuntimeError``.

    **Seeding.** ``reset(seed=s)`` plays scenario s (the Gymnasium env's scenario for the same
    seed) and re-seeds the env's generator; ``reset()`` without a seed plays a scenario seed drawn
    from that generator. ``options`` is accepted and unused.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "siege_mj_v0",
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        backend: str = "mujoco",
        task: TaskConfig | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = self.metadata["render_modes"]
            raise ValueError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
        config = self._make_task(backend, task, overrides)
        self.render_mode = render_mode
        self.n = config.n_pursuers
        self.possible_agents = [self.agent_name(i) for i in range(self.n)]
        self.agents: list[str] = []
        self._index = {agent: i for i, agent in enumerate(self.possible_agents)}
        low, high = self._agent_observation_bounds(config)
        self.observation_spaces = {
            agent: gym.spaces.Box(low, high, dtype=np.float32) for agent in self.possible_agents
        }
        self.action_spaces = {
            agent: gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
            for agent in self.possible_agents
        }
        state_low, state_high = observation_bounds(config.observation, self.n)
        self.state_space = gym.spaces.Box(state_low, state_high, dtype=np.float32)
        self._np_random, _ = seeding.np_random()
        # Frames are drawn lazily: no OpenGL context is made until the first render().
        self._renderer = TaskFrameRenderer(self.task) if render_mode == "rgb_array" else None
        self._started = False

    @staticmethod
    def agent_name(index: int) -> str:
        """``pursuer0`` (v0; ``siege_v1`` follows PettingZoo's ``pursuer_0``)."""
        return pursuer_name(index)

    def _agent_observation_bounds(self, config: TaskConfig) -> tuple[np.ndarray, np.ndarray]:
        if config.observation not in ("paper", "paper_bearing"):
            raise ValueError(
                "the multi-agent env's ego-centric observations are built from 'paper' or "
                f"'paper_bearing', got observation={config.observation!r}"
            )
        # Per-agent observation: the ego-ordered paper_bearing vector, cut after the own bearing
        # for the plain ``paper`` observation.
        self._rolled_kind = "paper_bearing"
        full_low, full_high = observation_bounds("paper_bearing", self.n)
        paper = observation_size("paper", self.n)
        self._agent_obs_size = paper + 2 if config.observation == "paper" else full_low.size
        return full_low[: self._agent_obs_size], full_high[: self._agent_obs_size]

    # -- spaces ------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> gym.spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gym.spaces.Box:
        return self.action_spaces[agent]

    # -- observations ------------------------------------------------------------------------
    def agent_observation(self, agent: str, state: SiegeState | None = None) -> np.ndarray:
        """``agent``'s ego-centric observation of ``state`` (default: now); see the class doc."""
        s = state or self.task.state()
        i = self._index[agent]
        order = np.roll(np.arange(self.n), -i)
        vector = observe(
            self._rolled_kind,
            s.target_pose,
            s.pursuer_poses[order],
            float(s.target_velocity[0]),
            s.pursuer_velocities[order, 0],
        )
        return vector[: self._agent_obs_size]

    def _observations(self) -> dict[str, np.ndarray]:
        state = self.task.state()
        return {agent: self.agent_observation(agent, state) for agent in self.possible_agents}

    def state(self) -> np.ndarray:
        """The global observation (the configured eq. (12) vector, as the Gymnasium env sees it)."""
        if not self._started:
            raise RuntimeError("call reset() first")
        return self.task.observation()

    # -- episode -----------------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        seed = check_reset_seed(seed)  # gymnasium's seeding error names no argument
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
        episode_seed = seed if seed is not None else int(self._np_random.integers(2**31 - 1))
        _, info = self.task.reset(episode_seed)
        self._started = True
        self.agents = list(self.possible_agents)
        info = self._reset_info(info)
        return self._observations(), {agent: dict(info) for agent in self.agents}

    def _reset_info(self, info: dict[str, Any]) -> dict[str, Any]:
        return info

    def _step_info(self, result: Any) -> dict[str, Any]:
        return {**result.info, "team_reward": float(result.reward)}

    def _flat_action(self, actions: dict[str, Any]) -> np.ndarray:
        unknown = sorted(set(actions) - set(self.agents), key=str)
        if unknown:
            raise ValueError(
                f"action for unknown or inactive agent {unknown[0]!r}; agents: {self.agents}"
            )
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ValueError(
                f"no action for agent {missing[0]!r}: every live agent must act each step"
            )
        flat = np.empty(2 * self.n)
        for agent in self.agents:
            a = np.asarray(actions[agent])
            if a.dtype.kind not in "biuf":
                raise ValueError(f"action of {agent!r} must be numbers, got {a!r}")
            if a.shape != (2,):
                raise ValueError(
                    f"action of {agent!r} must have shape (2,) = (v, ω), got {a.shape}"
                )
            if not np.all(np.isfinite(a)):
                raise ValueError(f"action of {agent!r} is {a}: actions must be finite")
            i = self._index[agent]
            flat[2 * i : 2 * i + 2] = a
        return flat

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended (no live agents); call reset()")
        result = self.task.step(
            self.task.dynamics.actions_to_commands(self._flat_action(actions), self.n)
        )
        info = result.info
        individual = np.asarray(info["individual_rewards"], dtype=float)
        cooperative = float(info["cooperative_reward"])
        live = list(self.agents)
        observations = self._observations()
        rewards = {agent: float(individual[self._index[agent]] + cooperative) for agent in live}
        terminations = dict.fromkeys(live, bool(result.terminated))
        truncations = dict.fromkeys(live, bool(result.truncated))
        shared = self._step_info(result)
        infos = {agent: dict(shared) for agent in live}
        if result.terminated or result.truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        """A frame of the top-down camera (``render_mode="rgb_array"``), as the Gymnasium env."""
        return self._renderer.render() if self._renderer is not None else None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
