"""Scripted target strategies (paper section 2.2)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from siege_mj.config import EvaderConfig
from siege_mj.geometry import wrap_angle


class Evader:
    """The target's controller: ``command(target_pose, pursuer_poses) -> [v, ω]``.

    ``paper``: cruise toward the endpoint; when any pursuer is within ``detection_radius_m``, flee at
    ``evade_speed_mps`` along a blend of the direction to the endpoint (weighted by ``goal_weight``)
    and away from every close pursuer (each weighted by ``flee_weight`` × how far inside the detection
    radius it is), steering with a proportional heading law. ``straight``: keep the initial heading
    at cruise speed. ``static``: stand still. Plain floats: this runs every control step.
    """

    def __init__(self, config: EvaderConfig, endpoint_xy: Sequence[float]) -> None:
        self.config = config
        self.endpoint_xy = np.asarray(endpoint_xy, dtype=float)
        self._endpoint = (float(endpoint_xy[0]), float(endpoint_xy[1]))
        self.last_evading = False  # whether the last command fled from a pursuer

    def escaped(self, target_xy: Sequence[float]) -> bool:
        """Whether the target has reached its endpoint."""
        gx, gy = self._endpoint
        return math.hypot(gx - target_xy[0], gy - target_xy[1]) <= self.config.endpoint_reached_m

    def evading(self, target_pose: Sequence[float], pursuer_poses: np.ndarray) -> bool:
        """Whether a pursuer is within the detection radius."""
        tx, ty = float(target_pose[0]), float(target_pose[1])
        radius = self.config.detection_radius_m
        return any(
            math.hypot(x - tx, y - ty) <= radius for x, y, *_ in np.asarray(pursuer_poses).tolist()
        )

    def command(self, target_pose: Sequence[float], pursuer_poses: np.ndarray) -> np.ndarray:
        """[v m/s, ω rad/s] for the target this control step."""
        cfg = self.config
        self.last_evading = False
        if cfg.strategy == "static":
            return np.zeros(2)
        if cfg.strategy == "straight":
            return np.array([cfg.cruise_speed_mps, 0.0])
        tx, ty, yaw = (float(v) for v in target_pose[:3])
        gx, gy = self._endpoint[0] - tx, self._endpoint[1] - ty
        norm = max(math.hypot(gx, gy), 1e-9)
        dx, dy = cfg.goal_weight * gx / norm, cfg.goal_weight * gy / norm
        speed = cfg.cruise_speed_mps
        radius = cfg.detection_radius_m
        for x, y, *_ in np.asarray(pursuer_poses).tolist():
            ox, oy = tx - x, ty - y
            distance = math.hypot(ox, oy)
            if distance <= radius:
                push = cfg.flee_weight * (radius - distance) / radius / max(distance, 1e-9)
                dx, dy = dx + push * ox, dy + push * oy
                speed = cfg.evade_speed_mps
                self.last_evading = True
        error = wrap_angle(math.atan2(dy, dx) - yaw)
        yaw_rate = min(
            max(cfg.heading_gain * error, -cfg.max_yaw_rate_radps), cfg.max_yaw_rate_radps
        )
        # Slow down while turning sharply, as a differential-drive vehicle would.
        return np.array([speed * max(0.0, math.cos(error)), yaw_rate])
