"""The single backend of a name: ``make_backend("mujoco" | "kinematic" | "mujoco_warp", ...)``.

A module of its own, above every backend, so that no backend imports another's module to be built
by name (``warp_backend`` builds on ``backends`` and ``batched``).
"""

from __future__ import annotations

from collections.abc import Sequence

from siege_mj.config import BACKENDS, PhysicsParams, VehicleSpec
from siege_mj.sim.backends import Backend, KinematicBackend, MujocoBackend


def make_backend(
    name: str,
    vehicles: Sequence[str],
    physics: PhysicsParams | None = None,
    vehicle_spec: VehicleSpec | None = None,
) -> Backend:
    """Build the backend called ``name`` (``mujoco``, ``kinematic`` or ``mujoco_warp``)."""
    if name == "mujoco":
        return MujocoBackend(vehicles, physics, vehicle_spec)
    if name == "kinematic":
        return KinematicBackend(vehicles, vehicle_spec, physics)
    if name == "mujoco_warp":
        from siege_mj.sim.warp_backend import WarpSingleBackend

        return WarpSingleBackend(vehicles, physics, vehicle_spec)
    raise ValueError(f"unknown backend {name!r}: expected one of {BACKENDS}")
