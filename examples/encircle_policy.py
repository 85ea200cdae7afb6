"""Your own policy on the scorecard: a worked example (README, "Add your algorithm").

``siege-mj eval examples/encircle_policy.py:make_policy --task Random4`` (and ``bench --algos``,
``render``, ``gap``) call ``make_policy(task)`` with the task's ``siege_mj.config.TaskConfig``
and play what it returns. Here: each pursuer heads for its slot on a circle at the capture band's
outer edge, the slots spread evenly around the target in the pursuers' current order, closing
in 0.15 m at a time and keeping off its teammates. Not tuned: it shows the interface, not a good
controller.
"""

from __future__ import annotations

import math

import numpy as np

MAX_SPEED_MPS = 0.4
MAX_YAW_RATE_RADPS = 2.0


class Encircle:
    """A ``siege_mj.evaluation.policies.Policy``: ``reset()``, then ``commands(state,
    observation)`` -> (n, 2) [v m/s, w rad/s]. ``state`` holds the exact poses
    (``target_pose``, ``pursuer_poses``)."""

    def __init__(self, radius_m: float) -> None:
        self.radius_m = radius_m

    def reset(self) -> None:
        pass

    def commands(self, state, observation: np.ndarray) -> np.ndarray:
        tx, ty = state.target_pose[:2]
        poses = state.pursuer_poses
        n = len(poses)
        bearings = np.arctan2(poses[:, 1] - ty, poses[:, 0] - tx)
        order = np.argsort(bearings)
        # the evenly spaced slots, turned to sit closest to where the pursuers are now
        offsets = bearings[order] - 2 * math.pi * np.arange(n) / n
        start = math.atan2(np.sin(offsets).mean(), np.cos(offsets).mean())
        commands = np.zeros((n, 2))
        for slot, i in enumerate(order):
            x, y, yaw = poses[i]
            angle = start + 2 * math.pi * slot / n
            # close in gradually: never aim more than 0.15 m inside the current distance
            radius = max(self.radius_m, math.hypot(x - tx, y - ty) - 0.15)
            gx, gy = tx + radius * math.cos(angle), ty + radius * math.sin(angle)
            for j in range(n):  # keep off teammates closer than 0.4 m
                away = np.array([x, y]) - poses[j, :2]
                gap = float(np.hypot(*away))
                if j != i and gap < 0.4:
                    gx, gy = (np.array([gx, gy]) + away / max(gap, 1e-6) * (0.4 - gap)).tolist()
            error = math.atan2(gy - y, gx - x) - yaw
            error = (error + math.pi) % (2 * math.pi) - math.pi
            distance = math.hypot(gx - x, gy - y)
            direction = 1.0
            if abs(error) > math.pi / 2:  # the goal is behind: back up to it
                error -= math.copysign(math.pi, error)
                direction = -1.0
            speed = direction * min(MAX_SPEED_MPS, 1.5 * distance) * math.cos(error)
            turn = float(np.clip(3.0 * error, -MAX_YAW_RATE_RADPS, MAX_YAW_RATE_RADPS))
            commands[i] = speed, turn
        return commands


def make_policy(task) -> Encircle:
    """What ``module:function`` names: called once with the task, returns the policy."""
    return Encircle(radius_m=task.capture.d_max_m - 0.01)  # the band's outer edge: room to spare
