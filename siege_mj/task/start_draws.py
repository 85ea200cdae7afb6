"""The built-in random starts drawn for many episode seeds at once, compiled, bit for bit as numpy.

Episode seed s's start is drawn from ``np.random.default_rng(s)`` (:mod:`siege_mj.task.scenarios`).
Creating that generator and drawing through numpy's Python API cost about 180 µs per start, which
at 1,024 worlds was two thirds of a vector step (about 31 resets a step). This module runs the
same computation in one numba kernel over all resetting worlds:

- numpy's ``SeedSequence`` (the hash of a seed's 32-bit words into its pool, then the state
  words), ``PCG64`` seeded from it (128-bit state and increment), and ``Generator.random`` /
  ``uniform`` (``(next64 >> 11) · 2**-53``, ``low + (high - low) · u``), in the same draw order as
  :func:`~siege_mj.task.scenarios.random_scenario` and
  :func:`~siege_mj.task.scenarios.surround_scenario`, rejections included;
- the same floating-point operations: ``sqrt(fma(y, y, x·x))`` for the norm, which is what
  numpy's ``dot`` of two values returns on these machines (OpenBLAS's fused tail), the mean as
  a sum in row order divided by n, the C library's ``cos`` and ``sin``, as numpy's.

The target's heading of a "random" start, ``arctan2(endpoint - target) + offset``, is added after
the kernel with numpy's ``arctan2``, which rounds differently from the C library's in a few
percent of cases. ``tests/test_start_draws.py`` checks every value against the numpy draws.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.extending import intrinsic

from siege_mj.task.kernels import jit

_U = np.uint64
M32 = _U(0xFFFFFFFF)
S16, S32, S58, S63 = _U(16), _U(32), _U(58), _U(63)
SHIFT11, S64 = _U(11), _U(64)
ONE = _U(1)
# numpy's SeedSequence constants (numpy/random/bit_generator.pyx)
INIT_A, MULT_A = _U(0x43B0D7E5), _U(0x931E8875)
INIT_B, MULT_B = _U(0x8B51F9DD), _U(0x58F38DED)
MIX_MULT_L, MIX_MULT_R = _U(0xCA01F9DD), _U(0x4973F715)
# PCG64's multiplier (numpy/random/src/pcg64/pcg64.h: PCG_DEFAULT_MULTIPLIER_HIGH, _LOW)
PCG_MULT_HI, PCG_MULT_LO = _U(2549297995355413924), _U(4865540595714422341)
TO_DOUBLE = 1.0 / 9007199254740992.0  # 2**-53

# Draw kinds (the distributions of siege_mj.task.scenarios that have a compiled draw)
RANDOM, WIDE = 0, 1


@intrinsic
def _fma(typingctx, a, b, c):  # type: ignore[no-untyped-def]
    """``a · b + c`` rounded once (LLVM's fma: the hardware's, or libm's where it has none)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.fma(*args)

    return sig, codegen


@jit
def _hashmix(value: np.uint64, hash_const: np.ndarray) -> np.uint64:
    value = (value ^ hash_const[0]) & M32
    hash_const[0] = (hash_const[0] * MULT_A) & M32
    value = (value * hash_const[0]) & M32
    return value ^ (value >> S16)


@jit
def _mix(x: np.uint64, y: np.uint64) -> np.uint64:
    result = ((MIX_MULT_L * x) - (MIX_MULT_R * y)) & M32
    return result ^ (result >> S16)


@jit
def _mulhi(a: np.uint64, b: np.uint64) -> np.uint64:
    """The high 64 bits of the 128-bit product ``a · b``."""
    a_lo, a_hi, b_lo, b_hi = a & M32, a >> S32, b & M32, b >> S32
    p0, p1, p2, p3 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
    carry = ((p0 >> S32) + (p1 & M32) + (p2 & M32)) >> S32
    return p3 + (p1 >> S32) + (p2 >> S32) + carry


@jit
def _pcg_step(state: np.ndarray) -> None:
    """state = state · multiplier + increment (mod 2**128); ``state`` = [hi, lo, inc_hi, inc_lo]."""
    hi, lo = state[0], state[1]
    new_lo = lo * PCG_MULT_LO
    new_hi = _mulhi(lo, PCG_MULT_LO) + hi * PCG_MULT_LO + lo * PCG_MULT_HI
    lo2 = new_lo + state[3]
    carry = ONE if lo2 < new_lo else _U(0)
    state[0], state[1] = new_hi + state[2] + carry, lo2


@jit
def seed_pcg64(seed: np.uint64, state: np.ndarray) -> None:
    """``state`` of ``np.random.PCG64(np.random.SeedSequence(seed))`` for a seed below 2**64."""
    entropy = np.zeros(2, dtype=np.uint64)
    entropy[0] = seed & M32
    entropy[1] = seed >> S32
    n_entropy = 2 if entropy[1] != 0 else 1
    pool = np.zeros(4, dtype=np.uint64)
    hash_const = np.empty(1, dtype=np.uint64)
    hash_const[0] = INIT_A
    for i in range(4):
        pool[i] = _hashmix(entropy[i] if i < n_entropy else _U(0), hash_const)
    for i_src in range(4):
        for i_dst in range(4):
            if i_src != i_dst:
                pool[i_dst] = _mix(pool[i_dst], _hashmix(pool[i_src], hash_const))
    # generate_state(4, uint64): 8 words of 32 bits, read as 4 little-endian uint64
    words = np.empty(8, dtype=np.uint64)
    hash_b = INIT_B
    for i in range(8):
        value = (pool[i % 4] ^ hash_b) & M32
        hash_b = (hash_b * MULT_B) & M32
        value = (value * hash_b) & M32
        words[i] = value ^ (value >> S16)
    seed_hi, seed_lo = words[0] | (words[1] << S32), words[2] | (words[3] << S32)
    inc_hi, inc_lo = words[4] | (words[5] << S32), words[6] | (words[7] << S32)
    # pcg_setseq_128_srandom_r: state 0, inc = initseq << 1 | 1, step, state += initstate, step
    state[2] = (inc_hi << ONE) | (inc_lo >> S63)
    state[3] = (inc_lo << ONE) | ONE
    state[0], state[1] = _U(0), _U(0)
    _pcg_step(state)
    lo = state[1] + seed_lo
    carry = ONE if lo < state[1] else _U(0)
    state[0], state[1] = state[0] + seed_hi + carry, lo
    _pcg_step(state)


@jit
def next_double(state: np.ndarray) -> float:
    """``Generator.random()``: PCG64's next 64 bits (XSL-RR output), the top 53 as a double."""
    _pcg_step(state)
    hi, lo = state[0], state[1]
    rot = hi >> S58
    value = hi ^ lo
    value = (value >> rot) | (value << ((S64 - rot) & S63))
    return float(value >> SHIFT11) * TO_DOUBLE


@jit
def _uniform(state: np.ndarray, low: float, high: float) -> float:
    return low + (high - low) * next_double(state)


@jit
def _norm(x: float, y: float) -> float:
    return math.sqrt(_fma(y, y, x * x))


@jit
def _in_disc(state: np.ndarray, cx: float, cy: float, radius: float, out: np.ndarray) -> None:
    r = radius * math.sqrt(next_double(state))
    phi = _uniform(state, -math.pi, math.pi)
    out[0], out[1] = cx + r * math.cos(phi), cy + r * math.sin(phi)


@jit
def _endpoint(target: np.ndarray, pursuers: np.ndarray, distance_m: float, out: np.ndarray) -> None:
    """``default_endpoint``: away from the pursuers' centroid (row-order sum / n)."""
    n = pursuers.shape[0]
    sx, sy = pursuers[0, 0], pursuers[0, 1]
    for i in range(1, n):
        sx += pursuers[i, 0]
        sy += pursuers[i, 1]
    ax, ay = target[0] - sx / n, target[1] - sy / n
    norm = _norm(ax, ay)
    if norm > 1e-9:
        dx, dy = ax / norm, ay / norm
    else:
        dx, dy = 1.0, 0.0
    out[0], out[1] = target[0] + distance_m * dx, target[1] + distance_m * dy


@jit
def _valid(
    target: np.ndarray, pursuers: np.ndarray, endpoint: np.ndarray, limits: np.ndarray
) -> bool:
    """``_start_is_valid``: pairs apart by more than limits[0], no pursuer limits[1] or more from
    the target, the endpoint more than limits[2] from it."""
    n = pursuers.shape[0]
    for i in range(n + 1):
        xi = pursuers[i, 0] if i < n else target[0]
        yi = pursuers[i, 1] if i < n else target[1]
        for j in range(i + 1, n + 1):
            xj = pursuers[j, 0] if j < n else target[0]
            yj = pursuers[j, 1] if j < n else target[1]
            if _norm(xi - xj, yi - yj) <= limits[0]:
                return False
    for i in range(n):
        if _norm(pursuers[i, 0] - target[0], pursuers[i, 1] - target[1]) >= limits[1]:
            return False
    return _norm(endpoint[0] - target[0], endpoint[1] - target[1]) > limits[2]


@jit
def _random_start(state, nominal, consts, limits, target, pursuers, endpoint) -> bool:  # type: ignore[no-untyped-def]
    """``random_scenario``'s loop; target[2] holds the heading offset (radians) on success."""
    n = nominal.shape[0]
    xy = np.empty(2)
    for _ in range(1000):
        for i in range(n):
            _in_disc(state, nominal[i, 0], nominal[i, 1], consts[0], xy)
            pursuers[i, 0], pursuers[i, 1] = xy[0], xy[1]
        for i in range(n):
            pursuers[i, 2] = _uniform(state, -math.pi, math.pi)
        _in_disc(state, consts[2], consts[3], consts[1], xy)
        target[0], target[1] = xy[0], xy[1]
        _endpoint(target, pursuers, consts[4], endpoint)
        target[2] = math.radians(_uniform(state, -consts[5], consts[5]))
        if _valid(target, pursuers, endpoint, limits):
            return True
    return False


@jit
def _surround_start(state, n, consts, limits, target, pursuers, endpoint) -> bool:  # type: ignore[no-untyped-def]
    """``surround_scenario``'s loop (its ``scenario_around``), every heading drawn."""
    xy = np.empty(2)
    for _ in range(1000):
        _in_disc(state, consts[2], consts[3], consts[1], xy)
        target[0], target[1] = xy[0], xy[1]
        for i in range(n):  # bearings, then ranges
            pursuers[i, 2] = _uniform(state, -math.pi, math.pi)
        for i in range(n):
            r = _uniform(state, consts[6], consts[7])
            bearing = pursuers[i, 2]
            pursuers[i, 0], pursuers[i, 1] = (
                xy[0] + r * math.cos(bearing),
                xy[1] + r * math.sin(bearing),
            )
        target[2] = _uniform(state, -math.pi, math.pi)
        for i in range(n):
            pursuers[i, 2] = _uniform(state, -math.pi, math.pi)
        _endpoint(target, pursuers, consts[4], endpoint)
        if _valid(target, pursuers, endpoint, limits):
            return True
    return False


@jit
def draw_starts(
    kind, seeds, nominal, consts, limits, targets, pursuers, endpoints, aimed, ok
) -> None:  # type: ignore[no-untyped-def]
    """Draw the start of each seed: ``targets`` (k, 3), ``pursuers`` (k, n, 3), ``endpoints``
    (k, 2); ``aimed[k]``: a "random" start, whose targets[k, 2] is the heading offset still to
    add to the bearing of the endpoint; ``ok[k]`` False where 1000 draws found no valid start."""
    n = nominal.shape[0]
    state = np.empty(4, dtype=np.uint64)
    for k in range(seeds.shape[0]):
        seed_pcg64(seeds[k], state)
        use_random = kind == RANDOM or _uniform(state, 0.0, 1.0) < 0.5
        aimed[k] = use_random
        if use_random:
            ok[k] = _random_start(
                state, nominal, consts, limits, targets[k], pursuers[k], endpoints[k]
            )
        else:
            ok[k] = _surround_start(state, n, consts, limits, targets[k], pursuers[k], endpoints[k])
