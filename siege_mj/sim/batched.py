"""W worlds of one siege scene stepped together on ``mujoco.batch.Batch`` (many worlds at once).

World w of a :class:`BatchedMujocoBackend` is bit-identical to a :class:`MujocoBackend` given the
same reset poses, per-vehicle physics, latency and commands: both use the same command envelope
and wheel map (the vehicle's :class:`~siege_mj.sim.dynamics.VehicleDynamics`), clock and
latency queue (:class:`ActuationQueue`), pose read-out and physics writer (``scene._write_vehicle_physics``), and ``mujoco.batch`` is
bit-identical to a loop over one MjData per simulation at any thread count.

A world whose simulation fails is flagged in :attr:`BatchedMujocoBackend.diverged` and frozen (its
commands ignored) until it is reset; the other worlds go on. Nothing is reset silently.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import mujoco.batch
import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.cores import default_threads
from siege_mj.sim.backends import (
    SETTLE_S,
    ActuationQueue,
    read_poses_and_velocities,
    warning_names,
)
from siege_mj.sim.dynamics import command_scale, vehicle_dynamics
from siege_mj.sim.inputs import check_poses, world_indices
from siege_mj.sim.scene import (
    VehicleIndex,
    apply_world_vehicle_physics,
    build_model,
    validate_vehicle_name,
)

_NO_STAGE = mujoco.mjtStage.mjSTAGE_NONE.value
_CTRL_SPEC = mujoco.mjtState.mjSTATE_CTRL.value


class SceneWorlds:
    """What every batched MuJoCo backend keeps per world, whatever steps the physics: the scene of
    ``vehicles`` compiled once (``model``, ``index``), each world's clock and latency queue, its
    commanded-to-achieved gains and its divergence flag (:class:`BatchedMujocoBackend`,
    ``siege_mj.sim.warp_backend.WarpMujocoBackend``). Poses are (W, m, 3) [x, y, yaw], commands
    and body velocities (W, m, 2)."""

    def __init__(
        self,
        vehicles: Sequence[str],
        n_worlds: int,
        physics: PhysicsParams | None = None,
        vehicle_spec: VehicleSpec | None = None,
    ) -> None:
        if n_worlds < 1:
            raise ValueError(f"n_worlds must be >= 1, got {n_worlds}")
        for name in vehicles:
            validate_vehicle_name(name)
        self.vehicles = tuple(vehicles)
        self.n_worlds = n_worlds
        self.physics = physics or PhysicsParams()
        self.vehicle_spec = vehicle_spec or VehicleSpec()
        self.dynamics = vehicle_dynamics(self.vehicle_spec)
        self.model = build_model(self.vehicles, self.physics, self.vehicle_spec)
        self.index = VehicleIndex.from_model(self.model, self.vehicles)
        self._dt = self.model.opt.timestep
        self._settle_steps = round(SETTLE_S / self._dt)
        latency_steps = round(self.physics.actuation_latency_s / self._dt)
        self._queues = [ActuationQueue(self._dt, latency_steps) for _ in range(n_worlds)]
        # (W, m, 2) commanded-to-achieved gains, None while every world's are 1 (bit for bit).
        nominal = command_scale([self.physics] * len(self.vehicles))
        self._scale = (
            None if nominal is None else np.broadcast_to(nominal, (n_worlds, *nominal.shape)).copy()
        )
        self._diverged = np.zeros(n_worlds, dtype=bool)
        self._reasons = [""] * n_worlds
        self._free_qpos = self.index.qpos_adr[:, None] + np.arange(7)
        self._free_qvel = self.index.qvel_adr[:, None] + np.arange(6)

    @property
    def substep_s(self) -> float:
        """Physics timestep."""
        return self._dt

    @property
    def time_s(self) -> np.ndarray:
        """(W,) each world's clock, s since its last reset."""
        return np.array([queue.clock_s for queue in self._queues])

    @property
    def latency_steps(self) -> np.ndarray:
        """(W,) each world's actuation latency in physics steps."""
        return np.array([queue.latency_steps for queue in self._queues])

    @property
    def diverged(self) -> np.ndarray:
        """(W,) bool: the worlds whose simulation failed since their last reset (a copy)."""
        return self._diverged.copy()

    def divergence_reasons(self) -> dict[int, str]:
        """Why each diverged world failed: world -> the simulator's warning or error, and when."""
        return {int(w): self._reasons[w] for w in np.flatnonzero(self._diverged)}

    def substeps_for(self, duration_s: float) -> np.ndarray:
        """(W,) physics steps that advance each world's clock by ``duration_s``."""
        return np.array([queue.substeps_for(duration_s) for queue in self._queues])

    def _set_latency_and_scale(
        self, world: int, physics_per_vehicle: Sequence[PhysicsParams], actuation_latency_s: float
    ) -> None:
        """World ``world``'s latency queue and commanded-to-achieved gains from its physics."""
        self._queues[world].latency_steps = round(actuation_latency_s / self._dt)
        scale = command_scale(physics_per_vehicle)
        if scale is not None or self._scale is not None:
            if self._scale is None:
                self._scale = np.ones((self.n_worlds, len(self.vehicles), 2))
            self._scale[world] = 1.0 if scale is None else scale

    def _reset_ids(
        self, worlds: Sequence[int] | np.ndarray, poses: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The checked world ids of a reset, sorted, and their (k, m, 3) poses in that order,
        with their divergence, clocks and latency queues cleared."""
        worlds = world_indices(worlds, self.n_worlds)
        poses = np.asarray(poses, dtype=float)
        if poses.shape[:1] != worlds.shape:
            raise ValueError(f"poses must have one (m, 3) row per world, got {poses.shape}")
        poses = (
            np.stack([check_poses(p, len(self.vehicles)) for p in poses]) if len(poses) else poses
        )
        order = np.argsort(worlds, kind="stable")
        ids, poses = worlds[order], poses[order]
        self._diverged[ids] = False
        for world in ids:
            self._reasons[world] = ""
            self._queues[world].clear()
        return ids, poses

    def _live_wheel_targets(
        self, commands: np.ndarray, duration_s: float, worlds: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The worlds a step moves (chosen and not diverged, sorted) and their (k, m, 2) wheel
        targets; ValueError names a bad command (of a moved world only) or duration."""
        commands = np.asarray(commands, dtype=float)
        m = len(self.vehicles)
        if commands.shape != (self.n_worlds, m, 2):
            raise ValueError(
                f"commands must have shape ({self.n_worlds}, {m}, 2), got {commands.shape}"
            )
        chosen = (
            np.arange(self.n_worlds) if worlds is None else world_indices(worlds, self.n_worlds)
        )
        live = np.unique(chosen[~self._diverged[chosen]])
        bad = ~np.isfinite(commands[live])
        if bad.any():
            k, row, col = np.argwhere(bad)[0]
            raise ValueError(
                f"command for world {live[k]}, vehicle {row} ({'v' if col == 0 else 'w'}) is "
                f"{commands[live[k], row, col]}"
            )
        if not (np.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"duration must be a finite number >= 0 s, got {duration_s}")
        # One stacked matmul: numpy runs the (m, 2) @ (2, 2) product of each world as its own
        # BLAS call, the single backend's call.
        wheel = self.dynamics.wheel_targets(
            commands[live], None if self._scale is None else self._scale[live]
        )
        return live, wheel

    def _planar_state(
        self, ids: np.ndarray, velocities: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(k, m, 6) free-joint and (k, m, 2) wheel velocities that give each vehicle of worlds
        ``ids`` its (forward speed, yaw rate[, sideways speed]) row of ``velocities``, the wheels
        rolling without slip (``set_planar_velocities``)."""
        velocities = np.asarray(velocities, dtype=float)
        m = len(self.vehicles)
        if (
            velocities.shape not in ((len(ids), m, 2), (len(ids), m, 3))
            or not np.isfinite(velocities).all()
        ):
            raise ValueError(f"velocities must be finite, of shape ({len(ids)}, {m}, 2 or 3)")
        yaw = self.poses()[ids, :, 2]
        sideways = velocities[..., 2] if velocities.shape[-1] == 3 else 0.0
        # Free-joint linear velocity is in the world frame, angular velocity in the body frame.
        free = np.zeros((len(ids), m, 6))
        free[..., 0] = velocities[..., 0] * np.cos(yaw) - sideways * np.sin(yaw)
        free[..., 1] = velocities[..., 0] * np.sin(yaw) + sideways * np.cos(yaw)
        free[..., 5] = velocities[..., 1]
        # No envelope clipping: these are states, not commands.
        return free, self.dynamics.wheel_speeds(velocities[..., :2])

    def poses_and_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """(W, m, 3) [x, y, yaw] and (W, m, 2) [forward speed, yaw rate] of every world."""
        raise NotImplementedError

    def poses(self) -> np.ndarray:
        """(W, m, 3) [x, y, yaw]."""
        return self.poses_and_velocities()[0]

    def body_velocities(self) -> np.ndarray:
        """(W, m, 2) [forward speed m/s, yaw rate rad/s]."""
        return self.poses_and_velocities()[1]


class BatchedMujocoBackend(SceneWorlds):
    """``n_worlds`` copies of the scene of ``vehicles``, each with its own state, physics and clock.

    ``batch`` is the live ``mujoco.batch.Batch`` and ``model`` the model it copied; poses are
    (W, m, 3) [x, y, yaw], commands and body velocities (W, m, 2).
    """

    def __init__(
        self,
        vehicles: Sequence[str],
        n_worlds: int,
        physics: PhysicsParams | None = None,
        vehicle_spec: VehicleSpec | None = None,
        nthread: int | None = None,
    ) -> None:
        if nthread is None:
            nthread = default_threads()
        if nthread < 1:
            raise ValueError(f"nthread must be >= 1, got {nthread}")
        super().__init__(vehicles, n_worlds, physics, vehicle_spec)
        self.batch = mujoco.batch.Batch(self.model, n_worlds, nthread=nthread)
        # Every world starts from MjData's defaults, as a fresh MujocoBackend's data does.
        self.batch.reset(stage=_NO_STAGE)
        # Live (W, ...) views of the state rows.
        self._qpos = self.batch.bind("qpos")
        self._qvel = self.batch.bind("qvel")
        self._ctrl = self.batch.bind("ctrl")
        self._time = self.batch.bind("time")

    @property
    def nthread(self) -> int:
        """Threads of the batch (the caller's included)."""
        return self.batch.nthread

    def set_world_physics(
        self,
        world: int,
        physics_per_vehicle: Sequence[PhysicsParams],
        actuation_latency_s: float,
    ) -> None:
        """World ``world``'s per-vehicle physics and latency, as ``MujocoBackend.set_vehicle_physics``.

        Written into that world's per-simulation model fields only; takes effect at its next reset.
        """
        if not (np.isfinite(actuation_latency_s) and actuation_latency_s >= 0):
            raise ValueError(f"latency must be a finite number >= 0 s, got {actuation_latency_s}")
        apply_world_vehicle_physics(
            self.batch, world, self.vehicles, physics_per_vehicle, self.vehicle_spec
        )
        self._set_latency_and_scale(world, physics_per_vehicle, actuation_latency_s)

    def reset(self, worlds: Sequence[int] | np.ndarray, poses: np.ndarray) -> None:
        """Place the vehicles of each of ``worlds`` at rest at its (m, 3) row of ``poses`` (k, m, 3).

        Per world exactly ``MujocoBackend.reset``: MuJoCo's defaults, the poses, 0.2 s of settling
        with the wheels held, then the clock and latency queue start at 0. Clears the world's
        divergence; the other worlds are untouched.
        """
        ids, poses = self._reset_ids(worlds, poses)  # the batch takes sorted, unique ids
        if not ids.size:
            return
        self.batch.reset(ids, stage=_NO_STAGE)
        for world, world_poses in zip(ids, poses, strict=True):
            self.index.set_poses_qpos(self._qpos[world], world_poses)
        settled = self._step_worlds(ids, self._settle_steps, None, "settling after reset")
        self._time[settled] = 0.0

    def step(
        self, commands: np.ndarray, duration_s: float, worlds: np.ndarray | None = None
    ) -> None:
        """Hold (W, m, 2) [v, ω] commands for ``duration_s`` seconds in every world not diverged
        (or in those of ``worlds``, indices; the others keep their state and clock).

        Per world exactly ``MujocoBackend.step``; the commands of diverged or unstepped worlds are
        ignored (they may be anything, NaN included).
        """
        live, wheel = self._live_wheel_targets(commands, duration_s, worlds)
        # Worlds without latency hold one target over the step: write it into ctrl and step them
        # with those of the same substep count, as MujocoBackend does. The others get each
        # substep's targets from their latency queue, and the worlds with the same number of
        # substeps then run in one rollout call, whatever their latencies.
        held: dict[int, list[int]] = {}
        by_steps: dict[int, list[tuple[int, np.ndarray]]] = {}
        actuators = self.index.actuator_ids
        for world, ctrl in zip(live.tolist(), wheel, strict=True):
            queue = self._queues[world]
            if queue.latency_steps == 0:
                ((_, steps),) = queue.advance(ctrl, duration_s)
                self._ctrl[world, actuators] = ctrl
                if steps:
                    held.setdefault(steps, []).append(world)
                continue
            current = self._ctrl[world].copy()
            rows = []
            for wheel_ctrl, steps in queue.advance(ctrl, duration_s):
                if wheel_ctrl is not None:
                    current[actuators] = wheel_ctrl
                rows.append(np.broadcast_to(current, (steps, current.size)))
                current = current.copy()
            total = sum(len(r) for r in rows)
            if total == 0:
                self._ctrl[world] = current  # no physics step: the targets wait in ctrl
                continue
            by_steps.setdefault(total, []).append((world, np.concatenate(rows)))
        when = "step ending at t = {t:.3f} s"
        for total, worlds_held in sorted(held.items()):
            self._step_worlds(np.array(worlds_held), total, None, when)
        for total, members in sorted(by_steps.items()):
            ids = np.array([world for world, _ in members])
            control = np.stack([rows for _, rows in members])
            self._step_worlds(ids, total, control, when)

    def set_planar_velocities(
        self, worlds: Sequence[int] | np.ndarray, velocities: np.ndarray
    ) -> None:
        """Give each vehicle of ``worlds`` a (forward speed m/s, yaw rate rad/s[, sideways speed
        m/s]) row of ``velocities`` (k, m, 2 or 3), its wheels rolling without slip at the
        matching forward speeds.

        For a trajectory segment started in motion (multiple shooting): call it after
        :meth:`reset`, which leaves the vehicles at rest on the settled contacts.
        """
        ids = world_indices(worlds, self.n_worlds)
        free, wheels = self._planar_state(ids, velocities)
        for k, world in enumerate(ids.tolist()):
            self._qvel[world, self._free_qvel] = free[k]
            self._qvel[world, self.index.wheel_qvel_adr] = wheels[k]

    def drive(self, worlds: Sequence[int] | np.ndarray, wheel_targets: np.ndarray) -> np.ndarray:
        """Step each of ``worlds`` (unique) one substep per row of its wheel-target sequence
        ``wheel_targets`` (k, nstep, m, 2) [left, right] rad/s; return the poses after every
        substep, (k, nstep, m, 3).

        The caller schedules the targets (latency included); the worlds' clocks and latency
        queues are not used. A world that fails is flagged as in :meth:`step` and its later poses
        repeat its last good ones.
        """
        ids = world_indices(worlds, self.n_worlds)
        targets = np.asarray(wheel_targets, dtype=float)
        k, nstep = len(ids), targets.shape[1] if targets.ndim == 4 else 0
        if targets.shape != (k, nstep, len(self.vehicles), 2) or not np.isfinite(targets).all():
            raise ValueError(
                f"wheel_targets must be finite, of shape ({k}, nstep, {len(self.vehicles)}, 2)"
            )
        if len(np.unique(ids)) != k:
            raise ValueError("drive takes each world once")
        order = np.argsort(ids, kind="stable")
        control = np.zeros((k, nstep, self.model.nu))
        control[:, :, self.index.actuator_ids] = targets[order]
        # Recorded into our own array, so that the worlds run before a SimulationError keep theirs.
        qpos = np.repeat(self._qpos[ids[order]][:, None], nstep, axis=1)
        self._step_worlds(
            ids[order], nstep, control, "a driven segment", record=("qpos",), out={"qpos": qpos}
        )
        qpos = qpos[np.argsort(order, kind="stable")]
        poses, _ = read_poses_and_velocities(
            qpos[..., self._free_qpos], np.zeros((*qpos.shape[:2], *self._free_qvel.shape))
        )
        return poses

    def _step_worlds(
        self,
        ids: np.ndarray,
        nstep: int,
        control: np.ndarray | None,
        when: str,
        record: tuple[str, ...] = (),
        out: dict[str, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Run ``nstep`` substeps of worlds ``ids`` (sorted), with per-substep ctrl ``control``
        (len(ids), nstep, nu) or the ctrl they hold; flag the failed ones; return the others.
        With ``control``, the ``record`` fields after every substep go into ``out``."""
        failed: dict[int, str] = {}
        try:
            if control is None:
                self.batch.step(ids, nstep=nstep)
            else:
                self.batch.rollout(
                    nstep, control, control_spec=_CTRL_SPEC, record=record, ids=ids, out=out
                )
        except mujoco.batch.SimulationError as error:
            # Those worlds kept their state from before the call; the others ran to completion.
            failed.update({int(w): f"MuJoCo error: {self.batch.error(int(w))}" for w in error.ids})
        counts = self.batch.warning[ids, :, 1]  # (k, mjNWARNING) warning counters since the reset
        finite = np.isfinite(self._qpos[ids]).all(axis=1) & np.isfinite(self._qvel[ids]).all(axis=1)
        suspect = np.flatnonzero(counts.any(axis=1) | ~finite)
        for k, world in zip(suspect.tolist(), ids[suspect].tolist(), strict=True):
            if world in failed:
                continue
            moment = when.format(t=self._queues[world].clock_s)
            if counts[k].any():
                names = ", ".join(warning_names(counts[k]))
                failed[world] = f"MuJoCo warning during {moment}: {names}"
            elif not finite[k]:
                failed[world] = f"non-finite qpos or qvel after {moment}"
        for world, reason in failed.items():
            self._diverged[world] = True
            self._reasons[world] = reason
        return ids[~self._diverged[ids]]

    def poses_and_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """(W, m, 3) [x, y, yaw] and (W, m, 2) [forward speed, yaw rate] of every world.

        The single backend's read-out (``read_poses_and_velocities``) over every world, so that
        each world's values are bit-identical to it; a diverged world reads its frozen state.
        """
        return read_poses_and_velocities(
            self._qpos[:, self._free_qpos], self._qvel[:, self._free_qvel]
        )

    def wheel_rim_speeds(self) -> np.ndarray:
        """(W, m, 2) left/right wheel angular speed times wheel radius, m/s."""
        return self._qvel[:, self.index.wheel_qvel_adr] * self.vehicle_spec.wheel_radius_m
