"""W worlds of one siege scene on MuJoCo Warp (``mujoco_warp``): NVIDIA GPUs, or Warp's CPU device.

:class:`WarpMujocoBackend` has the interface and the task rules of
:class:`~siege_mj.sim.batched.BatchedMujocoBackend`: the same MJCF (``scene.build_model``), the same
command envelope and wheel map (:class:`~siege_mj.sim.dynamics.VehicleDynamics`), clock and latency
queue (:class:`~siege_mj.sim.backends.ActuationQueue`), per-world vehicle physics written by the same
writer (``scene._write_vehicle_physics``), 0.2 s of settling after a reset, and ``diverged`` worlds
frozen until their reset. It is not bit-identical to the C backend: MuJoCo Warp computes in float32
and solves contacts in its own order; ``tests/test_warp_backend.py`` compares the two within
tolerances. World w of it is bit-identical to a 1-world ``WarpMujocoBackend`` on the same device.

MuJoCo Warp steps every world of a ``Data`` at once. A world that is not to move (not chosen, or
diverged, or a world being settled while others are not) gets its state back afterwards: qpos,
qvel, act, ctrl, time and the solver's warm start are the whole of what the next step reads.
"""

from __future__ import annotations

import importlib.util
import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.sim.backends import read_poses_and_velocities
from siege_mj.sim.batched import SceneWorlds
from siege_mj.sim.errors import MissingExtraError, PhysicsDivergenceError
from siege_mj.sim.inputs import world_indices
from siege_mj.sim.scene import VEHICLE_PHYSICS_FIELDS, _write_vehicle_physics

WARP_EXTRA_HINT = "the mujoco_warp backend needs the [warp] extra: pip install 'siege-mj[warp]'"
# The Data fields a step reads besides what it recomputes (the state of mjSTATE_INTEGRATION).
_STATE_FIELDS = ("qpos", "qvel", "act", "ctrl", "time", "qacc_warmstart")
# Fields mj_setConst derives from the per-world masses and inertias: per world as well.
_DERIVED_FIELDS = ("body_subtreemass", "body_invweight0", "dof_invweight0", "actuator_acc0")


def warp_available() -> bool:
    """Whether ``mujoco_warp`` (and so Warp) can be imported."""
    return importlib.util.find_spec("mujoco_warp") is not None


def _import_warp() -> tuple[Any, Any]:
    if not warp_available():
        raise MissingExtraError(WARP_EXTRA_HINT)
    import mujoco_warp
    import warp

    # No banner and no line per compiled module on every start.
    warp.config.quiet = True
    warp.config.log_level = max(warp.config.log_level, warp.LOG_WARNING)
    return warp, mujoco_warp


def default_device() -> str:
    """``cuda`` where Warp sees a GPU, else ``cpu`` (Warp's CPU device, for development and tests)."""
    warp, _ = _import_warp()
    warp.init()
    return "cuda" if warp.get_cuda_device_count() > 0 else "cpu"


