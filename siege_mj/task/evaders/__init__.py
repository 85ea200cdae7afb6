"""Evaders: the target's escape strategies, one module and one registry entry each.

An :class:`Evader` is a name, the :class:`~siege_mj.config.EvaderConfig` fields it reads (in the
order its kernel indexes them) and a numba kernel that writes the target's [v m/s, ω rad/s] of
every active world::

    kernel(params, target, pursuers, endpoint, active, command, evading) -> None

with ``params`` the (len(fields),) float64 vector of those fields, ``target`` (W, 3) poses,
``pursuers`` (W, n, 3), ``endpoint`` (W, 2), ``active`` (W,) bool, and the outputs ``command``
(W, 2) and ``evading`` (W,) bool (whether world w's command fled from a pursuer). World w is
computed from its own rows alone (the batch's bit-identity to the single task rests on it).

``[evader] strategy = NAME`` in a task config picks one; :func:`register` adds a new one, from any
module (see ``tests/test_components.py``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from siege_mj.config import EvaderConfig
from siege_mj.task.kernels import param_vector
from siege_mj.task.registry import Registry


@dataclasses.dataclass(frozen=True)
class Evader:
    """A registered escape strategy (module docstring)."""

    name: str
    description: str
    kernel: Callable[..., None]
    fields: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        known = {f.name for f in dataclasses.fields(EvaderConfig)} - {"strategy"}
        unknown = [f for f in self.fields if f not in known]
        if unknown:
            raise ValueError(
                f"evader {self.name!r} reads {unknown[0]!r}, which is not an EvaderConfig field "
                f"(one of {sorted(known)})"
            )

    def params(self, config: EvaderConfig) -> np.ndarray:
        """The kernel's parameter vector of ``config`` (read-only)."""
        return param_vector([float(getattr(config, f)) for f in self.fields])


_EVADERS: Registry[Evader] = Registry("evader", "evader.strategy")
register, unregister, names, get = _EVADERS.functions()


def check(config: EvaderConfig) -> Evader:
    """The evader ``config`` names (:func:`get`)."""
    return get(config.strategy)


# The built-in evaders register themselves on import.
from siege_mj.task.evaders import gap, paper, static, straight  # noqa: E402, F401
