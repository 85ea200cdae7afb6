"""Domain randomization: per-episode physics draws and pose measurement noise.

The generator of episode ``seed`` is ``np.random.default_rng([seed, RANDOMIZATION_STREAM])``: it is
independent of the scenario generator (``default_rng(seed)``), so switching randomization on or off
never changes which start an episode seed plays, and the same seed always draws the same physics.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from siege_mj.config import PhysicsParams, RandomizationConfig
from siege_mj.geometry import wrap_angle

RANDOMIZATION_STREAM = 0x5E1E  # any constant distinct from the scenario stream


def episode_rng(seed: int) -> np.random.Generator:
    """The randomization generator of episode ``seed``."""
    return np.random.default_rng([int(seed), RANDOMIZATION_STREAM])


def _uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return float(rng.uniform(bounds[0], bounds[1]))


def sample_physics(
    config: RandomizationConfig, nominal: PhysicsParams, n_vehicles: int, rng: np.random.Generator
) -> tuple[list[PhysicsParams], float]:
    """One physics draw per vehicle and one actuation latency for the episode."""
    vehicles = []
    low, high = config.wheel_rolling_friction
    for _ in range(n_vehicles):
        rolling = (
            math.exp(rng.uniform(math.log(low), math.log(high)))
            if low > 0
            else _uniform(rng, (low, high))
        )
        vehicles.append(
            dataclasses.replace(
                nominal,
                wheel_friction=_uniform(rng, config.wheel_friction),
                wheel_rolling_friction=rolling,
                actuator_kv=_uniform(rng, config.actuator_kv),
                wheel_torque_limit_nm=_uniform(rng, config.wheel_torque_limit_nm),
                vehicle_mass_kg=_uniform(rng, config.vehicle_mass_kg),
            )
        )
    return vehicles, _uniform(rng, config.actuation_latency_s)


def noisy_poses(
    poses: np.ndarray, config: RandomizationConfig, rng: np.random.Generator
) -> np.ndarray:
    """Poses as a positioning system measures them: Gaussian noise on x, y and yaw (wrapped)."""
    noise = rng.normal(size=poses.shape) * np.array(
        [config.position_noise_m, config.position_noise_m, config.yaw_noise_rad]
    )
    measured = poses + noise
    measured[:, 2] = wrap_angle(measured[:, 2])
    return measured
