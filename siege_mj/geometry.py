"""Plane geometry shared by every layer: the one home of angle wrapping."""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to [-π, π).

    A Python float (or numpy scalar) stays a scalar, so hot scalar loops pay no array overhead;
    Python's ``%`` and numpy's ``remainder`` are the same floor-modulo, so both paths agree bit for bit.
    """
    if isinstance(angle, float | int):
        return (angle + math.pi) % TWO_PI - math.pi
    return (np.asarray(angle) + np.pi) % TWO_PI - np.pi
