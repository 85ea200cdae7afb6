"""The state vector of eq. (12), generalized to n pursuers, and the bearing variant.

Order (n = 3 gives the paper's 16 values):

1. d_Pi, i = 1..n: pursuer-target distances, m
2. d_ij for pairs (1,2), (1,3), ..., (n-1,n): pursuer-pursuer distances, m
3. θ_iTj for the same pairs: unsigned angle at the target between pursuers i and j, rad in [0, π]
4. v_Ti, i = 1..n: forward speed of pursuer i minus the target's, m/s
5. θ_i, i = 1..n, then θ_T: world-frame yaws, rad in [-π, π)

``paper_bearing`` appends, per pursuer, sin and cos of the target's bearing in that pursuer's own
frame (2n values): eq. (12) gives no direction to the target (docs/design.md, "Two traps").

``relative`` is invariant to rotating and translating the whole scene: blocks 1-4, then per pursuer
sin and cos of its bearing to the target in its own frame (as ``paper_bearing``), then per pursuer
sin and cos of where it stands around the target, measured from the target's heading (its side,
which the unsigned block 3 does not tell). Block 5's world-frame yaws are left out: a policy that
reads them has to relearn the task for every direction the scene can face.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.geometry import wrap_angle
from siege_mj.task import capture, observations, rules


def observation_parts(kind: str, n_pursuers: int) -> dict[str, tuple[int, ...]]:
    """The named blocks of observation ``kind``'s vector, in order, with their shapes.

    The one home of a layout is its registered :class:`~siege_mj.task.observations.Observation`:
    :func:`observation_size`, the dm_env adapter's named observations and the entity-attention
    critic's tokens (:func:`observation_layout`) all follow from it.
    """
    return observations.get(kind).parts(n_pursuers)


def observation_layout(kind: str, n_pursuers: int) -> dict[str, list[int]]:
    """``{block: [start, stop]}`` index ranges of the flat vector (JSON-ready, for policy kwargs)."""
    layout, start = {}, 0
    for name, shape in observation_parts(kind, n_pursuers).items():
        stop = start + math.prod(shape)
        layout[name] = [start, stop]
        start = stop
    return layout


def observation_size(kind: str, n_pursuers: int) -> int:
    """Length of the observation vector."""
    return observations.get(kind).size(n_pursuers)


def observation_bounds(kind: str, n_pursuers: int) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds; observations are clipped to them (they only bind beyond any episode's range)."""
    return observations.get(kind).bounds(n_pursuers)


def pair_angles_at_target(target_xy: np.ndarray, pursuers_xy: np.ndarray) -> np.ndarray:
    """Unsigned angle at the target between each pursuer pair, in ``capture.pair_indices`` order."""
    return np.array(capture.geometry(target_xy, pursuers_xy).pair_angles)


def target_bearing_in_pursuer_frame(target_xy: np.ndarray, pursuer_poses: np.ndarray) -> np.ndarray:
    """(n,) bearing of the target relative to each pursuer's heading, rad."""
    offset = target_xy - pursuer_poses[:, :2]
    return wrap_angle(np.arctan2(offset[:, 1], offset[:, 0]) - pursuer_poses[:, 2])


def observe(
    kind: str,
    target_pose: np.ndarray,
    pursuer_poses: np.ndarray,
    target_speed_mps: float,
    pursuer_speeds_mps: np.ndarray,
) -> np.ndarray:
    """The observation vector (float32) of ``kind`` (a registered observation: ``paper``,
    ``paper_bearing``, ``relative``, ...) of one scene."""
    pursuers = np.asarray(pursuer_poses, dtype=float)
    return observe_worlds(
        kind,
        np.asarray(target_pose, dtype=float).reshape(1, 3),
        pursuers.reshape(1, len(pursuers), 3),
        np.array([float(target_speed_mps)]),
        np.asarray(pursuer_speeds_mps, dtype=float).reshape(1, len(pursuers)),
    )[0]


def observe_worlds(
    kind: str,
    target_poses: np.ndarray,
    pursuer_poses: np.ndarray,
    target_speeds_mps: np.ndarray,
    pursuer_speeds_mps: np.ndarray,
) -> np.ndarray:
    """(W, obs) observations of ``kind`` for W worlds: (W, 3) target poses, (W, n, 3) pursuer
    poses, (W,) and (W, n) forward speeds; the observation's own kernel. An observation with
    parameters reads them off the default task; the worlds pass their task's."""
    target = np.ascontiguousarray(target_poses, dtype=float)
    pursuers = np.ascontiguousarray(pursuer_poses, dtype=float)
    w, n = pursuers.shape[:2]
    judgement = rules.Judgement(w, n)
    worlds = np.arange(w)
    rules.measure_geometry(target, pursuers, worlds, judgement.geometry)
    observation = observations.get(kind)
    low, high = observation.bounds(n)
    out = np.empty((w, observation.size(n)), np.float32)
    observation.kernel(
        _default_params(kind, n),
        target,
        pursuers,
        np.ascontiguousarray(target_speeds_mps, dtype=float),
        np.ascontiguousarray(pursuer_speeds_mps, dtype=float),
        judgement.geometry,
        worlds,
        low,
        high,
        out,
    )
    return out


