"""Eq. (12) and, per pursuer, sin and cos of the target's bearing in its own frame: eq. (12) gives
no direction to the target (docs/design.md, "Two traps")."""

from __future__ import annotations

from siege_mj.task.kernels import jit
from siege_mj.task.observations import Observation, blocks, register
from siege_mj.task.observations import paper as eq12


def parts(n: int) -> dict[str, tuple[int, ...]]:
    """Eq. (12)'s blocks, then the target's bearing per pursuer."""
    return {**eq12.parts(n), "target_bearing": (n, 2)}


def bounds(n: int) -> tuple[list[float], list[float]]:
    """Eq. (12)'s bounds, the sines and cosines in [-1, 1]."""
    low, high = eq12.bounds(n)
    return low + [-1.0] * (2 * n), high + [1.0] * (2 * n)


@jit
def kernel(params, target, pursuers, target_speed, pursuer_speeds, geometry, worlds, low, high,
           out) -> None:  # fmt: skip
    """Eq. (12) and the bearings of ``worlds``."""
    for w in worlds:
        k = blocks.base(pursuer_speeds, target_speed, geometry, w, out)
        k = blocks.yaws(target, pursuers, w, out, k)
        blocks.target_bearing(pursuers, geometry, w, out, k)
        blocks.clip(w, low, high, out)


OBSERVATION = register(
    Observation(
        "paper_bearing",
        "eq. (12) and the target's bearing in each pursuer's frame",
        parts,
        bounds,
        kernel,
    )
)
