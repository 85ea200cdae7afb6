"""Capture geometry: distances, bearings, neighbour angles and the capture test (eq. 2, Fig. 3).

Everything here is a pure function of numpy arrays (plus the tiny :class:`CaptureHold` counter).

Conventions
-----------
- ``target_xy``: the target T's position, shape ``(2,)``, metres, world frame.
- ``pursuers_xy``: the pursuers' positions, shape ``(n, 2)``, metres, world frame.
- Angles are radians unless a name ends in ``_deg``.
- Bearings are world-frame angles of the vector T -> P_i, as ``atan2(dy, dx)``, in ``[-pi, pi)``.
- "Neighbours" are the pursuers sorted counter-clockwise by bearing around T (ties broken by
  pursuer index); the neighbour angle of pursuer i is the angle at T from P_i counter-clockwise to
  the next pursuer in that order (θ_iTj in the paper).

The capture condition (paper eq. 2, with the generalisation in docs/design.md section 1): every
pursuer strictly inside the distance band ``d_min < d_Pi < d_max``; every neighbour angle within
``360/n ± angle_tol_deg`` degrees (inclusive); and T strictly inside the pursuers' polygon.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import operator

import numpy as np
from numpy.typing import ArrayLike, NDArray

from siege_mj.config import CaptureConfig
from siege_mj.geometry import TWO_PI
from siege_mj.task import rules

__all__ = [
    "CaptureHold",
    "Geometry",
    "bearing_order",
    "bearings",
    "encircled",
    "geometry",
    "ideal_capture_positions",
    "is_captured",
    "neighbour_angles",
    "pair_indices",
    "pursuer_pair_distances",
    "pursuer_target_distances",
    "target_inside_polygon",
]

# The default band, tolerance and hold of the functions below are the task's (one home for them).
_DEFAULT = CaptureConfig()


def _as_target(target_xy: ArrayLike) -> NDArray[np.float64]:
    """Validate and convert ``target_xy`` to a finite float array of shape (2,)."""
    t = np.asarray(target_xy, dtype=np.float64)
    if t.shape != (2,):
        raise ValueError(f"target_xy must have shape (2,), got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"target_xy must be finite, got {t.tolist()}")
    return t


def _as_pursuers(pursuers_xy: ArrayLike, min_n: int) -> NDArray[np.float64]:
    """Validate and convert ``pursuers_xy`` to a finite float array of shape (n, 2), n >= min_n."""
    p = np.asarray(pursuers_xy, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"pursuers_xy must have shape (n, 2), got shape {p.shape}")
    if p.shape[0] < min_n:
        raise ValueError(f"pursuers_xy must hold at least {min_n} pursuers, got {p.shape[0]}")
    if not np.all(np.isfinite(p)):
        raise ValueError("pursuers_xy must be finite (found NaN or inf)")
    return p


@dataclasses.dataclass(frozen=True, slots=True)
class Geometry:
    """Every capture quantity of one configuration, computed once by the task's own kernel.

    Tuples of floats indexed by pursuer (or in :func:`pair_indices` order for the pair fields).
    """

    distances: tuple[float, ...]
    bearings: tuple[float, ...]
    neighbour_angles: tuple[float, ...]
    pair_distances: tuple[float, ...]
    pair_angles: tuple[float, ...]  # unsigned angle at T between the two pursuers of each pair
    inside: bool

    def encircled(self, angle_tol_deg: float) -> bool:
        """Every neighbour angle within 360°/n ± ``angle_tol_deg`` and T inside the polygon."""
        return rules.encircled_row(np.array(self.neighbour_angles), self.inside, angle_tol_deg)

    def captured(self, d_min: float, d_max: float, angle_tol_deg: float) -> bool:
        """Eq. (2): every distance strictly inside (d_min, d_max), and :meth:`encircled`."""
        return self.encircled(angle_tol_deg) and rules.in_band_row(
            np.array(self.distances), d_min, d_max
        )


def geometry(target_xy: ArrayLike, pursuers_xy: ArrayLike) -> Geometry:
    """:class:`Geometry` of a configuration; inputs are not validated (the public functions are).

    ``pursuers_xy`` may be an (n, 2) array or a list of (x, y) (or longer, e.g. pose) sequences.
    The task's kernel (:mod:`siege_mj.task.rules`) computes it, the same code every step runs.
    """
    target = np.asarray(target_xy, dtype=np.float64)[:2].reshape(1, 2)
    points = np.asarray(pursuers_xy, dtype=np.float64)
    n = len(points)
    pursuers = np.ascontiguousarray(points.reshape(n, -1)[:, :2]).reshape(1, n, 2)
    out = rules.Judgement(1, n)
    rules.measure_geometry(target, pursuers, np.zeros(1, dtype=np.int64), out.geometry)
    return Geometry(
        tuple(out.distances[0].tolist()),
        tuple(out.bearings[0].tolist()),
        tuple(out.neighbour_angles[0].tolist()),
        tuple(out.pair_distances[0].tolist()),
        tuple(out.pair_angles[0].tolist()),
        bool(out.inside[0]),
    )


def _bearings(t: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Bearings of validated pursuers seen from a validated target, in [-pi, pi)."""
    return np.array(geometry(t, p).bearings)


