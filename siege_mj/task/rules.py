"""The siege task's rules over W worlds at once: the one copy of them.

The capture geometry, the capture test, the terminations and the episode bookkeeping are numba
kernels over arrays with a leading world axis. The single
task (:class:`siege_mj.task.task.SiegeTask`) runs them with W = 1 and the batched task
(:class:`siege_mj.task.worlds.SiegeWorlds`) with W worlds, so there is no second copy to drift.

Each kernel loops over the worlds and computes a world from that world's rows alone, in the same
scalar operations whatever W is, so world w of a batch is bit for bit the single task given the
same state (``tests/test_worlds.py``). The scalar formulas are the ones docs/design.md section 1
defines; :mod:`siege_mj.task.capture` documents them and keeps the public, validated
one-configuration functions. The evader, the reward and the observation are components of their
own (:mod:`siege_mj.task.evaders`, :mod:`siege_mj.task.rewards`, :mod:`siege_mj.task.observations`),
each with its kernel and parameter vector.

A configuration is passed as :class:`RuleParams`, a float64 vector with named slots, so that a
kernel takes one array instead of eight scalars (a numba call costs per argument).
"""

from __future__ import annotations

import math

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.geometry import TWO_PI
from siege_mj.task.kernels import jit, wrap

# Inclusive angle bounds of the capture test are widened by this much (degrees) so that a
# configuration built to sit exactly on a bound is accepted despite float rounding.
ANGLE_EDGE_TOL_DEG = 1e-9
# "Strictly inside" needs every neighbour angle below π by more than this (radians).
INSIDE_TOL_RAD = 1e-12
# CPython's math.degrees multiplies by this constant.
_RAD_TO_DEG = 180.0 / math.pi

# Outcome codes of the kernels; 0 is "running". "diverged" is set by the batched task, not here.
OUTCOME_CODES = ("", "collision", "too_far", "captured", "escaped", "timeout", "diverged")
RUNNING, COLLISION, TOO_FAR, CAPTURED, ESCAPED, TIMEOUT, DIVERGED = range(7)
# Slots of the parameter vector.
(
    D_MIN,
    D_MAX,
    ANGLE_TOL_DEG,
    HOLD_STEPS,
    COLLISION_M,
    TOO_FAR_M,
    ENDPOINT_REACHED_M,
    MAX_STEPS,
    N_PARAMS,
) = range(9)


def rule_params(task: TaskConfig) -> np.ndarray:
    """The (N_PARAMS,) parameter vector of a task configuration (read-only)."""
    cap = task.capture
    p = np.zeros(N_PARAMS)
    p[D_MIN], p[D_MAX], p[ANGLE_TOL_DEG] = cap.d_min_m, cap.d_max_m, cap.angle_tol_deg
    p[HOLD_STEPS] = cap.hold_steps
    p[COLLISION_M], p[TOO_FAR_M] = task.collision_distance_m, task.too_far_distance_m
    p[ENDPOINT_REACHED_M], p[MAX_STEPS] = task.evader.endpoint_reached_m, task.max_steps
    p.setflags(write=False)
    return p


# -- capture geometry ------------------------------------------------------------------------


@jit
def _geometry(target, pursuers, w, dist, bear, angles, pair_d, pair_a, order) -> bool:
    """World w's distances, bearings, neighbour angles, pair distances and pair angles into the
    output rows; returns whether the target is strictly inside the pursuers' polygon."""
    n = pursuers.shape[1]
    tx, ty = target[w, 0], target[w, 1]
    for i in range(n):
        dx, dy = pursuers[w, i, 0] - tx, pursuers[w, i, 1] - ty
        dist[w, i] = math.hypot(dx, dy)
        b = math.atan2(dy, dx)
        # atan2 returns (-π, π]; fold +π onto -π for the half-open range [-π, π).
        bear[w, i] = b - TWO_PI if b >= math.pi else b
    # Stable insertion sort by bearing: ties keep pursuer index order.
    for i in range(n):
        order[i] = i
    for i in range(1, n):
        k, j = order[i], i - 1
        while j >= 0 and bear[w, order[j]] > bear[w, k]:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = k
    for k in range(n - 1):
        angles[w, order[k]] = bear[w, order[k + 1]] - bear[w, order[k]]
    # The wrap-around gap closes the circle, so the gaps always sum to 2π.
    angles[w, order[n - 1]] = TWO_PI - (bear[w, order[n - 1]] - bear[w, order[0]])
    k = 0
    for i in range(n):
        for j in range(i + 1, n):
            pair_d[w, k] = math.hypot(
                pursuers[w, i, 0] - pursuers[w, j, 0], pursuers[w, i, 1] - pursuers[w, j, 1]
            )
            pair_a[w, k] = abs(wrap(bear[w, j] - bear[w, i]))
            k += 1
    inside = n >= 3
    for i in range(n):
        if not (dist[w, i] > 0.0 and angles[w, i] < math.pi - INSIDE_TOL_RAD):
            inside = False
    return inside


