"""Invariant to rotating and translating the whole scene: blocks 1-4, the target's bearing per
pursuer, and per pursuer where it stands around the target (its side, which the unsigned pair
angles do not tell); no world-frame yaws, which a policy would have to relearn for every direction
the scene can face."""

from __future__ import annotations

from siege_mj.task.kernels import jit
from siege_mj.task.observations import Observation, blocks, register


def parts(n: int) -> dict[str, tuple[int, ...]]:
    """Blocks 1-4, the target's bearing and the side of the target, per pursuer."""
    return {**blocks.base_parts(n), "target_bearing": (n, 2), "side_of_target": (n, 2)}


def bounds(n: int) -> tuple[list[float], list[float]]:
    """The base bounds, the sines and cosines in [-1, 1]."""
    low, high = blocks.base_bounds(n)
    return low + [-1.0] * (4 * n), high + [1.0] * (4 * n)


@jit
def kernel(params, target, pursuers, target_speed, pursuer_speeds, geometry, worlds, low, high,
           out) -> None:  # fmt: skip
    """The relative observation of ``worlds``."""
    for w in worlds:
        k = blocks.base(pursuer_speeds, target_speed, geometry, w, out)
        k = blocks.target_bearing(pursuers, geometry, w, out, k)
        blocks.side_of_target(target, geometry, w, out, k)
        blocks.clip(w, low, high, out)


OBSERVATION = register(
    Observation(
        "relative",
        "rotation- and translation-invariant: no world-frame yaws",
        parts,
        bounds,
        kernel,
    )
)
