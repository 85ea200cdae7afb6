"""The siege task's rules over W worlds at once: the one copy of them.

The capture geometry, the capture test, the terminations, the reward terms, the episode
bookkeeping and the observation are numba kernels over arrays with a leading world axis. The single
task (:class:`siege_mj.task.task.SiegeTask`) runs them with W = 1 and the batched task
(:class:`siege_mj.task.worlds.SiegeWorlds`) with W worlds, so there is no second copy to drift.

Each kernel loops over the worlds and computes a world from that world's rows alone, in the same
scalar operations whatever W is, so world w of a batch is bit for bit the single task given the
same state (``tests/test_worlds.py``). The scalar formulas are the ones docs/design.md section 1
defines; :mod:`siege_mj.task.capture` documents them and keeps the public, validated
one-configuration functions. The evader is a component of its own (:mod:`siege_mj.task.evaders`),
with its own kernel and parameter vector.

A configuration is passed as :class:`RuleParams`, a float64 vector with named slots, so that a
kernel takes one array instead of twenty scalars (a numba call costs per argument).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from siege_mj.config import OBSERVATIONS, REWARD_KINDS, TaskConfig
from siege_mj.geometry import TWO_PI
from siege_mj.task.kernels import jit, wrap

# Inclusive angle bounds of the capture test are widened by this much (degrees) so that a
# configuration built to sit exactly on a bound is accepted despite float rounding.
ANGLE_EDGE_TOL_DEG = 1e-9
# "Strictly inside" needs every neighbour angle below π by more than this (radians).
INSIDE_TOL_RAD = 1e-12
# CPython's math.degrees and math.radians multiply by these constants.
_RAD_TO_DEG = 180.0 / math.pi
_DEG_TO_RAD = math.pi / 180.0

# The kernels' codes of the reward and observation kinds (config.py lists the choices): fixed
# here, because a cached kernel compares with the literal codes, which a change of another
# module's order would not recompile.
REWARD_CODES = {"traditional": 0, "paper": 1, "shaped": 2}
OBSERVATION_CODES = {"paper": 0, "paper_bearing": 1, "relative": 2}
if set(REWARD_CODES) != set(REWARD_KINDS) or set(OBSERVATION_CODES) != set(OBSERVATIONS):
    raise ImportError("rules.py's kernel codes and config.py's choice lists name other kinds")
# Outcome codes of the kernels; 0 is "running". "diverged" is set by the batched task, not here.
OUTCOME_CODES = ("", "collision", "too_far", "captured", "escaped", "timeout", "diverged")
RUNNING, COLLISION, TOO_FAR, CAPTURED, ESCAPED, TIMEOUT, DIVERGED = range(7)
# The reward terms of each kind, in the order the reward sums them.
REWARD_TERMS = {
    "traditional": ("distance_sum", "capture", "collision", "too_far"),
    "paper": ("distance", "angle", "time", "capture", "collision", "too_far"),
    "shaped": ("shaping", "capture", "collision", "too_far"),
}
MAX_TERMS = 6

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
    REWARD_KIND,
    ANGLE_IN_DEGREES,
    DISTANCE_WEIGHT,
    ANGLE_WEIGHT,
    TIME_PENALTY,
    CAPTURE_REWARD,
    COLLISION_PENALTY,
    TOO_FAR_PENALTY,
    SHAPING_GAMMA,
    OBSERVATION_KIND,
    INVOLVED_CREDIT,
    N_PARAMS,
) = range(20)


def rule_params(task: TaskConfig) -> np.ndarray:
    """The (N_PARAMS,) parameter vector of a task configuration (read-only)."""
    cap, reward, evader = task.capture, task.reward, task.evader
    p = np.zeros(N_PARAMS)
    p[D_MIN], p[D_MAX], p[ANGLE_TOL_DEG] = cap.d_min_m, cap.d_max_m, cap.angle_tol_deg
    p[HOLD_STEPS] = cap.hold_steps
    p[COLLISION_M], p[TOO_FAR_M] = task.collision_distance_m, task.too_far_distance_m
    p[ENDPOINT_REACHED_M], p[MAX_STEPS] = evader.endpoint_reached_m, task.max_steps
    p[REWARD_KIND] = REWARD_CODES[reward.kind]
    p[ANGLE_IN_DEGREES] = reward.angle_unit == "degrees"
    p[DISTANCE_WEIGHT], p[ANGLE_WEIGHT] = reward.distance_weight, reward.angle_weight
    p[TIME_PENALTY], p[CAPTURE_REWARD] = reward.time_penalty, reward.capture_reward
    p[COLLISION_PENALTY], p[TOO_FAR_PENALTY] = reward.collision_penalty, reward.too_far_penalty
    p[SHAPING_GAMMA] = reward.shaping_gamma
    p[OBSERVATION_KIND] = OBSERVATION_CODES[task.observation]
    p[INVOLVED_CREDIT] = reward.collision_credit == "involved"
    p.setflags(write=False)
    return p


@functools.cache
def observation_params(kind: str) -> np.ndarray:
    """A parameter vector that sets only the observation kind (what :func:`observe` reads)."""
    p = np.zeros(N_PARAMS)
    p[OBSERVATION_KIND] = OBSERVATION_CODES[kind]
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


# -- reward ----------------------------------------------------------------------------------


@jit
def _distance_reward(d: float, d_min: float, d_max: float) -> float:
    """R_Pi of eq. (13), typos fixed (docs/design.md): ≤ 0 outside the band, a small bump inside."""
    if d <= d_min:
        return -(d_min - d)
    if d <= d_max:
        return -(d - d_min) * (d - d_max)
    return -(math.exp(d - d_max) - 1.0)


@jit
def _angle_reward(theta: float, low: float, high: float) -> float:
    """R_angle_i of eq. (14): 1 inside [low, high], minus the squared excess outside."""
    if theta < low:
        return -((theta - low) ** 2)
    if theta > high:
        return -((theta - high) ** 2)
    return 1.0


@jit
def _paper_parts(params, dist, angles, w, r_distance, r_angle) -> None:
    """(R_Pi, R_angle_i) per pursuer; the ideal neighbour angle is 360°/n ± the tolerance."""
    n = dist.shape[1]
    ideal = 360.0 / n
    low_deg, high_deg = ideal - params[ANGLE_TOL_DEG], ideal + params[ANGLE_TOL_DEG]
    degrees = params[ANGLE_IN_DEGREES] != 0.0
    low, high = (low_deg, high_deg) if degrees else (low_deg * _DEG_TO_RAD, high_deg * _DEG_TO_RAD)
    for i in range(n):
        r_distance[i] = _distance_reward(dist[w, i], params[D_MIN], params[D_MAX])
        a = angles[w, i] * _RAD_TO_DEG if degrees else angles[w, i]
        r_angle[i] = _angle_reward(a, low, high)


@jit
def _dense(params, dist, angles, w, out, r_distance, r_angle) -> None:
    """The paper's dense individual reward per pursuer, 0.6 R_Pi + 0.4 R_angle_i (Φ of shaped)."""
    _paper_parts(params, dist, angles, w, r_distance, r_angle)
    for i in range(dist.shape[1]):
        out[w, i] = params[DISTANCE_WEIGHT] * r_distance[i] + params[ANGLE_WEIGHT] * r_angle[i]