def _neighbour_angles(t: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Neighbour angles (radians, indexed by pursuer) of validated inputs."""
    return np.array(geometry(t, p).neighbour_angles)


def _inside(t: NDArray[np.float64], p: NDArray[np.float64]) -> bool:
    """Strict point-in-polygon test of validated inputs (see :func:`target_inside_polygon`)."""
    return geometry(t, p).inside


def pursuer_target_distances(target_xy: ArrayLike, pursuers_xy: ArrayLike) -> NDArray[np.float64]:
    """Euclidean distance d_Pi (metres) from each pursuer to the target.

    Args:
        target_xy: target position, shape (2,), metres.
        pursuers_xy: pursuer positions, shape (n, 2), metres.

    Returns:
        Array of shape (n,), entry i = |P_i - T| in metres.

    Raises:
        ValueError: on wrong shapes or non-finite values.
    """
    t = _as_target(target_xy)
    p = _as_pursuers(pursuers_xy, min_n=1)
    return np.hypot(p[:, 0] - t[0], p[:, 1] - t[1])


def pair_indices(n: int) -> list[tuple[int, int]]:
    """Pursuer index pairs (i, j), i < j, in ``itertools.combinations`` order.

    That is (0, 1), (0, 2), ..., (0, n-1), (1, 2), ...; the order of
    :func:`pursuer_pair_distances`.

    Args:
        n: number of pursuers (>= 0).

    Returns:
        List of n*(n-1)/2 index pairs.

    Raises:
        ValueError: if ``n`` is negative.
    """
    n = operator.index(n)
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    return list(itertools.combinations(range(n), 2))


def pursuer_pair_distances(pursuers_xy: ArrayLike) -> NDArray[np.float64]:
    """Distances d_ij (metres) between every pair of pursuers, in :func:`pair_indices` order.

    Args:
        pursuers_xy: pursuer positions, shape (n, 2), metres.

    Returns:
        Array of shape (n*(n-1)/2,): |P_i - P_j| for (i, j) in ``pair_indices(n)``.

    Raises:
        ValueError: on wrong shapes or non-finite values.
    """
    p = _as_pursuers(pursuers_xy, min_n=1)
    i, j = np.triu_indices(p.shape[0], k=1)  # row-major upper triangle == combinations order
    d = p[i] - p[j]
    return np.hypot(d[:, 0], d[:, 1])


def bearings(target_xy: ArrayLike, pursuers_xy: ArrayLike) -> NDArray[np.float64]:
    """World-frame bearing (radians) of each pursuer seen from the target.

    Entry i is ``atan2(y_i - y_T, x_i - x_T)`` folded into ``[-pi, pi)`` (a pursuer straight
    along -x from T has bearing -pi). A pursuer exactly at T gets bearing 0.

    Args:
        target_xy: target position, shape (2,), metres.
        pursuers_xy: pursuer positions, shape (n, 2), metres.

    Returns:
        Array of shape (n,), radians in [-pi, pi).

    Raises:
        ValueError: on wrong shapes or non-finite values.
    """
    return _bearings(_as_target(target_xy), _as_pursuers(pursuers_xy, min_n=1))


def bearing_order(target_xy: ArrayLike, pursuers_xy: ArrayLike) -> NDArray[np.intp]:
    """Pursuer indices sorted counter-clockwise by bearing around the target.

    The order starts at the smallest bearing in [-pi, pi); equal bearings keep index order
    (stable sort).

    Args:
        target_xy: target position, shape (2,), metres.
        pursuers_xy: pursuer positions, shape (n, 2), metres.

    Returns:
        Integer array of shape (n,), a permutation of range(n).

    Raises:
        ValueError: on wrong shapes or non-finite values.
    """
    return np.argsort(bearings(target_xy, pursuers_xy), kind="stable")


def neighbour_angles(target_xy: ArrayLike, pursuers_xy: ArrayLike) -> NDArray[np.float64]:
    """Angle at T (radians) from each pursuer counter-clockwise to its CCW neighbour.

    Entry i (indexed by pursuer index, not by sorted position) is the angle θ_iTj from P_i to the
    next pursuer P_j in :func:`bearing_order` (wrapping from the last to the first), in
    ``[0, 2*pi)``; tied bearings give 0. The entries sum to 2*pi up to float rounding. The only
    exception to the half-open range is the degenerate case where all pursuers share one bearing
    (including n = 1): the wrap-around entry is then 2*pi and the others 0. A pursuer exactly at
    T counts with bearing 0 (see :func:`bearings`).

    Args:
        target_xy: target position, shape (2,), metres.
        pursuers_xy: pursuer positions, shape (n, 2), metres.

    Returns:
        Array of shape (n,), radians.

    Raises:
        ValueError: on wrong shapes or non-finite values.
    """
    return _neighbour_angles(_as_target(target_xy), _as_pursuers(pursuers_xy, min_n=1))


def target_inside_polygon(target_xy: ArrayLike, pursuers_xy: ArrayLike) -> bool:
    """Whether T lies strictly inside the polygon of the pursuers taken in bearing order.

    Equivalent to: every neighbour angle < pi (and no pursuer sits exactly on T), which is also
    equivalent to T lying strictly inside the convex hull of the pursuers. A target on an edge
    (a neighbour angle of pi, within 1e-12 rad), on a vertex, or outside gives False.

    Args:
        target_xy: target position, shape (2,), metres.
        pursuers_xy: pursuer positions, shape (n, 2), metres, n >= 3.

    Returns:
        True if T is strictly inside.

    Raises:
        ValueError: on n < 3, wrong shapes or non-finite values.
    """
    return _inside(_as_target(target_xy), _as_pursuers(pursuers_xy, min_n=3))


def is_captured(
    target_xy: ArrayLike,
    pursuers_xy: ArrayLike,
    d_min: float = _DEFAULT.d_min_m,
    d_max: float = _DEFAULT.d_max_m,
    angle_tol_deg: float = _DEFAULT.angle_tol_deg,
) -> bool:
    """The capture condition, paper eq. (2) generalised to n >= 3 pursuers.

    True iff all of:

    - every pursuer distance satisfies ``d_min < d_Pi < d_max`` (strict, metres);
    - every neighbour angle (see :func:`neighbour_angles`) lies in
      ``[360/n - angle_tol_deg, 360/n + angle_tol_deg]`` degrees, bounds inclusive (compared with
      a 1e-9 degree tolerance so that configurations built exactly on a bound are accepted);
    - T is strictly inside the pursuers' polygon (:func:`target_inside_polygon`).

    Args:
        target_xy: target position, shape (2,), metres.
        pursuers_xy: pursuer positions, shape (n, 2), metres, n >= 3.
        d_min: lower (exclusive) bound of the capture band, metres.
        d_max: upper (exclusive) bound of the capture band, metres (the paper's d_success).
        angle_tol_deg: allowed deviation of each neighbour angle from 360/n, degrees, >= 0.

    Returns:
        True if the target is captured in this configuration.

    Raises:
        ValueError: on n < 3, wrong shapes, non-finite inputs, ``d_min < 0``,
            ``d_min >= d_max`` or a negative ``angle_tol_deg``.
    """
    t = _as_target(target_xy)
    p = _as_pursuers(pursuers_xy, min_n=3)
    d_min = float(d_min)
    d_max = float(d_max)
    angle_tol_deg = float(angle_tol_deg)
    for name, value in (("d_min", d_min), ("d_max", d_max), ("angle_tol_deg", angle_tol_deg)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")
    if d_min < 0.0:
        raise ValueError(f"d_min must be >= 0, got {d_min}")
    if d_min >= d_max:
        raise ValueError(f"d_min must be < d_max, got d_min={d_min}, d_max={d_max}")
    if angle_tol_deg < 0.0:
        raise ValueError(f"angle_tol_deg must be >= 0, got {angle_tol_deg}")

    return geometry(t, p).captured(d_min, d_max, angle_tol_deg)


def _encircled(t: NDArray[np.float64], p: NDArray[np.float64], angle_tol_deg: float) -> bool:
    return geometry(t, p).encircled(angle_tol_deg)


def encircled(
    target_xy: ArrayLike, pursuers_xy: ArrayLike, angle_tol_deg: float = _DEFAULT.angle_tol_deg
) -> bool:
    """The angular half of eq. (2): every neighbour angle within 360°/n ± tolerance, T inside.

    This is the "capture formation" (the encirclement is formed; the distance band may not hold yet).
    """
    if not (math.isfinite(angle_tol_deg) and angle_tol_deg >= 0.0):
        raise ValueError(f"angle_tol_deg must be finite and >= 0, got {angle_tol_deg}")
    return _encircled(
        _as_target(target_xy), _as_pursuers(pursuers_xy, min_n=3), float(angle_tol_deg)
    )


class CaptureHold:
    """Counts consecutive captured steps; reports capture after ``hold_steps`` in a row."""

    def __init__(self, hold_steps: int = _DEFAULT.hold_steps) -> None:
        """Create a counter that needs ``hold_steps`` (>= 1) consecutive captured steps."""
        hold_steps = operator.index(hold_steps)
        if hold_steps < 1:
            raise ValueError(f"hold_steps must be >= 1, got {hold_steps}")
        self.hold_steps = hold_steps
        self._streak = 0

    def update(self, captured_now: bool) -> bool:
        """Record one step; True once ``captured_now`` was True for ``hold_steps`` calls in a row.

        A False step resets the streak.
        """
        self._streak = self._streak + 1 if captured_now else 0
        return self._streak >= self.hold_steps

    def reset(self) -> None:
        """Forget the current streak (call at episode start)."""
        self._streak = 0


def ideal_capture_positions(
    target_xy: ArrayLike, radius_m: float, n: int, first_bearing_rad: float
) -> NDArray[np.float64]:
    """Ideal capture circle (paper section 2.3, Fig. 3), generalised to n pursuers.

    Point k (k = 0..n-1) is ``T + radius_m * (cos a_k, sin a_k)`` with
    ``a_k = first_bearing_rad + 2*pi*k/n``: evenly spaced, starting at ``first_bearing_rad`` and
    continuing counter-clockwise.

    For n = 3 with ``radius_m = d_P1`` and ``first_bearing_rad = α_1`` this reproduces the
    paper's formulas, in a different order: row 0 is the paper's P1 (bearing α_1), row 1 is the
    paper's P3 ``(x_T - d cos(α_1 - 60°), y_T - d sin(α_1 - 60°))`` (bearing α_1 + 120°), and
    row 2 is the paper's P2 ``(x_T + d cos(120° - α_1), y_T - d sin(120° - α_1))`` (bearing
    α_1 - 120° = α_1 + 240°). The paper's formulas place P2 clockwise of P1 despite its text
    saying the pursuers run counter-clockwise; here the rows always run counter-clockwise.

    Args:
        target_xy: target position, shape (2,), metres.
        radius_m: circle radius, metres, > 0.
        n: number of pursuers, >= 3.
        first_bearing_rad: world-frame bearing of the first point seen from T, radians.

    Returns:
        Array of shape (n, 2), metres.

    Raises:
        ValueError: on a bad ``target_xy``, non-finite or non-positive ``radius_m``, ``n < 3``
            or a non-finite ``first_bearing_rad``.
    """
    t = _as_target(target_xy)
    radius_m = float(radius_m)
    first_bearing_rad = float(first_bearing_rad)
    n = operator.index(n)
    if not math.isfinite(radius_m) or radius_m <= 0.0:
        raise ValueError(f"radius_m must be finite and > 0, got {radius_m}")
    if n < 3:
        raise ValueError(f"n must be >= 3, got {n}")
    if not math.isfinite(first_bearing_rad):
        raise ValueError(f"first_bearing_rad must be finite, got {first_bearing_rad}")
    a = first_bearing_rad + TWO_PI * np.arange(n) / n
    return t + radius_m * np.stack([np.cos(a), np.sin(a)], axis=1)
