"""What every reward shares: the sparse event terms and the collision credit.

The first :data:`EVENT_SLOTS` slots of every reward's parameter vector are the event weights and
the credit (:func:`event_params`); :func:`cooperative_events` and :func:`finish` are the kernels'
first and last steps for one world.
"""

from __future__ import annotations

from siege_mj.config import TaskConfig
from siege_mj.task.kernels import jit

EVENT_TERMS = ("capture", "collision", "too_far")
CAPTURE_REWARD, COLLISION_PENALTY, TOO_FAR_PENALTY, INVOLVED_CREDIT, EVENT_SLOTS = range(5)


def event_params(task: TaskConfig) -> list[float]:
    """The event slots of a reward's parameter vector."""
    r = task.reward
    return [
        r.capture_reward,
        r.collision_penalty,
        r.too_far_penalty,
        float(r.collision_credit == "involved"),
    ]


@jit
def cooperative_events(params, events, w) -> float:
    """World w's cooperative part of the event terms: all of them, or without the collision penalty
    when the pursuers involved bear it (INVOLVED_CREDIT)."""
    by_involved = params[INVOLVED_CREDIT] != 0.0
    coop = 0.0
    for k in range(3):
        if not (k == 1 and by_involved):
            coop += params[k] * events[w, k]
    return coop


@jit
def finish(
    params, events, involved, w, first, coop, reward, terms, weights, individual, cooperative
):
    """World w's last step: the collision penalty shared among the ``involved`` pursuers under
    INVOLVED_CREDIT (in equal parts, so the individual terms plus the cooperative one still sum to
    the reward), the event terms from column ``first`` on, the cooperative term ``coop`` and the
    reward, the dot product of the terms and weights."""
    n = individual.shape[1]
    if events[w, 1] != 0.0 and params[INVOLVED_CREDIT] != 0.0:
        count = 0
        for i in range(n):
            count += involved[w, i]
        for i in range(n):
            if involved[w, i]:
                individual[w, i] += params[COLLISION_PENALTY] / count
    for k in range(3):
        terms[w, first + k], weights[w, first + k] = events[w, k], params[k]
    cooperative[w] = coop
    total = 0.0
    for k in range(first + 3):
        total += weights[w, k] * terms[w, k]
    reward[w] = total
