"""Two vehicle simulators behind one small interface.

- :class:`MujocoBackend`: rigid-body contact physics; (v, ω) commands become wheel-speed servo targets.
- :class:`KinematicBackend`: exactly eq. (1) of the paper; a command held over a step is an exact arc.

Both take commands as an (m, 2) array of [v m/s, ω rad/s] per vehicle, clip them to the vehicle's
envelope (the vehicle's :class:`~siege_mj.sim.dynamics.VehicleDynamics`), hold them for ``duration_s`` and report poses as an
(m, 3) array of [x m, y m, yaw rad] with yaw wrapped to [-π, π).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Protocol

import mujoco
import numba
import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.geometry import wrap_angle
from siege_mj.sim.dynamics import ArcWorkspace, VehicleDynamics, command_scale, vehicle_dynamics
from siege_mj.sim.errors import PhysicsDivergenceError  # re-exported: its home before
from siege_mj.sim.inputs import check_commands, check_poses
from siege_mj.sim.scene import (
    VehicleIndex,
    apply_vehicle_physics,
    build_model,
    validate_vehicle_name,
)
from siege_mj.sim.vector_kinematic import DelayedCommands, KinematicReadout

SETTLE_S = 0.2  # let the soft contacts reach equilibrium after a reset, before t = 0


_WARNINGS = [w for w in mujoco.mjtWarning.__members__.values() if w.name != "mjNWARNING"]


def warning_names(counts: np.ndarray) -> list[str]:
    """Names of the MuJoCo warnings whose counters in ``counts`` (mjNWARNING,) are non-zero."""
    return [w.name for w in _WARNINGS if counts[int(w)]]


class ActuationQueue:
    """One simulation's clock, kept in whole physics steps, and its actuation-latency queue.

    Commands reach the wheels ``latency_steps`` physics steps after they are given; :meth:`advance`
    turns one held command into the segments to simulate, so that the single and the batched
    backend step the same substeps with the same wheel targets.
    """

    def __init__(self, timestep_s: float, latency_steps: int = 0) -> None:
        self.timestep_s = timestep_s
        self.latency_steps = latency_steps
        self.step_count = 0
        self.clock_s = 0.0
        self._pending: deque[tuple[int, np.ndarray]] = deque()

    def clear(self) -> None:
        """Empty the queue and set the clock to 0 (a reset); the latency is kept."""
        self._pending.clear()
        self.step_count = 0
        self.clock_s = 0.0

    def substeps_for(self, duration_s: float) -> int:
        """Physics steps that advance the clock by ``duration_s``.

        The clock is kept exactly and rounded to whole timesteps, so durations that are not a
        multiple of the timestep (a 30 Hz log) neither drift nor accumulate error.
        """
        if not (np.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"duration must be a finite number >= 0 s, got {duration_s}")
        return round((self.clock_s + duration_s) / self.timestep_s) - self.step_count

    def advance(self, ctrl: np.ndarray, duration_s: float) -> list[tuple[np.ndarray | None, int]]:
        """Give wheel targets ``ctrl`` now and advance the clock by ``duration_s``.

        Returns the segments to simulate, in order: (the wheel targets to write before it, or None
        to keep the current ones; its number of physics steps).
        """
        steps = self.substeps_for(duration_s)
        self.clock_s += duration_s
        if self.latency_steps == 0:
            self.step_count += steps
            return [(ctrl, steps)]
        # Step in segments between command arrivals; of several due at once the last one wins.
        self._pending.append((self.step_count + self.latency_steps, ctrl))
        segments: list[tuple[np.ndarray | None, int]] = []
        end = self.step_count + steps
        while self.step_count < end:
            due = None
            while self._pending and self._pending[0][0] <= self.step_count:
                due = self._pending.popleft()[1]
            next_change = self._pending[0][0] if self._pending else end
            segment = min(end, next_change) - self.step_count
            segments.append((due, segment))
            self.step_count += segment
        return segments


def read_poses_and_velocities(
    free_qpos: np.ndarray, free_qvel: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(..., 3) [x, y, yaw] and (..., 2) [forward speed, yaw rate] from the vehicles' free joints.

    ``free_qpos`` is (..., 7) and ``free_qvel`` (..., 6): each vehicle's free-joint qpos and qvel,
    for m vehicles (m, ·) or W worlds of them (W, m, ·). One compiled loop over the vehicles, so a
    world reads the same bits alone or in a batch.
    """
    qpos = np.ascontiguousarray(free_qpos, dtype=float)
    qvel = np.ascontiguousarray(free_qvel, dtype=float)
    poses = np.empty((*qpos.shape[:-1], 3))
    velocities = np.empty((*qvel.shape[:-1], 2))
    _read_free_joints(
        qpos.reshape(-1, 7), qvel.reshape(-1, 6), poses.reshape(-1, 3), velocities.reshape(-1, 2)
    )
    return poses, velocities


