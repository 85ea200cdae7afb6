"""The siege task, independent of any RL API: the Gymnasium, PettingZoo and dm_env wrappers share it.

One control step: the evader picks the target's command, the pursuers' commands are applied, the
backend advances ``control_dt_s``, then capture, terminations and the reward are evaluated.
Terminations, in priority order: ``collision`` (any distance ≤ collision_distance_m), ``too_far``
(any pursuer ≥ too_far_distance_m from the target), ``captured``, ``escaped`` (target at its
endpoint); truncation after ``max_steps`` control steps (outcome ``timeout``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.sim.backends import make_backend
from siege_mj.sim.randomization import episode_rng, noisy_poses, sample_physics
from siege_mj.sim.scene import vehicle_names
from siege_mj.task import capture
from siege_mj.task.evader import Evader
from siege_mj.task.observation import observe_geometry
from siege_mj.task.reward import paper_dense, reward_terms
from siege_mj.task.scenarios import Scenario, ScenarioSource

OUTCOMES = ("captured", "collision", "too_far", "escaped", "timeout")


@dataclasses.dataclass(frozen=True)
class SiegeState:
    """Everything a scripted controller may look at: poses and velocities of every vehicle.

    Exact, unless domain randomization adds pose measurement noise (see :meth:`SiegeTask.state`).
    """

    time_s: float
    target_pose: np.ndarray  # [x, y, yaw]
    pursuer_poses: np.ndarray  # (n, 3)
    target_velocity: np.ndarray  # [forward m/s, yaw rate rad/s]
    pursuer_velocities: np.ndarray  # (n, 2)
    endpoint: np.ndarray  # [x, y]


@dataclasses.dataclass(frozen=True)
class StepResult:
    """One control step's outcome, as the Gymnasium env returns it."""

    observation: np.ndarray
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


