"""The blocks the built-in observations are made of (:mod:`siege_mj.task.observation` lists them),
as kernels that write world w's values from column ``k`` on and return the next column."""

from __future__ import annotations

import math

import numpy as np

from siege_mj.task.kernels import jit, wrap


def base_parts(n: int) -> dict[str, tuple[int, ...]]:
    """Blocks 1-4, which every built-in observation starts with."""
    pairs = n * (n - 1) // 2
    return {
        "distances": (n,),
        "pair_distances": (pairs,),
        "pair_angles": (pairs,),
        "speed_differences": (n,),
    }


def base_bounds(n: int) -> tuple[list[float], list[float]]:
    """Distances in [0, 10] m, angles in [0, π], speed differences in [-2, 2] m/s."""
    pairs = n * (n - 1) // 2
    low = [0.0] * (n + pairs) + [0.0] * pairs + [-2.0] * n
    high = [10.0] * (n + pairs) + [np.pi] * pairs + [2.0] * n
    return low, high


@jit
def base(pursuer_speeds, target_speed, geometry, w, out) -> int:
    """Distances, pair distances, pair angles and speed differences from column 0."""
    dist, pair_d, pair_a = geometry[0], geometry[3], geometry[4]
    n, pairs = dist.shape[1], pair_d.shape[1]
    k = 0
    for i in range(n):
        out[w, k] = dist[w, i]
        k += 1
    for i in range(pairs):
        out[w, k] = pair_d[w, i]
        k += 1
    for i in range(pairs):
        out[w, k] = pair_a[w, i]
        k += 1
    for i in range(n):
        out[w, k] = pursuer_speeds[w, i] - target_speed[w]
        k += 1
    return k


@jit
def yaws(target, pursuers, w, out, k) -> int:
    """The pursuers' world-frame yaws, then the target's, wrapped to [-π, π)."""
    for i in range(pursuers.shape[1]):
        out[w, k] = wrap(pursuers[w, i, 2])
        k += 1
    out[w, k] = wrap(target[w, 2])
    return k + 1


@jit
def target_bearing(pursuers, geometry, w, out, k) -> int:
    """Per pursuer, sin and cos of the target's bearing in its own frame."""
    bear = geometry[1]
    for i in range(pursuers.shape[1]):
        # The pursuer -> target direction is the target -> pursuer bearing plus π.
        relative = bear[w, i] + math.pi - pursuers[w, i, 2]
        out[w, k], out[w, k + 1] = math.sin(relative), math.cos(relative)
        k += 2
    return k


@jit
def side_of_target(target, geometry, w, out, k) -> int:
    """Per pursuer, sin and cos of where it stands around the target, from the target's heading."""
    bear = geometry[1]
    for i in range(bear.shape[1]):
        side = bear[w, i] - target[w, 2]
        out[w, k], out[w, k + 1] = math.sin(side), math.cos(side)
        k += 2
    return k


@jit
def clip(w, low, high, out) -> None:
    """World w's row clipped to [low, high]."""
    for k in range(out.shape[1]):
        if out[w, k] < low[k]:
            out[w, k] = low[k]
        if out[w, k] > high[k]:
            out[w, k] = high[k]