@numba.njit(cache=True, nogil=True)
def _read_free_joints(qpos, qvel, poses, velocities) -> None:
    for k in range(qpos.shape[0]):
        qw, qx, qy, qz = qpos[k, 3], qpos[k, 4], qpos[k, 5], qpos[k, 6]
        yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        poses[k, 0], poses[k, 1] = qpos[k, 0], qpos[k, 1]
        poses[k, 2] = yaw - 2 * math.pi if yaw >= math.pi else yaw
        # Free-joint linear velocity is in the world frame, angular velocity in the body frame.
        velocities[k, 0] = qvel[k, 0] * math.cos(yaw) + qvel[k, 1] * math.sin(yaw)
        velocities[k, 1] = qvel[k, 5]


class Backend(Protocol):
    """What controllers, environments and replay need from a simulator."""

    vehicles: tuple[str, ...]
    vehicle_spec: VehicleSpec
    dynamics: VehicleDynamics

    @property
    def time_s(self) -> float: ...

    def reset(self, poses: np.ndarray) -> None:
        """Place every vehicle at rest at its (x, y, yaw) and set time to 0."""

    def step(self, commands: np.ndarray, duration_s: float) -> None:
        """Hold (m, 2) [v, ω] commands for ``duration_s`` seconds."""

    def poses(self) -> np.ndarray:
        """(m, 3) [x, y, yaw]."""

    def body_velocities(self) -> np.ndarray:
        """(m, 2) [forward speed m/s, yaw rate rad/s]."""

    def poses_and_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """Both of the above at once (the cheap way to read the state every step)."""

    def wheel_rim_speeds(self) -> np.ndarray:
        """(m, 2) left/right wheel angular speed times wheel radius, m/s."""


class KinematicBackend(KinematicReadout):
    """The paper's unicycle model, eq. (1), integrated exactly over each held command.

    Of ``physics`` the twin takes what acts in it (the parameters whose
    :attr:`~siege_mj.sim.dynamics.CalibratableParameter.models` name ``twin``): the speed and
    turn-rate scales and the actuation latency. At their defaults it is exactly eq. (1).
    """

    def __init__(
        self,
        vehicles: Sequence[str],
        vehicle_spec: VehicleSpec | None = None,
        physics: PhysicsParams | None = None,
    ) -> None:
        for name in vehicles:
            validate_vehicle_name(name)
        self.vehicles = tuple(vehicles)
        self.vehicle_spec = vehicle_spec or VehicleSpec()
        self.dynamics = vehicle_dynamics(self.vehicle_spec)
        physics = physics or PhysicsParams()
        self._scale = command_scale([physics] * len(self.vehicles))
        self._poses = np.zeros((len(self.vehicles), 3))
        self._velocities = np.zeros((len(self.vehicles), 2))
        self._time_s = 0.0
        self._arc_workspace = ArcWorkspace((len(self.vehicles),))
        self._delay = DelayedCommands(1, len(self.vehicles), physics.actuation_latency_s)

    @property
    def time_s(self) -> float:
        return self._time_s

    def reset(self, poses: np.ndarray) -> None:
        self._poses = check_poses(poses, len(self.vehicles)).copy()
        self._poses[:, 2] = wrap_angle(self._poses[:, 2])
        self._velocities[:] = 0.0
        self._time_s = 0.0
        self._delay.clear(np.zeros(1, dtype=np.int64))

    def step(self, commands: np.ndarray, duration_s: float) -> None:
        if not (np.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"duration must be a finite number >= 0 s, got {duration_s}")
        cmd = self.dynamics.achieved(check_commands(commands, len(self.vehicles)), self._scale)
        if self._delay.latency_s:
            clock = np.array([self._time_s])
            world = np.zeros(1, dtype=np.int64)
            self._velocities = self._delay.advance(
                self.dynamics, self._poses[None], cmd[None], duration_s, clock, world
            )[0]
        else:
            # Eq. (1), the one copy in sim/dynamics.py, shared with the vectorized twin.
            self.dynamics.kinematic_step(
                self._poses, cmd, duration_s, self._poses, self._arc_workspace
            )
            self._velocities = cmd
        self._time_s += duration_s


