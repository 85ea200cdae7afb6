"""Plane geometry shared by every layer: the one home of angle wrapping."""

from __future__ import annotations

import math

import numba
import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: np.ndarray | float, out: np.ndarray | None = None) -> np.ndarray | float:
    """Wrap angles to [-π, π).

    A Python float (or numpy scalar) stays a scalar, so hot scalar loops pay no array overhead;
    Python's ``%`` and numpy's ``remainder`` are the same floor-modulo, so both paths agree bit for bit.
    With ``out`` (an array of the angles' shape) the same operations run in place there, and the
    remainder (the costly part) only where it changes something: for 0 ≤ a < 2π it returns a bit for
    bit (fmod is exact), up to the sign of zero, which the final − π erases.
    """
    if out is not None:
        np.add(angle, np.pi, out=out)
        np.remainder(out, TWO_PI, out=out, where=(out < 0.0) | (out >= TWO_PI))
        return np.subtract(out, np.pi, out=out)
    if isinstance(angle, float | int):
        return (angle + math.pi) % TWO_PI - math.pi
    return (np.asarray(angle) + np.pi) % TWO_PI - np.pi


@numba.vectorize(["float64(float64, float64)"], cache=True)
def libm_atan2(y: float, x: float) -> float:
    """Elementwise ``math.atan2`` (the C library's): numpy's own ``arctan2`` rounds differently
    in a few percent of cases, and the scalar code this replaces used ``math.atan2``."""
    return math.atan2(y, x)
