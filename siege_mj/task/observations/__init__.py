"""Observations: what the pursuers see of the scene, one module and one registry entry each.

An :class:`Observation` is a name, its layout (``parts(n)``: the named blocks of the flat vector,
in order, with their shapes), its box ``bounds(n)`` (float32 low and high, to which every value is
clipped) and a numba kernel that writes the vectors of some worlds::

    kernel(params, target, pursuers, target_speed, pursuer_speeds, geometry, worlds, low, high, out)

with ``target`` (W, 3) and ``pursuers`` (W, n, 3) the poses the pursuers observe, their forward
speeds (W,) and (W, n), ``geometry`` a :class:`~siege_mj.task.rules.Judgement`'s geometry of those
poses, ``worlds`` the world indices to write and ``out`` (W, size) float32. ``params`` is the
vector ``params_of(task)`` reads (empty for the built-in ones). World w is computed from its own
rows alone.

``[task] observation = NAME`` picks one; :func:`register` adds a new one from any module
(``tests/test_components.py``). :mod:`siege_mj.task.observation` documents the built-in layouts.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.task.kernels import param_vector
from siege_mj.task.registry import Registry


def _no_params(task: TaskConfig) -> list[float]:
    return []


@dataclasses.dataclass(frozen=True)
class Observation:
    """A registered observation (module docstring)."""

    name: str
    description: str
    parts: Callable[[int], dict[str, tuple[int, ...]]]
    bounds_of: Callable[[int], tuple[list[float], list[float]]]
    kernel: Callable[..., None]
    params_of: Callable[[TaskConfig], list[float]] = _no_params

    def size(self, n_pursuers: int) -> int:
        """Length of the vector at ``n_pursuers``."""
        return sum(math.prod(shape) for shape in self.parts(n_pursuers).values())

    def bounds(self, n_pursuers: int) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) float32 arrays of the vector's length (read-only, cached)."""
        return _bounds(self, n_pursuers)

    def params(self, task: TaskConfig) -> np.ndarray:
        """The kernel's parameter vector of ``task`` (read-only)."""
        return param_vector(self.params_of(task))


@functools.cache
def _bounds(observation: Observation, n_pursuers: int) -> tuple[np.ndarray, np.ndarray]:
    low, high = observation.bounds_of(n_pursuers)
    bounds = np.array(low, np.float32), np.array(high, np.float32)
    size = observation.size(n_pursuers)
    if bounds[0].shape != (size,) or bounds[1].shape != (size,):
        raise ValueError(
            f"observation {observation.name!r}: bounds of length {len(low)} and {len(high)} for a "
            f"vector of {size} values at n = {n_pursuers}"
        )
    for array in bounds:
        array.setflags(write=False)  # cached: shared by every caller
    return bounds


_OBSERVATIONS: Registry[Observation] = Registry("observation", "task.observation")
register, unregister, names, get = _OBSERVATIONS.functions()


# The built-in observations register themselves on import.
from siege_mj.task.observations import paper, paper_bearing, relative  # noqa: E402, F401