class MujocoBackend:
    """Contact physics of the composed scene; ``model``/``data`` are the live MuJoCo objects.

    The model's vehicles have the geometry of ``vehicle_spec``, the same spec that sets the command
    envelope and the wheel-speed conversion.
    """

    def __init__(
        self,
        vehicles: Sequence[str],
        physics: PhysicsParams | None = None,
        vehicle_spec: VehicleSpec | None = None,
    ) -> None:
        self.vehicles = tuple(vehicles)
        self.physics = physics or PhysicsParams()
        self.vehicle_spec = vehicle_spec or VehicleSpec()
        self.dynamics = vehicle_dynamics(self.vehicle_spec)
        self.model = build_model(self.vehicles, self.physics, self.vehicle_spec)
        self.data = mujoco.MjData(self.model)
        self._nominal_mass_inertia = (self.model.body_mass.copy(), self.model.body_inertia.copy())
        self.index = VehicleIndex.from_model(self.model, self.vehicles)
        self._dt = self.model.opt.timestep
        self._queue = ActuationQueue(self._dt, round(self.physics.actuation_latency_s / self._dt))
        self._settle_steps = round(SETTLE_S / self._dt)
        self._scale = command_scale([self.physics] * len(self.vehicles))
        self._free_qpos = self.index.qpos_adr[:, None] + np.arange(7)
        self._free_qvel = self.index.qvel_adr[:, None] + np.arange(6)

    @property
    def time_s(self) -> float:
        return self._queue.clock_s

    @property
    def latency_steps(self) -> int:
        """Actuation latency in physics steps."""
        return self._queue.latency_steps

    def set_vehicle_physics(
        self, physics: Sequence[PhysicsParams], actuation_latency_s: float
    ) -> None:
        """Per-vehicle physics (domain randomization) and the latency; takes effect at the next reset.

        Only the fields :func:`siege_mj.sim.scene.apply_vehicle_physics` writes are per vehicle; the
        timestep, integrator and cone stay those of the model the backend was built with.
        """
        apply_vehicle_physics(
            self.model, self.vehicles, physics, self.vehicle_spec, self._nominal_mass_inertia
        )
        self._queue.latency_steps = round(actuation_latency_s / self._dt)
        self._scale = command_scale(physics)

    @property
    def substep_s(self) -> float:
        """Physics timestep."""
        return self._dt

    def reset(self, poses: np.ndarray) -> None:
        poses = check_poses(poses, len(self.vehicles))
        mujoco.mj_resetData(self.model, self.data)
        self.index.set_poses(self.data, poses)
        # Settle onto the soft contacts with the wheels held still, then start the clock.
        mujoco.mj_step(self.model, self.data, nstep=self._settle_steps)
        self._raise_on_warning("settling after reset")
        self.data.time = 0.0
        self._queue.clear()

    def substeps_for(self, duration_s: float) -> int:
        """Physics steps that advance the clock by ``duration_s`` (see :class:`ActuationQueue`)."""
        return self._queue.substeps_for(duration_s)

    def step(self, commands: np.ndarray, duration_s: float) -> None:
        ctrl = self.dynamics.wheel_targets(
            check_commands(commands, len(self.vehicles)), self._scale
        )
        for wheel_ctrl, steps in self._queue.advance(ctrl, duration_s):
            if wheel_ctrl is not None:
                self.data.ctrl[self.index.actuator_ids] = wheel_ctrl
            if steps:
                mujoco.mj_step(self.model, self.data, nstep=steps)
        self._raise_on_warning(f"step ending at t = {self.time_s:.3f} s")

    def _raise_on_warning(self, when: str) -> None:
        counts = self.data.warning.number
        if counts.any():
            names = warning_names(counts)
            raise PhysicsDivergenceError(
                f"MuJoCo warning during {when}: {', '.join(names)} "
                "(the simulation diverged or was given invalid input; it was not silently reset)"
            )

    def poses_and_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """(m, 3) [x, y, yaw] and (m, 2) [forward speed, yaw rate], read in one pass."""
        return read_poses_and_velocities(
            self.data.qpos[self._free_qpos], self.data.qvel[self._free_qvel]
        )

    def poses(self) -> np.ndarray:
        return self.poses_and_velocities()[0]

    def body_velocities(self) -> np.ndarray:
        return self.poses_and_velocities()[1]

    def wheel_rim_speeds(self) -> np.ndarray:
        return self.data.qvel[self.index.wheel_qvel_adr] * self.vehicle_spec.wheel_radius_m
