"""The physics checks' manoeuvres as the worlds of one batch, one vehicle each, to compare batched
backends figure by figure (``benchmarks/warp_agreement.py``, ``tests/test_warp_backend.py``).

The manoeuvres of ``benchmarks/physics_checks.py``, all stepped at 0.01 s together: straight
(0.3 m/s), spin (1 rad/s), arc (0.5 m/s, 1 rad/s) and a slip start (friction 0.1 in that world
only, so that the figures also show that per-world physics reaches its world).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim2real.replay import fit_circle_radius

# name -> (command [v, ω], friction or None): every world steps at 0.01 s together.
MANOEUVRES = {
    "straight": ((0.3, 0.0), None),
    "spin": ((0.0, 1.0), None),
    "arc": ((0.5, 1.0), None),
    "slip": ((0.5, 0.0), 0.1),
}
STEP_S = 0.01
# |Warp - C| allowed for each figure: MuJoCo Warp solves in float32 with its own solver order.
TOLERANCES = {
    "straight_speed_mps": 0.006,  # 2 % of the command
    "straight_yaw_drift_deg": 0.5,
    "spin_rate_radps": 0.02,  # 2 % of the command
    "spin_centre_drift_m": 0.005,
    "arc_radius_m": 0.01,  # 2 % of the commanded 0.5 m
    "slip_excess_mps": 0.05,
    "slip_steady_mps": 0.01,
}


def manoeuvre_figures(make: Any, seconds: float) -> dict[str, float]:
    """The figures of :data:`MANOEUVRES` driven for ``seconds`` in the 4 worlds that ``make(n)``
    builds (a batched backend of n worlds of one vehicle, ``pursuer0``)."""
    names = list(MANOEUVRES)
    sim = make(len(names))
    nominal = sim.physics
    for world, name in enumerate(names):
        friction = MANOEUVRES[name][1]
        physics = (
            nominal if friction is None else dataclasses.replace(nominal, wheel_friction=friction)
        )
        sim.set_world_physics(world, [physics], physics.actuation_latency_s)
    sim.reset(np.arange(len(names)), np.zeros((len(names), 1, 3)))
    commands = np.array([[MANOEUVRES[n][0]] for n in names])
    poses, velocities, rims = [], [], []
    for _ in range(round(seconds / STEP_S)):
        sim.step(commands, STEP_S)
        p, v = sim.poses_and_velocities()
        poses.append(p[:, 0])
        velocities.append(v[:, 0])
        rims.append(sim.wheel_rim_speeds()[:, 0])
    # (steps, world, ·) -> world name -> (steps, ·)
    poses, velocities, rims = (
        {n: np.array(a)[:, w] for w, n in enumerate(names)} for a in (poses, velocities, rims)
    )
    if sim.diverged.any():
        raise RuntimeError(f"a manoeuvre diverged: {sim.divergence_reasons()}")
    last = round(0.1 / STEP_S)  # the steady figures: means over the last 0.1 s
    settled = round(0.2 / STEP_S)  # the arc's circle, fitted after its first 0.2 s
    slip_v, slip_rim = velocities["slip"], rims["slip"]
    return {
        "straight_speed_mps": float(np.mean(velocities["straight"][-last:, 0])),
        "straight_yaw_drift_deg": float(abs(np.degrees(poses["straight"][-1, 2]))),
        "spin_rate_radps": float(np.mean(velocities["spin"][-last:, 1])),
        "spin_centre_drift_m": float(np.hypot(*poses["spin"][-1, :2])),
        "arc_radius_m": fit_circle_radius(poses["arc"][settled:, :2]),
        "slip_excess_mps": float(np.max(slip_rim.mean(axis=1)[:30] - slip_v[:30, 0])),
        "slip_steady_mps": float(np.mean(slip_v[-last:, 0])),
    }


def c_batch(n_worlds: int) -> Any:
    from siege_mj.sim.batched import BatchedMujocoBackend

    return BatchedMujocoBackend(["pursuer0"], n_worlds, PhysicsParams())


def warp_batch(device: str | None = None) -> Any:
    from siege_mj.sim.warp_backend import WarpMujocoBackend

    return lambda n_worlds: WarpMujocoBackend(
        ["pursuer0"], n_worlds, PhysicsParams(), device=device
    )
