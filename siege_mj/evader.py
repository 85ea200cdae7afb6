"""Scripted target strategies (paper section 2.2)."""

from __future__ import annotations

import numpy as np

from siege_mj.backends import wrap_angle
from siege_mj.config import EvaderConfig


class Evader:
    """The target's controller: ``command(target_pose, pursuer_poses) -> [v, ω]``.

    ``paper``: cruise toward the endpoint; when any pursuer is within ``detection_radius_m``, flee at
    ``evade_speed_mps`` along a blend of the direction to the endpoint (weighted by ``goal_weight``)
    and away from every close pursuer (each weighted by ``flee_weight`` × how far inside the detection
    radius it is), steering with a proportional heading law. ``straight``: keep the initial heading
    at cruise speed. ``static``: stand still.
    """

    def __init__(self, config: EvaderConfig, endpoint_xy: np.ndarray) -> None:
        self.config = config
        self.endpoint_xy = np.asarray(endpoint_xy, dtype=float)

    def escaped(self, target_xy: np.ndarray) -> bool:
        """Whether the target has reached its endpoint."""
        return bool(np.linalg.norm(self.endpoint_xy - target_xy) <= self.config.endpoint_reached_m)

    def evading(self, target_pose: np.ndarray, pursuer_poses: np.ndarray) -> bool:
        """Whether a pursuer is within the detection radius."""
        distances = np.linalg.norm(pursuer_poses[:, :2] - target_pose[:2], axis=1)
        return bool(np.any(distances <= self.config.detection_radius_m))

    def command(self, target_pose: np.ndarray, pursuer_poses: np.ndarray) -> np.ndarray:
        """[v m/s, ω rad/s] for the target this control step."""
        cfg = self.config
        if cfg.strategy == "static":
            return np.zeros(2)
        if cfg.strategy == "straight":
            return np.array([cfg.cruise_speed_mps, 0.0])
        to_goal = self.endpoint_xy - target_pose[:2]
        direction = cfg.goal_weight * to_goal / max(np.linalg.norm(to_goal), 1e-9)
        offsets = target_pose[:2] - pursuer_poses[:, :2]
        distances = np.linalg.norm(offsets, axis=1)
        close = distances <= cfg.detection_radius_m
        speed = cfg.cruise_speed_mps
        if np.any(close):
            closeness = (cfg.detection_radius_m - distances[close]) / cfg.detection_radius_m
            away = offsets[close] / np.maximum(distances[close], 1e-9)[:, None]
            direction = direction + cfg.flee_weight * (closeness[:, None] * away).sum(axis=0)
            speed = cfg.evade_speed_mps
        heading = np.arctan2(direction[1], direction[0])
        error = float(wrap_angle(heading - target_pose[2]))
        yaw_rate = float(np.clip(cfg.heading_gain * error, -cfg.max_yaw_rate_radps, cfg.max_yaw_rate_radps))
        # Slow down while turning sharply, as a differential-drive vehicle would.
        return np.array([speed * max(0.0, np.cos(error)), yaw_rate])
