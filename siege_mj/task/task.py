"""The siege task of one world, independent of any RL API: the Gymnasium, PettingZoo and dm_env
wrappers share it.

One control step: the evader picks the target's command, the pursuers' commands are applied, the
backend advances ``control_dt_s``, then capture, terminations and the reward are evaluated.
Terminations, in priority order: ``collision`` (any distance ≤ collision_distance_m), ``too_far``
(any pursuer ≥ too_far_distance_m from the target), ``captured``, ``escaped`` (target at its
endpoint); truncation after ``max_steps`` control steps (outcome ``timeout``).

The task is the one-world case of :class:`siege_mj.task.worlds.SiegeWorlds`: the rules exist once,
in :mod:`siege_mj.task.rules`, for one world and for many.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.sim.factory import make_backend
from siege_mj.sim.scene import vehicle_names
from siege_mj.task import rules
from siege_mj.task.scenarios import Scenario
from siege_mj.task.worlds import OUTCOMES, SiegeState, SiegeWorlds, SingleWorld

__all__ = ["OUTCOMES", "SiegeState", "SiegeTask", "StepResult"]


@dataclasses.dataclass(frozen=True)
class StepResult:
    """One control step's outcome, as the Gymnasium env returns it."""

    observation: np.ndarray
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


class SiegeTask:
    """n pursuers, one scripted target, one backend (``mujoco`` or ``kinematic``).

    ``backend`` is the live single backend (``MujocoBackend`` has ``model`` and ``data``).
    """

    def __init__(self, task: TaskConfig, backend: str = "mujoco") -> None:
        self.n = task.n_pursuers
        self.vehicle_spec = task.vehicle  # the geometry and envelope of every vehicle
        self.vehicles = vehicle_names(self.n)
        self.backend_name = backend
        self.backend = make_backend(backend, self.vehicles, task.physics, self.vehicle_spec)
        self.dynamics = self.backend.dynamics  # the action map, envelope and wheel map
        self.worlds = SiegeWorlds(task, SingleWorld(self.backend))
        self._cached: tuple[SiegeState, SiegeState] | None = None

    @property
    def config(self) -> TaskConfig:
        return self.worlds.config

    @config.setter
    def config(self, task: TaskConfig) -> None:
        self.worlds.set_config(task)

    @property
    def scenarios(self) -> Any:
        return self.worlds.scenarios

    @property
    def scenario(self) -> Scenario | None:
        return self.worlds.scenario[0]

    @property
    def seed(self) -> int:
        return int(self.worlds.seeds[0])

    @property
    def steps(self) -> int:
        return int(self.worlds.steps[0])

    @property
    def outcome(self) -> str | None:
        return self.worlds.outcome(0)

    @property
    def episode_physics(self) -> dict[str, Any] | None:
        return self.worlds.episode_physics[0]

    # -- state -------------------------------------------------------------------------------
    def _states(self) -> tuple[SiegeState, SiegeState]:
        """(true, measured) states, built once per step: the same object while nothing moves."""
        if self._cached is None:
            worlds = self.worlds
            measured = worlds.state(0)
            if worlds.measured_poses is worlds.poses:
                true = measured
            else:
                poses = worlds.poses[0]
                true = dataclasses.replace(
                    measured, target_pose=poses[-1], pursuer_poses=poses[:-1]
                )
            self._cached = (true, measured)
        return self._cached

    @property
    def _state(self) -> SiegeState:
        """The true state (capture, collisions and the reward use it)."""
        return self._states()[0]

    def true_state(self) -> SiegeState:
        """The true state (what a full-information controller reads; cached as :meth:`state`)."""
        return self._states()[0]

    def state(self) -> SiegeState:
        """The state as measured (with pose noise when randomization is on; cached between steps,
        so the arrays must not be modified). Capture, collisions and the reward use the true state.
        """
        return self._states()[1]

    def observation(self, state: SiegeState | None = None) -> np.ndarray:
        """The configured observation (``paper`` = eq. 12) of ``state`` (default: now)."""
        if state is None:
            return self.worlds.observations[0].copy()
        from siege_mj.task.observation import observe

        return observe(
            self.config.observation,
            state.target_pose,
            state.pursuer_poses,
            float(state.target_velocity[0]),
            state.pursuer_velocities[:, 0],
        )

    # -- episode -----------------------------------------------------------------------------
    def reset(self, seed: int) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the episode of scenario ``seed``."""
        self._cached = None
        self.worlds.reset(_WORLD, (int(seed),))
        return self.worlds.observations[0].copy(), self.worlds.reset_info(0)

    def step(self, pursuer_commands: np.ndarray) -> StepResult:
        """Advance one control step with (n, 2) [v, ω] pursuer commands."""
        worlds = self.worlds
        if worlds.outcome_codes[0] != rules.RUNNING:
            raise RuntimeError("the episode has ended; call reset()")
        self._cached = None
        worlds.step(pursuer_commands[None])
        code = int(worlds.outcome_codes[0])
        return StepResult(
            worlds.observations[0].copy(),
            float(worlds.rewards[0]),
            rules.COLLISION <= code <= rules.ESCAPED,
            code == rules.TIMEOUT,
            worlds.info(0),
        )

    def episode_metrics(self) -> dict[str, Any]:
        """Metrics of the (ended) episode: docs/design.md section 1's definitions."""
        return self.worlds.episode_metrics(0)


_WORLD = np.zeros(1, dtype=np.int64)
