"""The paper's dense terms (eqs. 13 and 14, typos fixed as docs/design.md says), which the
``paper`` reward sums and the ``shaped`` reward takes as its potential Φ.

Their slots follow the event slots in the parameter vector (:func:`dense_params`).
"""

from __future__ import annotations

import math

from siege_mj.config import TaskConfig
from siege_mj.task.kernels import jit
from siege_mj.task.rewards.events import EVENT_SLOTS, event_params

_RAD_TO_DEG = 180.0 / math.pi  # what CPython's math.degrees multiplies by
_DEG_TO_RAD = math.pi / 180.0
D_MIN, D_MAX, ANGLE_TOL_DEG, ANGLE_IN_DEGREES, DISTANCE_WEIGHT, ANGLE_WEIGHT, DENSE_END = range(
    EVENT_SLOTS, EVENT_SLOTS + 7
)


def dense_params(task: TaskConfig) -> list[float]:
    """The event and dense slots of a reward's parameter vector."""
    cap, r = task.capture, task.reward
    return [
        *event_params(task),
        cap.d_min_m,
        cap.d_max_m,
        cap.angle_tol_deg,
        float(r.angle_unit == "degrees"),
        r.distance_weight,
        r.angle_weight,
    ]


@jit
def _distance_reward(d: float, d_min: float, d_max: float) -> float:
    """R_Pi of eq. (13): ≤ 0 outside the band, a small bump inside."""
    if d <= d_min:
        return -(d_min - d)
    if d <= d_max:
        return -(d - d_min) * (d - d_max)
    return -(math.exp(d - d_max) - 1.0)


@jit
def _angle_reward(theta: float, low: float, high: float) -> float:
    """R_angle_i of eq. (14): 1 inside [low, high], minus the squared excess outside."""
    if theta < low:
        return -((theta - low) ** 2)
    if theta > high:
        return -((theta - high) ** 2)
    return 1.0


@jit
def paper_parts(params, dist, angles, w, r_distance, r_angle) -> None:
    """(R_Pi, R_angle_i) per pursuer of world w; the ideal neighbour angle is 360°/n ± the
    tolerance."""
    n = dist.shape[1]
    ideal = 360.0 / n
    low_deg, high_deg = ideal - params[ANGLE_TOL_DEG], ideal + params[ANGLE_TOL_DEG]
    degrees = params[ANGLE_IN_DEGREES] != 0.0
    low, high = (low_deg, high_deg) if degrees else (low_deg * _DEG_TO_RAD, high_deg * _DEG_TO_RAD)
    for i in range(n):
        r_distance[i] = _distance_reward(dist[w, i], params[D_MIN], params[D_MAX])
        a = angles[w, i] * _RAD_TO_DEG if degrees else angles[w, i]
        r_angle[i] = _angle_reward(a, low, high)


@jit
def dense(params, dist, angles, w, out, r_distance, r_angle) -> None:
    """The paper's dense individual reward per pursuer, 0.6 R_Pi + 0.4 R_angle_i, into ``out``
    (n,)."""
    paper_parts(params, dist, angles, w, r_distance, r_angle)
    for i in range(dist.shape[1]):
        out[i] = params[DISTANCE_WEIGHT] * r_distance[i] + params[ANGLE_WEIGHT] * r_angle[i]