@jit
def encircled_row(angles, inside, angle_tol_deg) -> bool:
    """Every neighbour angle of (n,) ``angles`` within 360°/n ± ``angle_tol_deg`` (inclusive), and
    the target inside the polygon: the capture formation."""
    if not inside:
        return False
    ideal = 360.0 / angles.shape[0]
    slack = angle_tol_deg + ANGLE_EDGE_TOL_DEG
    for a in angles:  # noqa: SIM110 (numba compiles loops, not generators)
        if not abs(a * _RAD_TO_DEG - ideal) <= slack:
            return False
    return True


@jit
def in_band_row(distances, d_min, d_max) -> bool:
    """Every distance of (n,) ``distances`` strictly inside (d_min, d_max): eq. (2)'s band."""
    for d in distances:  # noqa: SIM110
        if not (d_min < d < d_max):
            return False
    return True


@jit
def _capture_flags(params, geometry, w) -> None:
    """World w's encircled and captured-now flags from its geometry."""
    dist, _, angles, _, _, inside, encircled, captured_now = geometry
    encircled[w] = encircled_row(angles[w], inside[w], params[ANGLE_TOL_DEG])
    captured_now[w] = encircled[w] and in_band_row(dist[w], params[D_MIN], params[D_MAX])


# -- terminations ----------------------------------------------------------------------------


@jit
def _involved_in_collision(dist, pair_d, w, collision_m, involved) -> None:
    """Flag into ``involved`` (W, n) the pursuers of world w within ``collision_m`` of the target
    or of a teammate (pairs in :func:`_geometry`'s order)."""
    n = dist.shape[1]
    for i in range(n):
        involved[w, i] = dist[w, i] <= collision_m
    k = 0
    for i in range(n):
        for j in range(i + 1, n):
            if pair_d[w, k] <= collision_m:
                involved[w, i] = involved[w, j] = True
            k += 1


# -- kernels ---------------------------------------------------------------------------------


@jit
def begin(params, target, pursuers, worlds, out) -> None:
    """At the start of the episodes of ``worlds``: their geometry and capture flags into ``out``
    (a :class:`Judgement`'s geometry)."""
    dist, bear, angles, pair_d, pair_a, inside, _, _ = out
    order = np.empty(pursuers.shape[1], np.int64)
    for w in worlds:
        inside[w] = _geometry(target, pursuers, w, dist, bear, angles, pair_d, pair_a, order)
        _capture_flags(params, out, w)


