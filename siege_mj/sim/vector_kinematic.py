"""Eq. (1) of the paper for many worlds at once, and the one copy of its closed-form arc.

:func:`arc_step` is the unicycle model integrated exactly over a held command; both
:class:`siege_mj.sim.backends.KinematicBackend` (one world) and :class:`VectorKinematicBackend`
(W worlds × m vehicles) call it, so the formulas exist once. Every operation is elementwise, so a
world's result does not depend on W or on where the world sits in the arrays: world w of a
:class:`VectorKinematicBackend` is bit-identical to a :class:`KinematicBackend` given the same
resets and commands (``tests/test_vector_kinematic.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from siege_mj.config import VehicleSpec
from siege_mj.geometry import wrap_angle
from siege_mj.sim import drive
from siege_mj.sim.inputs import world_indices
from siege_mj.sim.scene import validate_vehicle_name

TURNING_EPS_RADPS = 1e-9  # below this |ω| the straight-line limit replaces the arc (v/ω blows up)


class ArcWorkspace:
    """Preallocated buffers for :func:`arc_step` on poses of shape ``(*shape, 3)``."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.shape = tuple(shape)
        # Row 0 is yaw, row 1 yaw + ω·dt: one sin and one cos call cover both.
        self.angles = np.empty((2, *self.shape))
        self.sines = np.empty((2, *self.shape))
        self.cosines = np.empty((2, *self.shape))
        self.straight = np.empty(self.shape, dtype=bool)
        self.safe_w = np.empty(self.shape)
        self.ratio = np.empty(self.shape)
        self.line = np.empty(self.shape)
        self.dx = np.empty(self.shape)
        self.dy = np.empty(self.shape)


def arc_step(
    poses: np.ndarray,
    commands: np.ndarray,
    duration_s: float,
    out: np.ndarray | None = None,
    workspace: ArcWorkspace | None = None,
) -> np.ndarray:
    """Poses after holding ``commands`` for ``duration_s``: eq. (1) integrated exactly.

    ``poses`` (..., 3) [x, y, yaw], ``commands`` (..., 2) [v, ω], already saturated. For ω ≠ 0 the
    vehicle follows an arc, for |ω| ≤ ``TURNING_EPS_RADPS`` the straight-line limit. Yaw is
    wrapped to [-π, π). The result goes to ``out`` (which may be ``poses`` itself) or a new array;
    a ``workspace`` of the batch shape avoids allocating the temporaries.
    """
    shape = poses.shape[:-1]
    ws = workspace if workspace is not None else ArcWorkspace(shape)
    if ws.shape != shape or commands.shape != (*shape, 2):
        raise ValueError(
            f"poses {poses.shape}, commands {commands.shape} and workspace {ws.shape} disagree"
        )
    if out is None:
        out = np.empty_like(poses)
    v, w = commands[..., 0], commands[..., 1]
    yaw, new_yaw = ws.angles[0], ws.angles[1]
    yaw[...] = poses[..., 2]
    np.multiply(w, duration_s, out=new_yaw)
    np.add(yaw, new_yaw, out=new_yaw)
    np.sin(ws.angles, out=ws.sines)
    np.cos(ws.angles, out=ws.cosines)
    (sin0, sin1), (cos0, cos1) = ws.sines, ws.cosines
    np.abs(w, out=ws.safe_w)
    np.less_equal(ws.safe_w, TURNING_EPS_RADPS, out=ws.straight)
    # ω + 1 on the straight lines only keeps v/ω finite there; those arcs are discarded below.
    np.add(w, ws.straight, out=ws.safe_w)
    np.divide(v, ws.safe_w, out=ws.ratio)
    # The arc (v/ω)·(sin(yaw') − sin(yaw)), then v·cos(yaw)·dt on the straight lines: the same
    # operations, in the same order, as one np.where over both branches. The mask marks the
    # straight lines, the rare case (a policy's ω is seldom exactly 0), so the masked copy is cheap.
    np.subtract(sin1, sin0, out=ws.dx)
    np.multiply(ws.ratio, ws.dx, out=ws.dx)
    np.multiply(v, cos0, out=ws.line)
    np.multiply(ws.line, duration_s, out=ws.line)
    np.copyto(ws.dx, ws.line, where=ws.straight)
    # −(v/ω)·(cos(yaw') − cos(yaw)): negating the product is exact, so this equals (−v/ω)·(...) bit
    # for bit, signed zeros included.
    np.subtract(cos1, cos0, out=ws.dy)
    np.multiply(ws.ratio, ws.dy, out=ws.dy)
    np.negative(ws.dy, out=ws.dy)
    np.multiply(v, sin0, out=ws.line)
    np.multiply(ws.line, duration_s, out=ws.line)
    np.copyto(ws.dy, ws.line, where=ws.straight)
    np.add(poses[..., 0], ws.dx, out=out[..., 0])
    np.add(poses[..., 1], ws.dy, out=out[..., 1])
    wrap_angle(new_yaw, out=out[..., 2])
    return out


class KinematicReadout:
    """The read-outs both kinematic backends share: copies of the held poses and velocities.

    ``(..., 3)`` poses [x, y, yaw] and ``(..., 2)`` velocities [forward speed m/s, yaw rate rad/s],
    with ``...`` the vehicles (``KinematicBackend``) or worlds × vehicles (``VectorKinematicBackend``).
    """

    _poses: np.ndarray
    _velocities: np.ndarray
    vehicle_spec: VehicleSpec

    def poses(self) -> np.ndarray:
        """[x, y, yaw] of every vehicle."""
        return self._poses.copy()

    def body_velocities(self) -> np.ndarray:
        """[forward speed m/s, yaw rate rad/s]: the commands held, as eq. (1) follows them exactly."""
        return self._velocities.copy()

    def poses_and_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """Both of the above at once."""
        return self._poses.copy(), self._velocities.copy()

    def wheel_rim_speeds(self) -> np.ndarray:
        """Left/right wheel angular speed times wheel radius, m/s."""
        return (
            drive.body_to_wheel_speeds(self._velocities, self.vehicle_spec)
            * self.vehicle_spec.wheel_radius_m
        )