@jit
def _reward(
    params,
    dist,
    angles,
    w,
    captured,
    collided,
    too_far,
    terminal,
    previous_dense,
    terms,
    weights,
    individual,
    cooperative,
    r_distance,
    r_angle,
    dense,
    involved,
) -> float:
    """One step's reward of world w: its terms and weights (REWARD_TERMS order), the
    individual/cooperative split; updates ``previous_dense`` for the shaped reward. ``involved``
    (n,) flags the pursuers in a collision, who alone share its penalty under INVOLVED_CREDIT
    (in equal parts, so the individual terms plus the cooperative one still sum to the reward)."""
    n = dist.shape[1]
    kind = int(params[REWARD_KIND])
    events = (1.0 if captured else 0.0, 1.0 if collided else 0.0, 1.0 if too_far else 0.0)
    event_weights = (params[CAPTURE_REWARD], params[COLLISION_PENALTY], params[TOO_FAR_PENALTY])
    by_involved = params[INVOLVED_CREDIT] != 0.0
    coop = 0.0
    for k in range(3):
        if not (k == 1 and by_involved):
            coop += event_weights[k] * events[k]
    if kind == 0:  # traditional
        total = 0.0
        for i in range(n):
            total += dist[w, i]
            individual[w, i] = -dist[w, i]
        terms[w, 0], weights[w, 0], first = total, -1.0, 1
    else:
        _paper_parts(params, dist, angles, w, r_distance, r_angle)
        for i in range(n):
            dense[i] = params[DISTANCE_WEIGHT] * r_distance[i] + params[ANGLE_WEIGHT] * r_angle[i]
        if kind == 1:  # paper
            sum_distance, sum_angle = 0.0, 0.0
            for i in range(n):
                sum_distance += r_distance[i]
                sum_angle += r_angle[i]
                individual[w, i] = dense[i]
            terms[w, 0], terms[w, 1], terms[w, 2] = sum_distance, sum_angle, 1.0
            weights[w, 0], weights[w, 1] = params[DISTANCE_WEIGHT], params[ANGLE_WEIGHT]
            weights[w, 2], first = params[TIME_PENALTY], 3
            coop += params[TIME_PENALTY]
        else:  # shaped: γΦ(s') − Φ(s) per pursuer, Φ = 0 at a terminal state (Ng et al., 1999)
            total = 0.0
            gamma = params[SHAPING_GAMMA]
            for i in range(n):
                individual[w, i] = (0.0 if terminal else gamma * dense[i]) - previous_dense[w, i]
                total += individual[w, i]
                previous_dense[w, i] = dense[i]
            terms[w, 0], weights[w, 0], first = total, 1.0, 1
    if collided and by_involved:
        count = 0
        for i in range(n):
            count += involved[i]
        for i in range(n):
            if involved[i]:
                individual[w, i] += params[COLLISION_PENALTY] / count
    for k in range(3):
        terms[w, first + k], weights[w, first + k] = events[k], event_weights[k]
    cooperative[w] = coop
    reward = 0.0
    for k in range(first + 3):
        reward += weights[w, k] * terms[w, k]
    return reward


