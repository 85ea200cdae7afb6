"""CPython's ``math.hypot`` against numba's (the C library's), and ``%``, ``atan2`` and ``cos``, on
50,000 random pairs: how many results differ in their last bit.

    python results/reproduce/hypot.py > results/reproduce/hypot.txt
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit
def _hypot(a: float, b: float) -> float:
    return math.hypot(a, b)


@numba.njit
def _mod(a: float, b: float) -> float:
    return a % b


@numba.njit
def _atan2(a: float, b: float) -> float:
    return math.atan2(a, b)


@numba.njit
def _cos(a: float) -> float:
    return math.cos(a)


rng = np.random.default_rng(0)
x = rng.normal(size=50_000).tolist()
y = rng.normal(size=50_000).tolist()
two_pi = 2 * math.pi
print(f"numba {numba.__version__}, numpy {np.__version__}; 50,000 pairs of N(0, 1) values")
print("hypot differs:", sum(math.hypot(a, b) != _hypot(a, b) for a, b in zip(x, y, strict=True)))
print("% 2 pi differs:", sum((5 * a) % two_pi != _mod(5 * a, two_pi) for a in x))
print("atan2 differs:", sum(math.atan2(a, b) != _atan2(a, b) for a, b in zip(x, y, strict=True)))
print("cos differs:", sum(math.cos(a) != _cos(a) for a in x))
