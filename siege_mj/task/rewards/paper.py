"""The paper's reward, eqs. (13)-(18):
Re = 0.6 Σ R_Pi + 0.4 Σ R_angle_i + R_circle + P_collision + P_longdistance − 0.1."""

from __future__ import annotations

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.task.kernels import jit
from siege_mj.task.rewards import Reward, register
from siege_mj.task.rewards.dense import (
    ANGLE_WEIGHT,
    DENSE_END,
    DISTANCE_WEIGHT,
    dense_params,
    paper_parts,
)
from siege_mj.task.rewards.events import cooperative_events, finish

TIME_PENALTY = DENSE_END


def params(task: TaskConfig) -> list[float]:
    """Event and dense slots, then the time penalty."""
    return [*dense_params(task), task.reward.time_penalty]


@jit
def step(params, geometry, events, involved, terminal, active, potential, reward, terms, weights,
         individual, cooperative) -> None:  # fmt: skip
    """Each pursuer's individual term is its dense reward; the time penalty is cooperative."""
    dist, angles = geometry[0], geometry[2]
    n = dist.shape[1]
    r_distance, r_angle = np.empty(n), np.empty(n)
    for w in range(dist.shape[0]):
        if not active[w]:
            continue
        coop = cooperative_events(params, events, w)
        paper_parts(params, dist, angles, w, r_distance, r_angle)
        sum_distance, sum_angle = 0.0, 0.0
        for i in range(n):
            sum_distance += r_distance[i]
            sum_angle += r_angle[i]
            individual[w, i] = (
                params[DISTANCE_WEIGHT] * r_distance[i] + params[ANGLE_WEIGHT] * r_angle[i]
            )
        terms[w, 0], terms[w, 1], terms[w, 2] = sum_distance, sum_angle, 1.0
        weights[w, 0], weights[w, 1] = params[DISTANCE_WEIGHT], params[ANGLE_WEIGHT]
        weights[w, 2] = params[TIME_PENALTY]
        coop += params[TIME_PENALTY]
        finish(params, events, involved, w, 3, coop, reward, terms, weights, individual,
               cooperative)  # fmt: skip


REWARD = register(
    Reward(
        "paper",
        "the paper's eqs. (13)-(18): 0.6 distance + 0.4 angle terms, capture, collision, too far, "
        "a time penalty",
        ("distance", "angle", "time"),
        params,
        step,
    )
)