@functools.cache
def _default_params(kind: str, n_pursuers: int) -> np.ndarray:
    return observations.get(kind).params(TaskConfig(n_pursuers=n_pursuers, observation=kind))


# -- ego-centric, per agent (the multi-agent envs) --------------------------------------------------

EGO_SELF_FEATURES = (
    "target_distance_m",
    "sin_target_bearing",
    "cos_target_bearing",
    "sin_target_heading",  # the target's yaw relative to the agent's
    "cos_target_heading",
    "target_speed_mps",
    "own_speed_mps",
)
EGO_MATE_FEATURES = (
    "x_m",  # the teammate's position in the agent's frame (x forward)
    "y_m",
    "target_distance_m",  # the teammate's distance to the target
    "sin_angle_at_target",  # the angle at the target from the agent to the teammate
    "cos_angle_at_target",
    "sin_heading",  # the teammate's yaw relative to the agent's
    "cos_heading",
    "speed_mps",
)


def ego_observation_size(n_pursuers: int) -> int:
    """Length of one agent's ego observation: its own block, then one block per teammate."""
    return len(EGO_SELF_FEATURES) + len(EGO_MATE_FEATURES) * (n_pursuers - 1)


def ego_observation_bounds(n_pursuers: int) -> tuple[np.ndarray, np.ndarray]:
    """Sines and cosines in [-1, 1]; positions, distances and speeds unbounded."""
    trig = [name.startswith(("sin_", "cos_")) for name in EGO_SELF_FEATURES]
    trig += [name.startswith(("sin_", "cos_")) for name in EGO_MATE_FEATURES] * (n_pursuers - 1)
    high = np.where(trig, 1.0, np.inf).astype(np.float32)
    return -high, high


def ego_observations(
    target_pose: np.ndarray,
    pursuer_poses: np.ndarray,
    target_speed: float,
    pursuer_speeds: np.ndarray,
) -> np.ndarray:
    """(n, ego_observation_size(n)) float32: each pursuer's view in its own frame.

    Row i: the target (distance, bearing, relative heading, speed) and its own speed, then its
    teammates as a set of equal blocks, ordered counter-clockwise around the target starting from
    i (a canonical order; a set network ignores it). Nothing in it depends on the teammates'
    indices, and its layout depends on n only through the number of blocks, so one network that
    attends over the blocks can act at any team size.
    """
    n = len(pursuer_poses)
    xy, yaw = pursuer_poses[:, :2], pursuer_poses[:, 2]
    to_target = target_pose[:2] - xy  # (n, 2)
    distance = np.hypot(to_target[:, 0], to_target[:, 1])
    bearing = np.arctan2(to_target[:, 1], to_target[:, 0]) - yaw
    heading = target_pose[2] - yaw
    own = np.stack(
        [
            distance,
            np.sin(bearing),
            np.cos(bearing),
            np.sin(heading),
            np.cos(heading),
            np.full(n, target_speed),
            pursuer_speeds,
        ],
        axis=1,
    )
    around = np.arctan2(-to_target[:, 1], -to_target[:, 0])  # each pursuer's angle seen from T
    out = np.empty((n, ego_observation_size(n)), dtype=np.float32)
    out[:, : own.shape[1]] = own
    for i in range(n):
        mates = np.array([j for j in range(n) if j != i], dtype=np.int64)
        angle = np.mod(around[mates] - around[i], 2 * np.pi)
        mates, angle = mates[np.argsort(angle, kind="stable")], np.sort(angle, kind="stable")
        offset = xy[mates] - xy[i]
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        relative = yaw[mates] - yaw[i]
        blocks = np.stack(
            [
                c * offset[:, 0] + s * offset[:, 1],
                -s * offset[:, 0] + c * offset[:, 1],
                distance[mates],
                np.sin(angle),
                np.cos(angle),
                np.sin(relative),
                np.cos(relative),
                pursuer_speeds[mates],
            ],
            axis=1,
        )
        out[i, own.shape[1] :] = blocks.reshape(-1)
    return out


def ego_observations_of(state: Any) -> np.ndarray:
    """:func:`ego_observations` of a :class:`~siege_mj.task.worlds.SiegeState` (poses, speeds)."""
    return ego_observations(
        state.target_pose,
        state.pursuer_poses,
        float(state.target_velocity[0]),
        state.pursuer_velocities[:, 0],
    )
