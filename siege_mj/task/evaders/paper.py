"""The paper's evader (section 2.2; docs/design.md section 1).

Cruise toward the endpoint; when pursuers are within the detection radius, flee at the evade speed
along a blend of the goal direction (``goal_weight``) and away from each close pursuer
(``flee_weight`` × how far inside the radius it is), with a proportional heading law, slowing while
turning sharply.
"""

from __future__ import annotations

import math

from siege_mj.task.evaders import Evader, register
from siege_mj.task.kernels import jit, wrap

FIELDS = (
    "cruise_speed_mps",
    "evade_speed_mps",
    "detection_radius_m",
    "goal_weight",
    "flee_weight",
    "heading_gain",
    "max_yaw_rate_radps",
)
CRUISE, EVADE, RADIUS, GOAL_WEIGHT, FLEE_WEIGHT, HEADING_GAIN, MAX_YAW_RATE = range(len(FIELDS))


@jit
def command(params, target, pursuers, endpoint, active, command, evading) -> None:
    """The module docstring's command of each active world."""
    radius = params[RADIUS]
    for w in range(target.shape[0]):
        if not active[w]:
            continue
        evading[w] = False
        tx, ty, yaw = target[w, 0], target[w, 1], target[w, 2]
        gx, gy = endpoint[w, 0] - tx, endpoint[w, 1] - ty
        norm = max(math.hypot(gx, gy), 1e-9)
        dx, dy = params[GOAL_WEIGHT] * gx / norm, params[GOAL_WEIGHT] * gy / norm
        speed = params[CRUISE]
        for i in range(pursuers.shape[1]):
            ox, oy = tx - pursuers[w, i, 0], ty - pursuers[w, i, 1]
            distance = math.hypot(ox, oy)
            if distance <= radius:
                push = params[FLEE_WEIGHT] * (radius - distance) / radius / max(distance, 1e-9)
                dx, dy = dx + push * ox, dy + push * oy
                speed = params[EVADE]
                evading[w] = True
        error = wrap(math.atan2(dy, dx) - yaw)
        limit = params[MAX_YAW_RATE]
        command[w, 1] = min(max(params[HEADING_GAIN] * error, -limit), limit)
        command[w, 0] = speed * max(0.0, math.cos(error))


EVADER = register(Evader("paper", "flees close pursuers toward its endpoint", command, FIELDS))