@jit
def _involved_in_collision(dist, pair_d, w, collision_m, involved) -> None:
    """Flag into ``involved`` (n,) the pursuers of world w within ``collision_m`` of the target or
    of a teammate (pairs in :func:`_geometry`'s order)."""
    n = dist.shape[1]
    for i in range(n):
        involved[i] = dist[w, i] <= collision_m
    k = 0
    for i in range(n):
        for j in range(i + 1, n):
            if pair_d[w, k] <= collision_m:
                involved[i] = involved[j] = True
            k += 1


# -- kernels ---------------------------------------------------------------------------------


@jit
def begin(params, target, pursuers, worlds, previous_dense, out) -> None:
    """At the start of the episodes of ``worlds``: their geometry into ``out`` (a
    :class:`Judgement`'s arrays) and the shaped reward's first potential into ``previous_dense``."""
    dist, bear, angles, pair_d, pair_a, inside, _, _ = out
    n = pursuers.shape[1]
    order = np.empty(n, np.int64)
    r_distance, r_angle = np.empty(n), np.empty(n)
    for w in worlds:
        inside[w] = _geometry(target, pursuers, w, dist, bear, angles, pair_d, pair_a, order)
        _capture_flags(params, out, w)
        _dense(params, dist, angles, w, previous_dense, r_distance, r_angle)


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
    previous_dense,
    geometry,
    outcome,
    reward,
    terms,
    weights,
    individual,
    cooperative,
    observation,
) -> None:
    """After a control step of the active worlds: capture, terminations, reward and bookkeeping.

    ``target`` (W, 3) and ``pursuers`` (W, n, 3) are the true poses now, ``before`` (W, n, 3) the
    pursuers' poses before the step, ``time_s`` (W,) the clocks. Updates the episode state
    (``steps``, the capture ``streak``, ``path_length``, the first ``formation_time`` and the
    ``capture_time``, NaN until they happen, and ``previous_dense``) and writes ``geometry`` (the
    :class:`Judgement` arrays), ``outcome`` (an OUTCOME_CODES index), ``reward``, ``terms``,
    ``weights``, ``individual`` and ``cooperative``.

    Terminations in priority order: collision (any distance ≤ collision_distance_m), too_far (any
    pursuer ≥ too_far_distance_m from the target), captured (eq. 2 held for hold_steps steps in a
    row), escaped (target at its endpoint); timeout after max_steps steps.

    ``observation`` is () or, when the pursuers observe the true poses, (target speeds (W,),
    pursuer speeds (W, n), low, high, out): then each world's observation is written too (one call
    instead of two: every call's cost grows after the physics has evicted the caches).
    """
    dist, bear, angles, pair_d, pair_a, inside, encircled, captured_now = geometry
    n = pursuers.shape[1]
    order = np.empty(n, np.int64)
    r_distance, r_angle, dense = np.empty(n), np.empty(n), np.empty(n)
    involved = np.zeros(n, np.bool_)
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
        terminal = outcome[w] != RUNNING and outcome[w] != TIMEOUT
        if captured:
            capture_time[w] = time_s[w]
        reward[w] = _reward(
            params,
            dist,
            angles,
            w,
            captured,
            collided,
            too_far,
            terminal,
            previous_dense,
            terms,
            weights,
            individual,
            cooperative,
            r_distance,
            r_angle,
            dense,
            involved,
        )
        if len(observation):
            target_speed, pursuer_speeds, low, high, out = observation
            _observe_world(
                params, target, pursuers, target_speed, pursuer_speeds, geometry, w, low, high, out
            )


