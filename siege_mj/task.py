"""The siege task, independent of any RL API: the Gymnasium, PettingZoo and dm_env wrappers share it.

One control step: the evader picks the target's command, the pursuers' commands are applied, the
backend advances ``control_dt_s``, then capture, terminations and the reward are evaluated.
Terminations, in priority order: ``collision`` (any distance ≤ collision_distance_m), ``too_far``
(any pursuer ≥ too_far_distance_m from the target), ``captured``, ``escaped`` (target at its
endpoint); truncation after ``max_steps`` control steps (outcome ``timeout``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from siege_mj import capture
from siege_mj.backends import make_backend
from siege_mj.config import TaskConfig, VehicleSpec
from siege_mj.evader import Evader
from siege_mj.observation import observe
from siege_mj.reward import paper_dense, reward_terms
from siege_mj.scenarios import Scenario, ScenarioSource
from siege_mj.scene import vehicle_names

OUTCOMES = ("captured", "collision", "too_far", "escaped", "timeout")


@dataclasses.dataclass(frozen=True)
class SiegeState:
    """Everything a scripted controller may look at (the full, noise-free state)."""

    time_s: float
    target_pose: np.ndarray  # [x, y, yaw]
    pursuer_poses: np.ndarray  # (n, 3)
    target_velocity: np.ndarray  # [forward m/s, yaw rate rad/s]
    pursuer_velocities: np.ndarray  # (n, 2)
    endpoint: np.ndarray  # [x, y]


@dataclasses.dataclass(frozen=True)
class StepResult:
    observation: np.ndarray
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


class SiegeTask:
    """n pursuers, one scripted target, one backend (``mujoco`` or ``kinematic``)."""

    def __init__(self, task: TaskConfig, backend: str = "mujoco", vehicle_spec: VehicleSpec | None = None) -> None:
        self.config = task
        self.n = task.n_pursuers
        self.vehicle_spec = vehicle_spec or VehicleSpec()
        self.vehicles = vehicle_names(self.n)
        self.backend_name = backend
        self.backend = make_backend(backend, self.vehicles, task.physics, self.vehicle_spec)
        self.scenarios = ScenarioSource(task)
        self.scenario: Scenario | None = None
        self.evader: Evader | None = None

    # -- state -------------------------------------------------------------------------------
    def state(self) -> SiegeState:
        """The current full state."""
        poses = self.backend.poses()
        velocities = self.backend.body_velocities()
        assert self.scenario is not None, "call reset() first"
        return SiegeState(
            time_s=self.backend.time_s,
            target_pose=poses[-1],
            pursuer_poses=poses[:-1],
            target_velocity=velocities[-1],
            pursuer_velocities=velocities[:-1],
            endpoint=self.scenario.endpoint,
        )

    def observation(self, state: SiegeState | None = None) -> np.ndarray:
        """The configured observation (``paper`` = eq. 12) of ``state`` (default: now)."""
        s = state or self.state()
        return observe(
            self.config.observation, s.target_pose, s.pursuer_poses, s.target_velocity[0], s.pursuer_velocities[:, 0]
        )

    # -- episode -----------------------------------------------------------------------------
    def reset(self, seed: int) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the episode of scenario ``seed``."""
        self.seed = int(seed)
        self.scenario = self.scenarios.get(self.seed)
        self.evader = Evader(self.config.evader, self.scenario.endpoint)
        self.backend.reset(np.vstack([self.scenario.pursuers, self.scenario.target[None]]))
        self.steps = 0
        self.hold = capture.CaptureHold(self.config.capture.hold_steps)
        self.path_length_m = np.zeros(self.n)
        self.capture_time_s: float | None = None
        self.formation_time_s: float | None = None
        self.outcome: str | None = None
        state = self.state()
        self._previous_xy = state.pursuer_poses[:, :2].copy()
        geometry = self._geometry(state)
        self._previous_dense = self._dense(geometry)
        info = {"scenario": self.scenario.to_json(), "seed": self.seed, **self._geometry_info(geometry)}
        return self.observation(state), info

    def _geometry(self, state: SiegeState) -> dict[str, Any]:
        target_xy = state.target_pose[:2]
        pursuers_xy = state.pursuer_poses[:, :2]
        cap = self.config.capture
        return {
            "state": state,
            "distances": capture.pursuer_target_distances(target_xy, pursuers_xy),
            "pair_distances": capture.pursuer_pair_distances(pursuers_xy),
            "neighbour_angles": capture.neighbour_angles(target_xy, pursuers_xy),
            "inside": capture.target_inside_polygon(target_xy, pursuers_xy),
            "encircled": capture.encircled(target_xy, pursuers_xy, cap.angle_tol_deg),
            "captured_now": capture.is_captured(target_xy, pursuers_xy, cap.d_min_m, cap.d_max_m, cap.angle_tol_deg),
        }

    @staticmethod
    def _geometry_info(g: dict[str, Any]) -> dict[str, Any]:
        return {
            "distances_m": g["distances"],
            "neighbour_angles_deg": np.degrees(g["neighbour_angles"]),
            "target_inside_polygon": g["inside"],
            "encircled": g["encircled"],
            "captured_now": g["captured_now"],
        }

    def _dense(self, g: dict[str, Any]) -> np.ndarray:
        """Φ(s) of the shaped reward: the paper's dense reward of a state."""
        return paper_dense(self.config.reward, self.config.capture, g["distances"], g["neighbour_angles"])

    def _reward(
        self, g: dict[str, Any], captured: bool, collided: bool, too_far: bool, terminal: bool
    ) -> tuple[dict[str, float], dict[str, float], np.ndarray, float]:
        return reward_terms(
            self.config.reward,
            self.config.capture,
            g["distances"],
            g["neighbour_angles"],
            captured,
            collided,
            too_far,
            self._previous_dense,
            terminal,
        )

    def step(self, pursuer_commands: np.ndarray) -> StepResult:
        """Advance one control step with (n, 2) [v, ω] pursuer commands."""
        if self.outcome is not None:
            raise RuntimeError("the episode has ended; call reset()")
        assert self.evader is not None
        before = self.state()
        target_command = self.evader.command(before.target_pose, before.pursuer_poses)
        self.backend.step(np.vstack([pursuer_commands, target_command[None]]), self.config.control_dt_s)
        self.steps += 1
        state = self.state()
        g = self._geometry(state)
        now = state.time_s

        pursuers_xy = state.pursuer_poses[:, :2]
        self.path_length_m += np.linalg.norm(pursuers_xy - self._previous_xy, axis=1)
        self._previous_xy = pursuers_xy.copy()
        if g["encircled"] and self.formation_time_s is None:
            self.formation_time_s = now

        cfg = self.config
        collided = bool(
            np.any(g["distances"] <= cfg.collision_distance_m) or np.any(g["pair_distances"] <= cfg.collision_distance_m)
        )
        too_far = bool(np.any(g["distances"] >= cfg.too_far_distance_m))
        captured = self.hold.update(g["captured_now"]) and not collided and not too_far
        escaped = self.evader.escaped(state.target_pose[:2])
        outcome = next(
            (name for name, hit in (("collision", collided), ("too_far", too_far), ("captured", captured), ("escaped", escaped)) if hit),
            None,
        )
        terminated = outcome is not None
        truncated = not terminated and self.steps >= cfg.max_steps
        if truncated:
            outcome = "timeout"
        if captured:
            self.capture_time_s = now

        terms, weights, individual, cooperative = self._reward(g, captured, collided, too_far, terminated)
        self._previous_dense = self._dense(g)
        reward = float(sum(weights[k] * terms[k] for k in terms))

        info: dict[str, Any] = {
            "time_s": now,
            "reward_terms": terms,
            "reward_weights": weights,
            "individual_rewards": individual,
            "cooperative_reward": cooperative,
            "target_evading": self.evader.evading(before.target_pose, before.pursuer_poses),
            **self._geometry_info(g),
        }
        if outcome is not None:
            self.outcome = outcome
            info["outcome"] = outcome
            info["episode"] = self.episode_metrics()
        return StepResult(self.observation(state), reward, terminated, truncated, info)

    def episode_metrics(self) -> dict[str, Any]:
        """Metrics of the (ended) episode: DESIGN.md section 1's definitions."""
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
