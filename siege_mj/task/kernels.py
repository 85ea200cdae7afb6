"""What the task's numba kernels share: the decorator, the angle wrap and the parameter vectors."""

from __future__ import annotations

import math

import numba
import numpy as np

from siege_mj.geometry import TWO_PI

jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@jit
def wrap(angle: float) -> float:
    """wrap_angle of one float: Python's floor modulo, as ``siege_mj.geometry.wrap_angle``."""
    return (angle + math.pi) % TWO_PI - math.pi


def param_vector(values: list[float]) -> np.ndarray:
    """A component's parameters as the read-only float64 vector its kernel takes."""
    vector = np.array(values, dtype=np.float64)
    vector.setflags(write=False)
    return vector