class VectorKinematicBackend(KinematicReadout):
    """W independent worlds of m vehicles each, every one following eq. (1) exactly.

    The batched interface of ``sim/batched.py``: ``reset`` places a subset of worlds, ``step``
    advances all of them, and the state reads back as (W, m, ...) arrays. Commands are clipped to
    ``vehicle_spec``'s envelope (:func:`siege_mj.sim.drive.saturate`); yaw is wrapped to [-π, π).
    """

    def __init__(
        self, vehicles: Sequence[str], n_worlds: int, vehicle_spec: VehicleSpec | None = None
    ) -> None:
        for name in vehicles:
            validate_vehicle_name(name)
        if isinstance(n_worlds, bool) or not isinstance(n_worlds, int | np.integer) or n_worlds < 1:
            raise ValueError(f"n_worlds must be an integer >= 1, got {n_worlds!r}")
        self.vehicles = tuple(vehicles)
        self.n_worlds = int(n_worlds)
        self.vehicle_spec = vehicle_spec or VehicleSpec()
        shape = (self.n_worlds, len(self.vehicles))
        self._poses = np.zeros((*shape, 3))
        self._velocities = np.zeros((*shape, 2))  # the saturated commands of the last step
        self._time_s = np.zeros(self.n_worlds)
        # Flat views of the same memory: 1-D ufunc loops have less per-call overhead than 2-D ones.
        self._flat_poses = self._poses.reshape(-1, 3)
        self._flat_velocities = self._velocities.reshape(-1, 2)
        self._workspace = ArcWorkspace((self._flat_poses.shape[0],))

    @property
    def time_s(self) -> np.ndarray:
        """(W,) seconds since each world's last reset."""
        return self._time_s.copy()

    def read_into(self, poses: np.ndarray, velocities: np.ndarray, time_s: np.ndarray) -> None:
        """What :meth:`poses_and_velocities` and :attr:`time_s` return, written into the caller's
        (W, m, 3), (W, m, 2) and (W,) arrays instead of new copies."""
        np.copyto(poses, self._poses)
        np.copyto(velocities, self._velocities)
        np.copyto(time_s, self._time_s)

    def reset(self, worlds: Sequence[int] | np.ndarray, poses: np.ndarray) -> None:
        """Place each of ``worlds`` (k indices)' vehicles at rest at its row of (k, m, 3) poses.

        Those worlds' clocks restart at 0; the other worlds are untouched.
        """
        index = world_indices(worlds, self.n_worlds)
        poses = np.asarray(poses, dtype=float)
        expected = (index.size, len(self.vehicles), 3)
        if poses.shape != expected or not np.isfinite(poses).all():
            raise ValueError(f"poses must be a finite {expected} array of x, y, yaw; got {poses!r}")
        poses = poses.copy()
        poses[..., 2] = wrap_angle(poses[..., 2])
        self._poses[index] = poses
        self._velocities[index] = 0.0
        self._time_s[index] = 0.0

    def step(
        self, commands: np.ndarray, duration_s: float, worlds: np.ndarray | None = None
    ) -> None:
        """Hold (W, m, 2) [v, ω] commands for ``duration_s`` seconds in every world (or in those
        of ``worlds``, indices: the others keep their state, clock and the rows of ``commands``
        are ignored)."""
        if not (np.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"duration must be a finite number >= 0 s, got {duration_s}")
        commands = np.asarray(commands, dtype=float)
        if commands.shape != self._velocities.shape:
            raise ValueError(
                f"commands must have shape {self._velocities.shape}, got {commands.shape}"
            )
        if worlds is not None:
            self._step_some(commands, duration_s, world_indices(worlds, self.n_worlds))
            return
        _check_finite(commands, np.arange(self.n_worlds))
        drive.saturate(commands, self.vehicle_spec, out=self._velocities)
        arc_step(
            self._flat_poses, self._flat_velocities, duration_s, self._flat_poses, self._workspace
        )
        self._time_s += duration_s

    def _step_some(self, commands: np.ndarray, duration_s: float, ids: np.ndarray) -> None:
        """:meth:`step` of worlds ``ids`` only: the same elementwise operations on their rows."""
        ids = np.unique(ids)
        _check_finite(commands[ids], ids)
        velocities = drive.saturate(commands[ids], self.vehicle_spec)
        poses = self._poses[ids].reshape(-1, 3)
        flat = velocities.reshape(-1, 2)
        arc_step(poses, flat, duration_s, poses, ArcWorkspace((poses.shape[0],)))
        self._poses[ids] = poses.reshape(len(ids), -1, 3)
        self._velocities[ids] = velocities
        self._time_s[ids] += duration_s


def _check_finite(commands: np.ndarray, ids: np.ndarray) -> None:
    """Raise ValueError naming the first non-finite command of (k, m, 2) ``commands`` of worlds
    ``ids``."""
    if not np.isfinite(commands).all():
        k, vehicle, col = np.argwhere(~np.isfinite(commands))[0]
        raise ValueError(
            f"command for world {ids[k]} vehicle {vehicle} ({'v' if col == 0 else 'w'}) "
            f"is {commands[k, vehicle, col]}"
        )
