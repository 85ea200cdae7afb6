"""An evader that stands still."""

from __future__ import annotations

from siege_mj.task.evaders import Evader, register
from siege_mj.task.kernels import jit


@jit
def command(params, target, pursuers, endpoint, active, command, evading) -> None:
    """Zero speed and yaw rate in each active world."""
    for w in range(target.shape[0]):
        if active[w]:
            evading[w] = False
            command[w, 0], command[w, 1] = 0.0, 0.0


EVADER = register(Evader("static", "stands still", command))