class WarpMujocoBackend(SceneWorlds):
    """``n_worlds`` copies of the scene of ``vehicles`` on MuJoCo Warp, on ``device``.

    The interface of :class:`~siege_mj.sim.batched.BatchedMujocoBackend`: poses (W, m, 3)
    [x, y, yaw], commands and body velocities (W, m, 2), :attr:`diverged`,
    :meth:`set_world_physics`, :meth:`reset` and :meth:`step` of chosen worlds.
    """

    def __init__(
        self,
        vehicles: Sequence[str],
        n_worlds: int,
        physics: PhysicsParams | None = None,
        vehicle_spec: VehicleSpec | None = None,
        device: str | None = None,
    ) -> None:
        self._wp, self._mjw = _import_warp()
        self.device = device or default_device()
        super().__init__(vehicles, n_worlds, physics, vehicle_spec)
        # What a diverged world reads until its reset: its last state before the failure.
        self._frozen_qpos = np.zeros((n_worlds, self.model.nq))
        self._frozen_qvel = np.zeros((n_worlds, self.model.nv))
        # Per-world vehicle physics, kept on the host in float64 and uploaded at the next reset.
        self._fields = {
            name: np.repeat(getattr(self.model, name)[None], n_worlds, axis=0)
            for name in VEHICLE_PHYSICS_FIELDS
        }
        self._physics_dirty = False
        with self._wp.ScopedDevice(self.device):
            batched = VEHICLE_PHYSICS_FIELDS + _DERIVED_FIELDS
            self.warp_model = self._mjw.put_model(
                self.model, batch_sizes={name: n_worlds for name in batched}
            )
            self.warp_model.opt.warn_overflow = 0  # overflows are read per world, not printed
            nconmax, njmax = self._capacity()
            self.warp_data = self._mjw.make_data(
                self.model, nworld=n_worlds, nconmax=nconmax, njmax=njmax
            )
            # One physics step of every world as a captured graph (a CUDA graph, or Warp's C++
            # replay on the CPU): launching MuJoCo Warp's ~100 kernels from Python took 8x as long
            # on the CPU. Capturing records the launches without running them.
            self._wp.capture_begin()
            try:
                self._mjw.step(self.warp_model, self.warp_data)
            finally:
                self._step_graph = self._wp.capture_end()
        # Overflows that lose contacts or constraints; running out of solver iterations does not.
        overflow = self._mjw._src.types.OverflowType
        self._failing_overflow = int(overflow.ALL & ~(overflow.ITERATIONS | overflow.LS_ITERATIONS))
        self._overflow_names = {
            int(flag): flag.name for flag in overflow if flag.name not in ("NONE", "ALL")
        }

    def _capacity(self) -> tuple[int, int]:
        """(contacts, constraint rows) per world: 16 contacts a vehicle and 16 more (at most one a
        geom pair), each at the largest condim, and room for the joints' rows."""
        pairs = self.model.ngeom * (self.model.ngeom - 1) // 2
        contacts = min(pairs, 16 * len(self.vehicles) + 16)
        return contacts, contacts * int(self.model.geom_condim.max()) + 8 * self.model.nv

    def set_world_physics(
        self, world: int, physics_per_vehicle: Sequence[PhysicsParams], actuation_latency_s: float
    ) -> None:
        """World ``world``'s per-vehicle physics and latency; takes effect at its next reset."""
        if not 0 <= world < self.n_worlds:
            raise ValueError(f"world must be in [0, {self.n_worlds}), got {world}")
        if not (np.isfinite(actuation_latency_s) and actuation_latency_s >= 0):
            raise ValueError(f"latency must be a finite number >= 0 s, got {actuation_latency_s}")
        row = {name: values[world] for name, values in self._fields.items()}
        _write_vehicle_physics(
            self.model,
            row,
            self.vehicles,
            physics_per_vehicle,
            self.vehicle_spec,
            (self.model.body_mass, self.model.body_inertia),
        )
        self._physics_dirty = True
        self._set_latency_and_scale(world, physics_per_vehicle, actuation_latency_s)

    def reset(self, worlds: Sequence[int] | np.ndarray, poses: np.ndarray) -> None:
        """Place the vehicles of each of ``worlds`` at rest at its (m, 3) row of ``poses`` (k, m, 3):
        MuJoCo's defaults, the poses, 0.2 s of settling with the wheels held, clock and latency
        queue at 0 (``BatchedMujocoBackend.reset``). The other worlds are untouched."""
        ids, poses = self._reset_ids(worlds, poses)
        if not ids.size:
            return
        if self._physics_dirty:
            self._upload_physics()
        mask = np.zeros(self.n_worlds, dtype=bool)
        mask[ids] = True
        with self._wp.ScopedDevice(self.device):
            self._mjw.reset_data(
                self.warp_model, self.warp_data, reset=self._wp.array(mask, dtype=bool)
            )
        qpos = self.warp_data.qpos.numpy()
        for world, world_poses in zip(ids, poses, strict=True):
            self.index.set_poses_qpos(qpos[world], world_poses)
        self.warp_data.qpos.assign(qpos)
        self._advance(ids, [(np.zeros((len(ids), self.model.nu)), self._settle_steps)], "settling")
        time = self.warp_data.time.numpy()
        time[ids] = 0.0
        self.warp_data.time.assign(time)

    def _upload_physics(self) -> None:
        """Copy the host's per-world physics to the device and derive the constants from it."""
        for name, values in self._fields.items():
            getattr(self.warp_model, name).assign(values)
        with self._wp.ScopedDevice(self.device):
            self._mjw.set_const(self.warp_model, self.warp_data)
        self._physics_dirty = False

    def step(
        self, commands: np.ndarray, duration_s: float, worlds: np.ndarray | None = None
    ) -> None:
        """Hold (W, m, 2) [v, ω] commands for ``duration_s`` seconds in every world not diverged
        (or in those of ``worlds``); the commands of the other worlds are ignored."""
        live, wheel = self._live_wheel_targets(commands, duration_s, worlds)
        ctrl = self.warp_data.ctrl.numpy()
        actuators = self.index.actuator_ids
        # A world without latency holds one target over the step; the others get each substep's
        # targets from their latency queue as (wheel targets from then on, steps). Worlds with the
        # same number of substeps step together.
        held: dict[int, list[int]] = {}
        by_steps: dict[int, list[tuple[int, list[tuple[np.ndarray, int]]]]] = {}
        waiting = []  # worlds given no physics step: their targets wait in ctrl
        for world, target in zip(live.tolist(), wheel, strict=True):
            queue = self._queues[world]
            if queue.latency_steps == 0:
                ((_, steps),) = queue.advance(target, duration_s)
                ctrl[world, actuators] = target
                (held.setdefault(steps, []) if steps else waiting).append(world)
                continue
            current = ctrl[world].copy()
            schedule = []
            for wheel_ctrl, steps in queue.advance(target, duration_s):
                if wheel_ctrl is not None:
                    current = current.copy()
                    current[actuators] = wheel_ctrl
                schedule.append((current, steps))
            ctrl[world] = current
            total = sum(steps for _, steps in schedule)
            if total:
                by_steps.setdefault(total, []).append((world, schedule))
            else:
                waiting.append(world)
        for steps, members in held.items():
            ids = np.array(members)
            self._advance(ids, [(ctrl[ids], steps)], "step")
        for members in by_steps.values():
            ids = np.array([world for world, _ in members])
            self._advance(ids, _merge_schedules([s for _, s in members]), "step")
        if waiting:
            kept = self.warp_data.ctrl.numpy()
            kept[waiting] = ctrl[waiting]
            self.warp_data.ctrl.assign(kept)

    def _advance(self, ids: np.ndarray, schedule: list[tuple[np.ndarray, int]], when: str) -> None:
        """Step worlds ``ids`` through ``schedule``: (ctrl rows (len(ids), nu), substeps) in order;
        every other world gets its state back; flag the stepped worlds that failed."""
        data = self.warp_data
        others = np.setdiff1d(np.arange(self.n_worlds), ids)
        saved = {name: getattr(data, name).numpy()[others].copy() for name in _STATE_FIELDS}
        before = (data.qpos.numpy()[ids].copy(), data.qvel.numpy()[ids].copy())
        data.overflow.zero_()
        with self._wp.ScopedDevice(self.device):
            for rows, steps in schedule:
                ctrl = data.ctrl.numpy()
                ctrl[ids] = rows
                data.ctrl.assign(ctrl)
                for _ in range(steps):
                    self._wp.capture_launch(self._step_graph)
        for name, values in saved.items():
            if others.size:
                field = getattr(data, name).numpy()
                field[others] = values
                getattr(data, name).assign(field)
        self._flag_failures(ids, before, when)

    def _flag_failures(
        self, ids: np.ndarray, before: tuple[np.ndarray, np.ndarray], when: str
    ) -> None:
        qpos, qvel = self.warp_data.qpos.numpy()[ids], self.warp_data.qvel.numpy()[ids]
        overflow = self.warp_data.overflow.numpy()[ids] & self._failing_overflow
        finite = np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1)
        failed = np.flatnonzero(~finite | (overflow != 0))
        if not failed.size:
            return
        for k in failed.tolist():
            world = int(ids[k])
            moment = f"{when} ending at t = {self._queues[world].clock_s:.3f} s"
            if overflow[k]:
                names = [n for flag, n in self._overflow_names.items() if overflow[k] & flag]
                self._reasons[world] = f"MuJoCo Warp overflow during {moment}: {', '.join(names)}"
            else:
                self._reasons[world] = f"non-finite qpos or qvel after {moment}"
            self._diverged[world] = True
            self._frozen_qpos[world], self._frozen_qvel[world] = before[0][k], before[1][k]
        # The failed worlds restart from the defaults inside (so that they feed no NaN to the
        # shared contact buffers) while they read their frozen state until their reset.
        mask = np.zeros(self.n_worlds, dtype=bool)
        mask[ids[failed]] = True
        with self._wp.ScopedDevice(self.device):
            self._mjw.reset_data(
                self.warp_model, self.warp_data, reset=self._wp.array(mask, dtype=bool)
            )

    def _state(self) -> tuple[np.ndarray, np.ndarray]:
        """(W, nq) qpos and (W, nv) qvel in float64, diverged worlds at their frozen state."""
        qpos = self.warp_data.qpos.numpy().astype(float)
        qvel = self.warp_data.qvel.numpy().astype(float)
        frozen = self._diverged
        qpos[frozen], qvel[frozen] = self._frozen_qpos[frozen], self._frozen_qvel[frozen]
        return qpos, qvel

    def poses_and_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """(W, m, 3) [x, y, yaw] and (W, m, 2) [forward speed, yaw rate] of every world."""
        qpos, qvel = self._state()
        return read_poses_and_velocities(qpos[:, self._free_qpos], qvel[:, self._free_qvel])

    def wheel_rim_speeds(self) -> np.ndarray:
        """(W, m, 2) left/right wheel angular speed times wheel radius, m/s."""
        return self._state()[1][:, self.index.wheel_qvel_adr] * self.vehicle_spec.wheel_radius_m

    def set_planar_velocities(
        self, worlds: Sequence[int] | np.ndarray, velocities: np.ndarray
    ) -> None:
        """As ``BatchedMujocoBackend.set_planar_velocities``: each vehicle of ``worlds`` its
        (forward speed, yaw rate[, sideways speed]) row of ``velocities``, wheels rolling."""
        ids = world_indices(worlds, self.n_worlds)
        free, wheels = self._planar_state(ids, velocities)
        qvel = self.warp_data.qvel.numpy()
        for k, world in enumerate(ids.tolist()):
            qvel[world, self._free_qvel] = free[k]
            qvel[world, self.index.wheel_qvel_adr] = wheels[k]
        self.warp_data.qvel.assign(qvel)


