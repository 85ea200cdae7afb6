"""An evader that breaks out through the widest gap between its pursuers.

Cruise toward the endpoint; when a pursuer is within the detection radius, head at the evade speed
along the bisector of the widest angle between the bearings of the pursuers (as seen from the
target), the direction farthest from every pursuer's line of approach, rather than the paper
evader's blend of goal and repulsion. The same proportional heading law and sharp-turn slowdown as
:mod:`siege_mj.task.evaders.paper`.
"""

from __future__ import annotations

import math

import numpy as np

from siege_mj.geometry import TWO_PI
from siege_mj.task.evaders import Evader, register
from siege_mj.task.kernels import jit, wrap

FIELDS = (
    "cruise_speed_mps",
    "evade_speed_mps",
    "detection_radius_m",
    "heading_gain",
    "max_yaw_rate_radps",
)
CRUISE, EVADE, RADIUS, HEADING_GAIN, MAX_YAW_RATE = range(len(FIELDS))


@jit
def widest_gap_heading(tx: float, ty: float, pursuers: np.ndarray) -> float:
    """The bisector (rad) of the widest angle between the bearings of ``pursuers`` (n, >=2) seen
    from (tx, ty); with one pursuer, straight away from it."""
    n = pursuers.shape[0]
    bearings = np.empty(n)
    for i in range(n):
        bearings[i] = math.atan2(pursuers[i, 1] - ty, pursuers[i, 0] - tx)
    bearings.sort()
    # The gap from the last bearing round to the first, then between neighbours.
    best_width = bearings[0] + TWO_PI - bearings[n - 1]
    best_start = bearings[n - 1]
    for i in range(1, n):
        width = bearings[i] - bearings[i - 1]
        if width > best_width:
            best_width, best_start = width, bearings[i - 1]
    return wrap(best_start + 0.5 * best_width)


@jit
def command(params, target, pursuers, endpoint, active, command, evading) -> None:
    """The module docstring's command of each active world."""
    radius = params[RADIUS]
    for w in range(target.shape[0]):
        if not active[w]:
            continue
        tx, ty, yaw = target[w, 0], target[w, 1], target[w, 2]
        evading[w] = False
        for i in range(pursuers.shape[1]):
            if math.hypot(pursuers[w, i, 0] - tx, pursuers[w, i, 1] - ty) <= radius:
                evading[w] = True
        if evading[w]:
            heading, speed = widest_gap_heading(tx, ty, pursuers[w]), params[EVADE]
        else:
            heading = math.atan2(endpoint[w, 1] - ty, endpoint[w, 0] - tx)
            speed = params[CRUISE]
        error = wrap(heading - yaw)
        limit = params[MAX_YAW_RATE]
        command[w, 1] = min(max(params[HEADING_GAIN] * error, -limit), limit)
        command[w, 0] = speed * max(0.0, math.cos(error))


EVADER = register(
    Evader("gap", "breaks out through the widest gap between the pursuers", command, FIELDS)
)
