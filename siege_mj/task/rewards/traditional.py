"""Our baseline reward: −Σ d_Pi per step, +30 on capture, −10 on collision or too far."""

from __future__ import annotations

from siege_mj.task.kernels import jit
from siege_mj.task.rewards import Reward, register
from siege_mj.task.rewards.events import cooperative_events, event_params, finish


@jit
def step(params, geometry, events, involved, terminal, active, potential, reward, terms, weights,
         individual, cooperative) -> None:  # fmt: skip
    """Each pursuer's individual term is minus its distance to the target."""
    dist = geometry[0]
    n = dist.shape[1]
    for w in range(dist.shape[0]):
        if not active[w]:
            continue
        coop = cooperative_events(params, events, w)
        total = 0.0
        for i in range(n):
            total += dist[w, i]
            individual[w, i] = -dist[w, i]
        terms[w, 0], weights[w, 0] = total, -1.0
        finish(params, events, involved, w, 1, coop, reward, terms, weights, individual,
               cooperative)  # fmt: skip


REWARD = register(
    Reward(
        "traditional",
        "minus the sum of the pursuers' distances per step, capture, collision, too far",
        ("distance_sum",),
        event_params,
        step,
    )
)