@jit
def observe(
    params, target, pursuers, target_speed, pursuer_speeds, geometry, worlds, low, high, out
) -> None:
    """The observation (eq. 12 or a variant, :mod:`siege_mj.task.observation`) of ``worlds``.

    ``target``/``pursuers`` are the poses the pursuers observe, and ``geometry`` (a
    :class:`Judgement`'s arrays) must be theirs: the true poses' geometry without measurement
    noise, else :func:`measure_geometry` of the measured ones. Values are computed in float64, cast
    to float32 and clipped to [``low``, ``high``].
    """
    for w in worlds:
        _observe_world(
            params, target, pursuers, target_speed, pursuer_speeds, geometry, w, low, high, out
        )


@jit
def _observe_world(
    params, target, pursuers, target_speed, pursuer_speeds, geometry, w, low, high, out
) -> None:
    """:func:`observe` of world w."""
    dist, bear, _, pair_d, pair_a, _, _, _ = geometry
    kind = int(params[OBSERVATION_KIND])
    n, pairs = pursuers.shape[1], pair_d.shape[1]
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
    if kind != 2:
        for i in range(n):
            out[w, k] = wrap(pursuers[w, i, 2])
            k += 1
        out[w, k] = wrap(target[w, 2])
        k += 1
    if kind != 0:
        for i in range(n):
            # The pursuer -> target direction is the target -> pursuer bearing plus π.
            relative = bear[w, i] + math.pi - pursuers[w, i, 2]
            out[w, k], out[w, k + 1] = math.sin(relative), math.cos(relative)
            k += 2
    if kind == 2:
        for i in range(n):
            side = bear[w, i] - target[w, 2]
            out[w, k], out[w, k + 1] = math.sin(side), math.cos(side)
            k += 2
    for k in range(out.shape[1]):
        if out[w, k] < low[k]:
            out[w, k] = low[k]
        if out[w, k] > high[k]:
            out[w, k] = high[k]


@jit
def measure_geometry(target, pursuers, worlds, out) -> None:
    """The geometry of ``worlds`` into ``out`` (a :class:`Judgement`'s arrays; capture flags
    untouched): what :func:`observe` needs of measured poses."""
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

    def __init__(self, n_worlds: int, n_pursuers: int) -> None:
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
        self.reward = np.zeros(n_worlds)
        self.terms = np.zeros((n_worlds, MAX_TERMS))
        self.weights = np.zeros((n_worlds, MAX_TERMS))
        self.individual = np.zeros(shape)
        self.cooperative = np.zeros(n_worlds)
