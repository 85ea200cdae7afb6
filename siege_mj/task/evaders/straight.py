"""An evader that drives its initial heading at cruise speed, whatever the pursuers do."""

from __future__ import annotations

from siege_mj.task.evaders import Evader, register
from siege_mj.task.kernels import jit


@jit
def command(params, target, pursuers, endpoint, active, command, evading) -> None:
    """Cruise speed, no turn, in each active world."""
    for w in range(target.shape[0]):
        if active[w]:
            evading[w] = False
            command[w, 0], command[w, 1] = params[0], 0.0


EVADER = register(
    Evader("straight", "its initial heading at cruise speed", command, ("cruise_speed_mps",))
)
