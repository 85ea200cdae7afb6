"""Reward terms as data: every term is named, the reward is the weighted sum of the terms.

``reward_terms`` returns (terms, weights, individual, cooperative): ``terms`` and ``weights`` are
dicts with the same keys and ``reward == sum(weights[k] * terms[k])``; ``individual`` (n,) and
``cooperative`` (scalar) are the paper's individual/cooperative split of the same reward, so that
``reward == individual.sum() + cooperative``.
"""

from __future__ import annotations

import numpy as np

from siege_mj.config import CaptureConfig, RewardConfig


def distance_reward(distances_m: np.ndarray, d_min_m: float, d_max_m: float) -> np.ndarray:
    """R_Pi of eq. (13) with the typo fixes of DESIGN.md (≤ 0 outside the band, a small bump inside)."""
    d = np.asarray(distances_m, dtype=float)
    return np.where(
        d <= d_min_m,
        -(d_min_m - d),
        np.where(d <= d_max_m, -(d - d_min_m) * (d - d_max_m), -(np.exp(d - d_max_m) - 1.0)),
    )


def angle_reward(angles_rad: np.ndarray, low_deg: float, high_deg: float, unit: str) -> np.ndarray:
    """R_angle_i of eq. (14): 1 inside [low, high], minus the squared excess outside, in ``unit``."""
    if unit == "degrees":
        theta, low, high = np.degrees(angles_rad), low_deg, high_deg
    else:
        theta, low, high = np.asarray(angles_rad, dtype=float), np.radians(low_deg), np.radians(high_deg)
    return np.where(theta < low, -((theta - low) ** 2), np.where(theta > high, -((theta - high) ** 2), 1.0))


def paper_parts(
    config: RewardConfig, capture_cfg: CaptureConfig, distances_m: np.ndarray, neighbour_angles_rad: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(R_Pi, R_angle_i) per pursuer; the ideal neighbour angle is 360°/n ± the capture tolerance."""
    ideal = 360.0 / len(distances_m)
    r_distance = distance_reward(distances_m, capture_cfg.d_min_m, capture_cfg.d_max_m)
    r_angle = angle_reward(
        neighbour_angles_rad, ideal - capture_cfg.angle_tol_deg, ideal + capture_cfg.angle_tol_deg, config.angle_unit
    )
    return r_distance, r_angle


def paper_dense(
    config: RewardConfig, capture_cfg: CaptureConfig, distances_m: np.ndarray, neighbour_angles_rad: np.ndarray
) -> np.ndarray:
    """The paper's dense individual reward per pursuer, 0.6 R_Pi + 0.4 R_angle_i (Φ of ``shaped``)."""
    r_distance, r_angle = paper_parts(config, capture_cfg, distances_m, neighbour_angles_rad)
    return config.distance_weight * r_distance + config.angle_weight * r_angle


def reward_terms(
    config: RewardConfig,
    capture_cfg: CaptureConfig,
    distances_m: np.ndarray,
    neighbour_angles_rad: np.ndarray,
    captured: bool,
    collided: bool,
    too_far: bool,
    previous_dense: np.ndarray | None = None,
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
    n = len(distances_m)
    if config.kind == "traditional":
        individual = -np.asarray(distances_m, dtype=float)
        terms = {"distance_sum": float(-individual.sum()), **events}
        weights = {"distance_sum": -1.0, **event_weights}
        return terms, weights, individual, cooperative
    r_distance, r_angle = paper_parts(config, capture_cfg, distances_m, neighbour_angles_rad)
    dense = config.distance_weight * r_distance + config.angle_weight * r_angle
    if config.kind == "paper":
        terms = {"distance": float(r_distance.sum()), "angle": float(r_angle.sum()), "time": 1.0, **events}
        weights = {
            "distance": config.distance_weight,
            "angle": config.angle_weight,
            "time": config.time_penalty,
            **event_weights,
        }
        return terms, weights, dense, cooperative + config.time_penalty
    # shaped: γΦ(s') − Φ(s) per pursuer with Φ the paper's dense reward; no time penalty, because a
    # constant per-step cost is exactly what makes ending the episode attractive.
    next_potential = np.zeros(n) if terminal else dense
    if previous_dense is None:
        raise ValueError("the shaped reward needs previous_dense, the potential of the previous state")
    individual = config.shaping_gamma * next_potential - previous_dense
    terms = {"shaping": float(individual.sum()), **events}
    weights = {"shaping": 1.0, **event_weights}
    return terms, weights, individual, cooperative
