"""Eq. (1) of the paper for many worlds at once.

The unicycle model integrated exactly over a held command is the vehicle dynamics'
:meth:`~siege_mj.sim.dynamics.VehicleDynamics.kinematic_step`; both
:class:`siege_mj.sim.backends.KinematicBackend` (one world) and :class:`VectorKinematicBackend`
(W worlds × m vehicles) call it, so the formulas exist once. Every operation is elementwise, so a
world's result does not depend on W or on where the world sits in the arrays: world w of a
:class:`VectorKinematicBackend` is bit-identical to a :class:`KinematicBackend` given the same
resets and commands (``tests/test_vector_kinematic.py``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.geometry import wrap_angle
from siege_mj.sim.dynamics import ArcWorkspace, VehicleDynamics, command_scale, vehicle_dynamics
from siege_mj.sim.inputs import world_indices
from siege_mj.sim.scene import validate_vehicle_name


class DelayedCommands:
    """Commands that reach a twin's vehicles ``latency_s`` after they are given, kept exactly in
    time: a held command is integrated in pieces between the arrivals that fall inside it.

    Before a world's first arrival (after a reset) its vehicles hold still, as MuJoCo's wheels
    do. Worlds keep their own clocks; the latency is one for all.
    """

    def __init__(self, n_worlds: int, n_vehicles: int, latency_s: float) -> None:
        self.latency_s = float(latency_s)
        self._acting = np.zeros((n_worlds, n_vehicles, 2))
        # (arrival time per world, commands per world); inf where a world has nothing pending.
        self._pending: deque[tuple[np.ndarray, np.ndarray]] = deque()

    def clear(self, worlds: np.ndarray) -> None:
        """Forget what ``worlds`` were given (a reset): nothing acts, nothing is pending."""
        self._acting[worlds] = 0.0
        for arrival, _ in self._pending:
            arrival[worlds] = np.inf

    def advance(
        self,
        dynamics: VehicleDynamics,
        poses: np.ndarray,
        commands: np.ndarray,
        duration_s: float,
        clock_s: np.ndarray,
        worlds: np.ndarray,
    ) -> np.ndarray:
        """Give (k, m, 2) achieved ``commands`` to ``worlds`` (k indices, at clocks ``clock_s``)
        and move their (k, m, 3) ``poses`` (a contiguous array, updated in place) over
        ``duration_s``; returns the (k, m, 2) commands acting at the end."""
        arrival = np.full(len(self._acting), np.inf)
        arrival[worlds] = clock_s + self.latency_s
        given = np.zeros_like(self._acting)
        given[worlds] = commands
        self._pending.append((arrival, given))
        now = np.array(clock_s, dtype=float)
        end = now + duration_s
        flat = poses.reshape(-1, 3)
        for arrival, given in self._pending:
            due_at = arrival[worlds]
            due = due_at <= end
            if not due.any():
                continue
            self._move(dynamics, flat, worlds, np.where(due, due_at - now, 0.0).clip(0.0))
            np.copyto(now, due_at, where=due & (due_at > now))
            self._acting[worlds[due]] = given[worlds[due]]
            arrival[worlds[due]] = np.inf
        self._move(dynamics, flat, worlds, end - now)
        while self._pending and np.isinf(self._pending[0][0]).all():
            self._pending.popleft()
        return self._acting[worlds].copy()

    def _move(
        self, dynamics: VehicleDynamics, flat: np.ndarray, worlds: np.ndarray, spans: np.ndarray
    ) -> None:
        """Hold the acting commands for (k,) ``spans`` seconds (0: that world stays put)."""
        if not (spans > 0).any():
            return
        per_vehicle = np.repeat(spans, self._acting.shape[1])
        acting = self._acting[worlds].reshape(-1, 2)
        moved = dynamics.kinematic_step(flat, acting, per_vehicle)
        np.copyto(flat, moved, where=(per_vehicle > 0)[:, None])


class KinematicReadout:
    """The read-outs both kinematic backends share: copies of the held poses and velocities.

    ``(..., 3)`` poses [x, y, yaw] and ``(..., 2)`` velocities [forward speed m/s, yaw rate rad/s],
    with ``...`` the vehicles (``KinematicBackend``) or worlds × vehicles (``VectorKinematicBackend``).
    """

    _poses: np.ndarray
    _velocities: np.ndarray
    vehicle_spec: VehicleSpec
    dynamics: VehicleDynamics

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
        return self.dynamics.rim_speeds(self._velocities)


class VectorKinematicBackend(KinematicReadout):
    """W independent worlds of m vehicles each, every one following eq. (1) exactly.

    The batched interface of ``sim/batched.py``: ``reset`` places a subset of worlds, ``step``
    advances all of them, and the state reads back as (W, m, ...) arrays. Commands are clipped to
    ``vehicle_spec``'s envelope (its :class:`~siege_mj.sim.dynamics.VehicleDynamics`) and scaled by
    ``physics``' speed and turn-rate scales, after its latency; yaw is wrapped to [-π, π).
    """

    def __init__(
        self,
        vehicles: Sequence[str],
        n_worlds: int,
        vehicle_spec: VehicleSpec | None = None,
        physics: PhysicsParams | None = None,
    ) -> None:
        for name in vehicles:
            validate_vehicle_name(name)
        if isinstance(n_worlds, bool) or not isinstance(n_worlds, int | np.integer) or n_worlds < 1:
            raise ValueError(f"n_worlds must be an integer >= 1, got {n_worlds!r}")
        self.vehicles = tuple(vehicles)
        self.n_worlds = int(n_worlds)
        self.vehicle_spec = vehicle_spec or VehicleSpec()
        self.dynamics = vehicle_dynamics(self.vehicle_spec)
        # What of the physics acts in the twin (see KinematicBackend): one value for all worlds.
        physics = physics or PhysicsParams()
        self._scale = command_scale([physics] * len(self.vehicles))
        self._delay = DelayedCommands(
            self.n_worlds, len(self.vehicles), physics.actuation_latency_s
        )
        shape = (self.n_worlds, len(self.vehicles))
        self._poses = np.zeros((*shape, 3))
        self._velocities = np.zeros((*shape, 2))  # the achieved commands acting now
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
        self._delay.clear(index)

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
        if self._delay.latency_s or self._scale is not None:
            self._step_some(commands, duration_s, np.arange(self.n_worlds))
            return
        self.dynamics.saturate(commands, out=self._velocities)
        self.dynamics.kinematic_step(
            self._flat_poses, self._flat_velocities, duration_s, self._flat_poses, self._workspace
        )
        self._time_s += duration_s

    def _step_some(self, commands: np.ndarray, duration_s: float, ids: np.ndarray) -> None:
        """:meth:`step` of worlds ``ids`` only: the same elementwise operations on their rows."""
        ids = np.unique(ids)
        _check_finite(commands[ids], ids)
        velocities = self.dynamics.achieved(commands[ids], self._scale)
        poses = self._poses[ids]
        if self._delay.latency_s:
            clock = self._time_s[ids]
            velocities = self._delay.advance(
                self.dynamics, poses, velocities, duration_s, clock, ids
            )
        else:
            flat_poses = poses.reshape(-1, 3)
            flat = velocities.reshape(-1, 2)
            self.dynamics.kinematic_step(
                flat_poses, flat, duration_s, flat_poses, ArcWorkspace((flat_poses.shape[0],))
            )
        self._poses[ids] = poses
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
