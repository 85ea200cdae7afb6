"""The paper's dense terms as a potential: γΦ(s') − Φ(s) per pursuer plus the sparse terms, Φ = 0
at a terminal state (Ng et al., 1999), so that ending an episode early is never attractive
(docs/design.md, "Two traps")."""

from __future__ import annotations

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.task.kernels import jit
from siege_mj.task.rewards import Reward, register
from siege_mj.task.rewards.dense import DENSE_END, dense, dense_params
from siege_mj.task.rewards.events import cooperative_events, finish

SHAPING_GAMMA = DENSE_END


def params(task: TaskConfig) -> list[float]:
    """Event and dense slots, then the shaping discount γ."""
    return [*dense_params(task), task.reward.shaping_gamma]


@jit
def begin(params, geometry, worlds, potential) -> None:
    """Φ of the start state of ``worlds``."""
    dist, angles = geometry[0], geometry[2]
    n = dist.shape[1]
    r_distance, r_angle, phi = np.empty(n), np.empty(n), np.empty(n)
    for w in worlds:
        dense(params, dist, angles, w, phi, r_distance, r_angle)
        for i in range(n):
            potential[w, i] = phi[i]


@jit
def step(params, geometry, events, involved, terminal, active, potential, reward, terms, weights,
         individual, cooperative) -> None:  # fmt: skip
    """Each pursuer's individual term is its own γΦ(s') − Φ(s); ``potential`` keeps Φ(s)."""
    dist, angles = geometry[0], geometry[2]
    n = dist.shape[1]
    r_distance, r_angle, phi = np.empty(n), np.empty(n), np.empty(n)
    gamma = params[SHAPING_GAMMA]
    for w in range(dist.shape[0]):
        if not active[w]:
            continue
        coop = cooperative_events(params, events, w)
        dense(params, dist, angles, w, phi, r_distance, r_angle)
        total = 0.0
        for i in range(n):
            individual[w, i] = (0.0 if terminal[w] else gamma * phi[i]) - potential[w, i]
            total += individual[w, i]
            potential[w, i] = phi[i]
        terms[w, 0], weights[w, 0] = total, 1.0
        finish(params, events, involved, w, 1, coop, reward, terms, weights, individual,
               cooperative)  # fmt: skip


REWARD = register(
    Reward(
        "shaped",
        "the paper's dense terms as a potential (γΦ(s') − Φ(s)), capture, collision, too far",
        ("shaping",),
        params,
        step,
        begin,
    )
)