class SiegeTask:
    """n pursuers, one scripted target, one backend (``mujoco`` or ``kinematic``)."""

    def __init__(self, task: TaskConfig, backend: str = "mujoco") -> None:
        self.config = task
        self.n = task.n_pursuers
        self.vehicle_spec = task.vehicle  # the geometry and envelope of every vehicle
        self.vehicles = vehicle_names(self.n)
        self.backend_name = backend
        self.backend = make_backend(backend, self.vehicles, task.physics, self.vehicle_spec)
        self.scenarios = ScenarioSource(task)
        self.scenario: Scenario | None = None
        self.evader: Evader | None = None

    # -- state -------------------------------------------------------------------------------
    def _read_state(self) -> SiegeState:
        poses, velocities = self.backend.poses_and_velocities()
        assert self.scenario is not None, "call reset() first"
        return SiegeState(
            time_s=self.backend.time_s,
            target_pose=poses[-1],
            pursuer_poses=poses[:-1],
            target_velocity=velocities[-1],
            pursuer_velocities=velocities[:-1],
            endpoint=self.scenario.endpoint,
        )

    def state(self) -> SiegeState:
        """The state as measured (with pose noise when randomization is on; cached between steps,
        so the arrays must not be modified). Capture, collisions and the reward use the true state.
        """
        return self._measured

    def _measure(self, state: SiegeState) -> SiegeState:
        randomization = self.config.randomization
        if not randomization.enabled or (
            randomization.position_noise_m == 0 and randomization.yaw_noise_rad == 0
        ):
            return state
        poses = noisy_poses(
            np.vstack([state.pursuer_poses, state.target_pose[None]]),
            randomization,
            self._noise_rng,
        )
        return dataclasses.replace(state, target_pose=poses[-1], pursuer_poses=poses[:-1])

    def _observe_measured(self, g_true: capture.Geometry) -> np.ndarray:
        measured = self._measured
        if measured is self._state:
            return self._observe(measured, g_true)
        return self._observe(
            measured, capture.geometry(measured.target_pose[:2], measured.pursuer_poses[:, :2])
        )

    def observation(self, state: SiegeState | None = None) -> np.ndarray:
        """The configured observation (``paper`` = eq. 12) of ``state`` (default: now)."""
        s = state or self._measured
        return self._observe(s, capture.geometry(s.target_pose[:2], s.pursuer_poses[:, :2]))

    def _observe(self, s: SiegeState, g: capture.Geometry) -> np.ndarray:
        poses = s.pursuer_poses.tolist()
        return observe_geometry(
            self.config.observation,
            g,
            s.target_pose.tolist(),
            poses,
            float(s.target_velocity[0]),
            s.pursuer_velocities[:, 0].tolist(),
        )

    # -- episode -----------------------------------------------------------------------------
    def reset(self, seed: int) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the episode of scenario ``seed``."""
        self.seed = int(seed)
        self.scenario = self.scenarios.get(self.seed)
        self.evader = Evader(self.config.evader, self.scenario.endpoint)
        self.episode_physics: dict[str, Any] | None = None
        if self.config.randomization.enabled:
            rng = episode_rng(self.seed)
            draws, latency = sample_physics(
                self.config.randomization, self.config.physics, len(self.vehicles), rng
            )
            if hasattr(self.backend, "set_vehicle_physics"):
                self.backend.set_vehicle_physics(draws, latency)
            self.episode_physics = {
                "actuation_latency_s": latency,
                "vehicles": {
                    name: dataclasses.asdict(p)
                    for name, p in zip(self.vehicles, draws, strict=True)
                },
            }
            self._noise_rng = rng
        self.backend.reset(np.vstack([self.scenario.pursuers, self.scenario.target[None]]))
        self.steps = 0
        self.hold = capture.CaptureHold(self.config.capture.hold_steps)
        self.path_length_m = [0.0] * self.n
        self.capture_time_s: float | None = None
        self.formation_time_s: float | None = None
        self.outcome: str | None = None
        self._state = state = self._read_state()
        self._measured = self._measure(state)
        g = capture.geometry(state.target_pose[:2], state.pursuer_poses[:, :2])
        self._previous_dense = paper_dense(
            self.config.reward, self.config.capture, g.distances, g.neighbour_angles
        )
        info = {"scenario": self.scenario.to_json(), "seed": self.seed, **self._geometry_info(g)}
        if self.episode_physics is not None:
            info["randomized_physics"] = self.episode_physics
        return self._observe_measured(g), info

    def _geometry_info(self, g: capture.Geometry) -> dict[str, Any]:
        cap = self.config.capture
        return {
            "distances_m": np.array(g.distances),
            "neighbour_angles_deg": np.degrees(g.neighbour_angles),
            "target_inside_polygon": g.inside,
            "encircled": g.encircled(cap.angle_tol_deg),
            "captured_now": g.captured(cap.d_min_m, cap.d_max_m, cap.angle_tol_deg),
        }

    def step(self, pursuer_commands: np.ndarray) -> StepResult:
        """Advance one control step with (n, 2) [v, ω] pursuer commands."""
        if self.outcome is not None:
            raise RuntimeError("the episode has ended; call reset()")
        assert self.evader is not None
        cfg = self.config
        before = self._state
        commands = np.empty((self.n + 1, 2))
        commands[: self.n] = pursuer_commands
        commands[self.n] = self.evader.command(before.target_pose, before.pursuer_poses)
        self.backend.step(commands, cfg.control_dt_s)
        self.steps += 1
        self._state = state = self._read_state()
        self._measured = self._measure(state)
        g = capture.geometry(state.target_pose[:2], state.pursuer_poses[:, :2])
        now = state.time_s

        for i, (new, old) in enumerate(
            zip(state.pursuer_poses.tolist(), before.pursuer_poses.tolist(), strict=True)
        ):
            self.path_length_m[i] += math.hypot(new[0] - old[0], new[1] - old[1])
        geometry_info = self._geometry_info(g)
        if geometry_info["encircled"] and self.formation_time_s is None:
            self.formation_time_s = now

        limit = cfg.collision_distance_m
        collided = min(g.distances) <= limit or min(g.pair_distances) <= limit
        too_far = max(g.distances) >= cfg.too_far_distance_m
        captured = self.hold.update(geometry_info["captured_now"]) and not collided and not too_far
        escaped = self.evader.escaped(state.target_pose)
        outcome = next(
            (
                name
                for name, hit in (
                    ("collision", collided),
                    ("too_far", too_far),
                    ("captured", captured),
                    ("escaped", escaped),
                )
                if hit
            ),
            None,
        )
        terminated = outcome is not None
        truncated = not terminated and self.steps >= cfg.max_steps
        if truncated:
            outcome = "timeout"
        if captured:
            self.capture_time_s = now

        terms, weights, individual, cooperative = reward_terms(
            cfg.reward,
            cfg.capture,
            g.distances,
            g.neighbour_angles,
            captured,
            collided,
            too_far,
            self._previous_dense,
            terminated,
        )
        if cfg.reward.kind == "shaped":
            self._previous_dense = paper_dense(
                cfg.reward, cfg.capture, g.distances, g.neighbour_angles
            )
        reward = float(sum(weights[k] * terms[k] for k in terms))

        info: dict[str, Any] = {
            "time_s": now,
            "reward_terms": terms,
            "reward_weights": weights,
            "individual_rewards": individual,
            "cooperative_reward": cooperative,
            "target_evading": self.evader.last_evading,
            **geometry_info,
        }
        if outcome is not None:
            self.outcome = outcome
            info["outcome"] = outcome
            info["episode"] = self.episode_metrics()
        return StepResult(self._observe_measured(g), reward, terminated, truncated, info)

    def episode_metrics(self) -> dict[str, Any]:
        """Metrics of the (ended) episode: docs/design.md section 1's definitions."""
        return {
            "seed": self.seed,
            "outcome": self.outcome,
            "success": self.outcome == "captured",
            "steps": self.steps,
            "duration_s": self.steps * self.config.control_dt_s,
            "capture_time_s": self.capture_time_s,
            "formation_time_s": self.formation_time_s,
            "path_length_m": [float(x) for x in self.path_length_m],
        }
