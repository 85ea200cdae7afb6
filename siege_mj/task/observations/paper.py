"""Eq. (12), generalized to n pursuers: blocks 1-5 (16 values at n = 3)."""

from __future__ import annotations

import numpy as np

from siege_mj.task.kernels import jit
from siege_mj.task.observations import Observation, blocks, register


def parts(n: int) -> dict[str, tuple[int, ...]]:
    """Blocks 1-4, then the yaws (the pursuers', then the target's)."""
    return {**blocks.base_parts(n), "yaws": (n + 1,)}


def bounds(n: int) -> tuple[list[float], list[float]]:
    """The base bounds, the yaws in [-π, π]."""
    low, high = blocks.base_bounds(n)
    return low + [-np.pi] * (n + 1), high + [np.pi] * (n + 1)


@jit
def kernel(params, target, pursuers, target_speed, pursuer_speeds, geometry, worlds, low, high,
           out) -> None:  # fmt: skip
    """Eq. (12) of ``worlds``."""
    for w in worlds:
        k = blocks.base(pursuer_speeds, target_speed, geometry, w, out)
        blocks.yaws(target, pursuers, w, out, k)
        blocks.clip(w, low, high, out)


OBSERVATION = register(
    Observation(
        "paper",
        "eq. (12): distances, pair distances and angles, speeds, yaws",
        parts,
        bounds,
        kernel,
    )
)
