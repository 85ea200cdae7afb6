"""The state vector of eq. (12), generalized to n pursuers, and the bearing variant.

Order (n = 3 gives the paper's 16 values):

1. d_Pi, i = 1..n: pursuer-target distances, m
2. d_ij for pairs (1,2), (1,3), ..., (n-1,n): pursuer-pursuer distances, m
3. θ_iTj for the same pairs: unsigned angle at the target between pursuers i and j, rad in [0, π]
4. v_Ti, i = 1..n: forward speed of pursuer i minus the target's, m/s
5. θ_i, i = 1..n, then θ_T: world-frame yaws, rad in [-π, π)

``paper_bearing`` appends, per pursuer, sin and cos of the target's bearing in that pursuer's own
frame (2n values): eq. (12) gives no direction to the target (DESIGN.md, "Two traps").
"""

from __future__ import annotations

import numpy as np

from siege_mj import capture
from siege_mj.backends import wrap_angle


def observation_size(kind: str, n_pursuers: int) -> int:
    """Length of the observation vector."""
    pairs = n_pursuers * (n_pursuers - 1) // 2
    size = n_pursuers + 2 * pairs + 2 * n_pursuers + 1
    return size + 2 * n_pursuers if kind == "paper_bearing" else size


def observation_bounds(kind: str, n_pursuers: int) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds; observations are clipped to them (they only bind beyond any episode's range)."""
    pairs = n_pursuers * (n_pursuers - 1) // 2
    n = n_pursuers
    low = [0.0] * (n + pairs) + [0.0] * pairs + [-2.0] * n + [-np.pi] * (n + 1)
    high = [10.0] * (n + pairs) + [np.pi] * pairs + [2.0] * n + [np.pi] * (n + 1)
    if kind == "paper_bearing":
        low += [-1.0] * (2 * n)
        high += [1.0] * (2 * n)
    return np.array(low, np.float32), np.array(high, np.float32)


def pair_angles_at_target(target_xy: np.ndarray, pursuers_xy: np.ndarray) -> np.ndarray:
    """Unsigned angle at the target between each pursuer pair, in ``capture.pair_indices`` order."""
    b = capture.bearings(target_xy, pursuers_xy)
    return np.array(
        [abs(float(wrap_angle(b[j] - b[i]))) for i, j in capture.pair_indices(len(pursuers_xy))]
    )


def target_bearing_in_pursuer_frame(target_xy: np.ndarray, pursuer_poses: np.ndarray) -> np.ndarray:
    """(n,) bearing of the target relative to each pursuer's heading, rad."""
    offset = target_xy - pursuer_poses[:, :2]
    return wrap_angle(np.arctan2(offset[:, 1], offset[:, 0]) - pursuer_poses[:, 2])


def observe(
    kind: str,
    target_pose: np.ndarray,
    pursuer_poses: np.ndarray,
    target_speed_mps: float,
    pursuer_speeds_mps: np.ndarray,
) -> np.ndarray:
    """The observation vector (float32) of ``kind`` (``paper`` or ``paper_bearing``)."""
    target_xy = target_pose[:2]
    pursuers_xy = pursuer_poses[:, :2]
    parts = [
        capture.pursuer_target_distances(target_xy, pursuers_xy),
        capture.pursuer_pair_distances(pursuers_xy),
        pair_angles_at_target(target_xy, pursuers_xy),
        np.asarray(pursuer_speeds_mps) - target_speed_mps,
        wrap_angle(pursuer_poses[:, 2]),
        [float(wrap_angle(target_pose[2]))],
    ]
    if kind == "paper_bearing":
        bearing = target_bearing_in_pursuer_frame(target_xy, pursuer_poses)
        parts.append(np.stack([np.sin(bearing), np.cos(bearing)], axis=1).reshape(-1))
    low, high = observation_bounds(kind, len(pursuer_poses))
    return np.clip(np.concatenate(parts).astype(np.float32), low, high)