@jit
def judge(
    params,
    target,
    pursuers,
    before,
    endpoint,
    time_s,
    active,
    steps,
    streak,
    path_length,
    formation_time,
    capture_time,
    geometry,
    outcome,
    events,
    involved,
    terminal,
) -> None:
    """After a control step of the active worlds: capture, terminations and bookkeeping.

    ``target`` (W, 3) and ``pursuers`` (W, n, 3) are the true poses now, ``before`` (W, n, 3) the
    pursuers' poses before the step, ``time_s`` (W,) the clocks. Updates the episode state
    (``steps``, the capture ``streak``, ``path_length``, the first ``formation_time`` and the
    ``capture_time``, NaN until they happen) and writes ``geometry`` (the :class:`Judgement`
    arrays), ``outcome`` (an OUTCOME_CODES index) and what the reward reads: ``events`` (W, 3), the
    captured, collided and too-far flags as 1.0 or 0.0; ``involved`` (W, n), the pursuers in a
    collision (written on a collision only); ``terminal`` (W,), an end other than the timeout.

    Terminations in priority order: collision (any distance ≤ collision_distance_m), too_far (any
    pursuer ≥ too_far_distance_m from the target), captured (eq. 2 held for hold_steps steps in a
    row), escaped (target at its endpoint); timeout after max_steps steps.
    """
    dist, bear, angles, pair_d, pair_a, inside, encircled, captured_now = geometry
    n = pursuers.shape[1]
    order = np.empty(n, np.int64)
    for w in range(target.shape[0]):
        if not active[w]:
            continue
        steps[w] += 1
        for i in range(n):
            path_length[w, i] += math.hypot(
                pursuers[w, i, 0] - before[w, i, 0], pursuers[w, i, 1] - before[w, i, 1]
            )
        inside[w] = _geometry(target, pursuers, w, dist, bear, angles, pair_d, pair_a, order)
        _capture_flags(params, geometry, w)
        if encircled[w] and math.isnan(formation_time[w]):
            formation_time[w] = time_s[w]
        closest, farthest = math.inf, -math.inf
        for i in range(n):
            closest, farthest = min(closest, dist[w, i]), max(farthest, dist[w, i])
        for k in range(pair_d.shape[1]):
            closest = min(closest, pair_d[w, k])
        collided = closest <= params[COLLISION_M]
        if collided:
            _involved_in_collision(dist, pair_d, w, params[COLLISION_M], involved)
        too_far = farthest >= params[TOO_FAR_M]
        streak[w] = streak[w] + 1 if captured_now[w] else 0
        captured = streak[w] >= params[HOLD_STEPS] and not collided and not too_far
        escaped = (
            math.hypot(endpoint[w, 0] - target[w, 0], endpoint[w, 1] - target[w, 1])
            <= params[ENDPOINT_REACHED_M]
        )
        if collided:
            outcome[w] = COLLISION
        elif too_far:
            outcome[w] = TOO_FAR
        elif captured:
            outcome[w] = CAPTURED
        elif escaped:
            outcome[w] = ESCAPED
        elif steps[w] >= params[MAX_STEPS]:
            outcome[w] = TIMEOUT
        else:
            outcome[w] = RUNNING
        terminal[w] = outcome[w] != RUNNING and outcome[w] != TIMEOUT
        if captured:
            capture_time[w] = time_s[w]
        events[w, 0] = 1.0 if captured else 0.0
        events[w, 1] = 1.0 if collided else 0.0
        events[w, 2] = 1.0 if too_far else 0.0


@jit
def measure_geometry(target, pursuers, worlds, out) -> None:
    """The geometry of ``worlds`` into ``out`` (a :class:`Judgement`'s arrays; capture flags
    untouched): what an observation needs of measured poses."""
    dist, bear, angles, pair_d, pair_a, inside, _, _ = out
    order = np.empty(pursuers.shape[1], np.int64)
    for w in worlds:
        inside[w] = _geometry(target, pursuers, w, dist, bear, angles, pair_d, pair_a, order)


class Judgement:
    """Preallocated (W, ...) outputs of the kernels for W worlds of n pursuers.

    ``geometry`` is the tuple the kernels take: distances, bearings, neighbour angles (n each), pair
    distances and pair angles (n(n−1)/2 each, ``itertools.combinations`` order), and the inside,
    encircled and captured-now flags.
    """

    def __init__(self, n_worlds: int, n_pursuers: int, n_terms: int = 0) -> None:
        pairs = n_pursuers * (n_pursuers - 1) // 2
        shape, pair_shape = (n_worlds, n_pursuers), (n_worlds, pairs)
        self.distances, self.bearings, self.neighbour_angles = (np.zeros(shape) for _ in range(3))
        self.pair_distances, self.pair_angles = np.zeros(pair_shape), np.zeros(pair_shape)
        self.inside, self.encircled, self.captured_now = (
            np.zeros(n_worlds, dtype=bool) for _ in range(3)
        )
        self.geometry = (
            self.distances,
            self.bearings,
            self.neighbour_angles,
            self.pair_distances,
            self.pair_angles,
            self.inside,
            self.encircled,
            self.captured_now,
        )
        self.outcome = np.zeros(n_worlds, dtype=np.int64)
        self.events = np.zeros((n_worlds, 3))
        self.involved = np.zeros(shape, dtype=bool)
        self.terminal = np.zeros(n_worlds, dtype=bool)
        self.reward = np.zeros(n_worlds)
        self.terms = np.zeros((n_worlds, n_terms))  # the reward's terms and weights
        self.weights = np.zeros((n_worlds, n_terms))
        self.individual = np.zeros(shape)
        self.cooperative = np.zeros(n_worlds)
