"""What the task's numba kernels share: the decorator and the angle wrap."""

from __future__ import annotations

import math

import numba

from siege_mj.geometry import TWO_PI

jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@jit
def wrap(angle: float) -> float:
    """wrap_angle of one float: Python's floor modulo, as ``siege_mj.geometry.wrap_angle``."""
    return (angle + math.pi) % TWO_PI - math.pi
