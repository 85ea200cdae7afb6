"""Reward terms as data: every term is named, the reward is the weighted sum of the terms.

``reward_terms`` returns (terms, weights, individual, cooperative): ``terms`` and ``weights`` are
dicts with the same keys and ``reward == sum(weights[k] * terms[k])``; ``individual`` (n,) and
``cooperative`` (scalar) are the paper's individual/cooperative split of the same reward, so that
``reward == individual.sum() + cooperative``.

The per-pursuer terms are computed on plain floats: this runs every control step, and for a few
pursuers numpy's per-call cost would dominate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from siege_mj.config import CaptureConfig, RewardConfig


def _distance_reward(d: float, d_min_m: float, d_max_m: float) -> float:
    """R_Pi of eq. (13), typos fixed (docs/design.md): ≤ 0 outside the band, a small bump inside."""
    if d <= d_min_m:
        return -(d_min_m - d)
    if d <= d_max_m:
        return -(d - d_min_m) * (d - d_max_m)
    return -(math.exp(d - d_max_m) - 1.0)


def _angle_reward(theta: float, low: float, high: float) -> float:
    """R_angle_i of eq. (14): 1 inside [low, high], minus the squared excess outside."""
    if theta < low:
        return -((theta - low) ** 2)
    if theta > high:
        return -((theta - high) ** 2)
    return 1.0


def paper_parts(
    config: RewardConfig,
    capture_cfg: CaptureConfig,
    distances_m: Sequence[float],
    neighbour_angles_rad: Sequence[float],
) -> tuple[list[float], list[float]]:
    """(R_Pi, R_angle_i) per pursuer; the ideal neighbour angle is 360°/n ± the capture tolerance."""
    ideal = 360.0 / len(distances_m)
    low_deg, high_deg = ideal - capture_cfg.angle_tol_deg, ideal + capture_cfg.angle_tol_deg
    r_distance = [
        _distance_reward(d, capture_cfg.d_min_m, capture_cfg.d_max_m) for d in distances_m
    ]
    if config.angle_unit == "degrees":
        r_angle = [_angle_reward(math.degrees(a), low_deg, high_deg) for a in neighbour_angles_rad]
    else:
        low, high = math.radians(low_deg), math.radians(high_deg)
        r_angle = [_angle_reward(a, low, high) for a in neighbour_angles_rad]
    return r_distance, r_angle


def paper_dense(
    config: RewardConfig,
    capture_cfg: CaptureConfig,
    distances_m: Sequence[float],
    neighbour_angles_rad: Sequence[float],
) -> list[float]:
    """The paper's dense individual reward per pursuer, 0.6 R_Pi + 0.4 R_angle_i (Φ of ``shaped``)."""
    r_distance, r_angle = paper_parts(config, capture_cfg, distances_m, neighbour_angles_rad)
    return [
        config.distance_weight * a + config.angle_weight * b
        for a, b in zip(r_distance, r_angle, strict=True)
    ]


def reward_terms(
    config: RewardConfig,
    capture_cfg: CaptureConfig,
    distances_m: Sequence[float],
    neighbour_angles_rad: Sequence[float],
    captured: bool,
    collided: bool,
    too_far: bool,
    previous_dense: Sequence[float] | None = None,
    terminal: bool = False,
) -> tuple[dict[str, float], dict[str, float], np.ndarray, float]:
    """Terms, weights and the individual/cooperative split of one step's reward.

    ``previous_dense`` is :func:`paper_dense` of the previous state (needed by ``shaped`` only). At a
    terminal state the potential is 0, as potential-based shaping requires (Ng et al., 1999).
    """
    events = {"capture": float(captured), "collision": float(collided), "too_far": float(too_far)}
    event_weights = {
        "capture": config.capture_reward,
        "collision": config.collision_penalty,
        "too_far": config.too_far_penalty,
    }
    cooperative = sum(event_weights[k] * v for k, v in events.items())
    if config.kind == "traditional":
        terms = {"distance_sum": float(sum(distances_m)), **events}
        weights = {"distance_sum": -1.0, **event_weights}
        return terms, weights, -np.asarray(distances_m, dtype=float), cooperative
    r_distance, r_angle = paper_parts(config, capture_cfg, distances_m, neighbour_angles_rad)
    dense = [
        config.distance_weight * a + config.angle_weight * b
        for a, b in zip(r_distance, r_angle, strict=True)
    ]
    if config.kind == "paper":
        terms = {
            "distance": float(sum(r_distance)),
            "angle": float(sum(r_angle)),
            "time": 1.0,
            **events,
        }
        weights = {
            "distance": config.distance_weight,
            "angle": config.angle_weight,
            "time": config.time_penalty,
            **event_weights,
        }
        return terms, weights, np.array(dense), cooperative + config.time_penalty
    # shaped: γΦ(s') − Φ(s) per pursuer with Φ the paper's dense reward; no time penalty, because a
    # constant per-step cost is exactly what makes ending the episode attractive.
    if previous_dense is None:
        raise ValueError(
            "the shaped reward needs previous_dense, the potential of the previous state"
        )
    gamma = config.shaping_gamma
    individual = np.array(
        [
            (0.0 if terminal else gamma * now) - before
            for now, before in zip(dense, previous_dense, strict=True)
        ]
    )
    terms = {"shaping": float(individual.sum()), **events}
    weights = {"shaping": 1.0, **event_weights}
    return terms, weights, individual, cooperative