def _merge_schedules(
    schedules: list[list[tuple[np.ndarray, int]]],
) -> list[tuple[np.ndarray, int]]:
    """One schedule of (ctrl rows (k, nu), steps) for k worlds of the same total substeps, split
    wherever any world's targets change."""
    bounds = sorted({0, *(b for s in schedules for b in np.cumsum([n for _, n in s]).tolist())})
    merged = []
    for start, end in itertools.pairwise(bounds):
        rows = []
        for schedule in schedules:
            edge = 0
            for ctrl, steps in schedule:
                if edge <= start < edge + steps:
                    rows.append(ctrl)
                    break
                edge += steps
        merged.append((np.stack(rows), end - start))
    return merged


class WarpSingleBackend:
    """One world of :class:`WarpMujocoBackend` behind the single-backend interface
    (``siege_mj.sim.backends.Backend``): the single env of ``backend = "mujoco_warp"``.

    A failed simulation raises ``PhysicsDivergenceError``, as ``MujocoBackend`` does.
    """

    def __init__(
        self,
        vehicles: Sequence[str],
        physics: PhysicsParams | None = None,
        vehicle_spec: VehicleSpec | None = None,
        device: str | None = None,
    ) -> None:
        self.worlds = WarpMujocoBackend(vehicles, 1, physics, vehicle_spec, device)
        self.vehicles = self.worlds.vehicles
        self.vehicle_spec = self.worlds.vehicle_spec
        self.dynamics = self.worlds.dynamics
        self.physics = self.worlds.physics

    @property
    def time_s(self) -> float:
        return float(self.worlds.time_s[0])

    @property
    def substep_s(self) -> float:
        return self.worlds.substep_s

    def set_vehicle_physics(
        self, physics: Sequence[PhysicsParams], actuation_latency_s: float
    ) -> None:
        """Per-vehicle physics and the latency; take effect at the next reset."""
        self.worlds.set_world_physics(0, physics, actuation_latency_s)

    def reset(self, poses: np.ndarray) -> None:
        self.worlds.reset([0], np.asarray(poses, dtype=float)[None])
        self._raise_if_diverged()

    def step(self, commands: np.ndarray, duration_s: float) -> None:
        self.worlds.step(np.asarray(commands, dtype=float)[None], duration_s)
        self._raise_if_diverged()

    def _raise_if_diverged(self) -> None:
        if self.worlds.diverged[0]:
            raise PhysicsDivergenceError(self.worlds.divergence_reasons()[0])

    def poses_and_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        poses, velocities = self.worlds.poses_and_velocities()
        return poses[0], velocities[0]

    def poses(self) -> np.ndarray:
        return self.poses_and_velocities()[0]

    def body_velocities(self) -> np.ndarray:
        return self.poses_and_velocities()[1]

    def wheel_rim_speeds(self) -> np.ndarray:
        return self.worlds.wheel_rim_speeds()[0]


def warm_up(device: str | None = None) -> None:
    """Compile MuJoCo Warp's kernels for the scenes used most (one vehicle; three pursuers and the
    target) into Warp's on-disk kernel cache, so that the first run does not wait for them (minutes
    on the CPU device). ``scripts/setup.sh`` calls it."""
    from siege_mj.sim.scene import vehicle_names

    for vehicles in (("pursuer0",), vehicle_names(3)):
        sim = WarpMujocoBackend(vehicles, 2, device=device)
        row = np.zeros((len(vehicles), 3))
        row[:, 0] = np.arange(len(vehicles)) * 0.5
        sim.reset([0, 1], np.stack([row, row]))
        sim.step(np.zeros((2, len(vehicles), 2)), sim.substep_s)
