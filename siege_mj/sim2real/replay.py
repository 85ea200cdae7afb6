"""Open-loop replay of logged commands, and the kinematic-vs-physics gap.

A command file is a trajectory log (``siege_mj.sim2real.logio``): each vehicle's first row is its
start pose (it must have one), and a command ``(cmd_v, cmd_w)`` is held from its row's time until
the vehicle's next command (:attr:`~siege_mj.sim2real.logio.VehicleTrack.held_cmd`; a vehicle
stands still until its first). Later poses in a command file are ignored. The simulated log has a
pose at every row of each vehicle and the command file's commands (empty where it had none).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.cores import default_threads
from siege_mj.geometry import wrap_angle
from siege_mj.sim.backends import Backend
from siege_mj.sim.batched import BatchedMujocoBackend
from siege_mj.sim.errors import PhysicsDivergenceError
from siege_mj.sim.factory import make_backend
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack


def replay_log(
    commands: TrajectoryLog,
    backend: str = "mujoco",
    physics: PhysicsParams | None = None,
    vehicle: VehicleSpec | None = None,
) -> TrajectoryLog:
    """Simulate every vehicle of ``commands`` from its first pose under its logged commands.

    All vehicles share one scene (they can collide) and the geometry ``vehicle`` (default: the
    paper's). The clock starts at the earliest first time; a vehicle whose log starts later stands
    still, at its first pose, until then.
    """
    names = commands.vehicles
    starts = start_poses(commands)
    if backend != "kinematic":
        check_start_apart(names, list(starts), vehicle or VehicleSpec())
    return replay_on(make_backend(backend, names, physics, vehicle), commands)


def start_poses(commands: TrajectoryLog) -> np.ndarray:
    """The first row's pose of each vehicle (m, 3), in log order; ValueError if one has none."""
    for name in commands.vehicles:
        track = commands.track(name)
        if not track.has_pose[0]:
            raise ValueError(
                f"vehicle {name!r}: its first row (t={float(track.t[0])!r} s) has no pose; a "
                "replay starts from the first row's pose"
            )
    return np.array([commands.track(name).pose[0] for name in commands.vehicles])


def replay_on(sim: Backend, commands: TrajectoryLog) -> TrajectoryLog:
    """:func:`replay_log` on a given simulator of ``commands``' vehicles (reset here), e.g. a
    :class:`MujocoBackend` whose per-vehicle physics were set with ``set_vehicle_physics``."""
    names = commands.vehicles
    tracks = [commands.track(name) for name in names]
    sim.reset(start_poses(commands))
    times = np.unique(np.concatenate([track.t for track in tracks]))
    poses_at = {
        name: np.empty((len(track.t), 3)) for name, track in zip(names, tracks, strict=True)
    }
    row = dict.fromkeys(names, 0)
    active = np.zeros((len(names), 2))
    for k, t in enumerate(times):
        pose_now = sim.poses()
        for i, (name, track) in enumerate(zip(names, tracks, strict=True)):
            if row[name] < len(track.t) and track.t[row[name]] == t:
                poses_at[name][row[name]] = pose_now[i]
                active[i] = track.held_cmd[row[name]]
                row[name] += 1
        if k + 1 < len(times):
            sim.step(active, float(times[k + 1] - t))
    return TrajectoryLog(
        {
            name: VehicleTrack(name=name, t=track.t, pose=poses_at[name], cmd=track.cmd)
            for name, track in zip(names, tracks, strict=True)
        }
    )


class StartOverlapError(ValueError):
    """Two vehicles of a log start inside each other: contact physics would fling them apart."""


def check_start_apart(
    names: Sequence[str], poses: Sequence[np.ndarray], vehicle: VehicleSpec
) -> None:
    """Raise :class:`StartOverlapError` if two start positions are closer than the chassis width.

    Closer than that, two chassis overlap whatever their headings (each contains a disc of that
    diameter), and MuJoCo's contacts push them apart violently or diverge. The kinematic twin has no
    contacts and replays such a log as given.
    """
    width = min(vehicle.chassis_width_m, vehicle.chassis_length_m)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            d = float(np.hypot(*(np.asarray(poses[i][:2]) - np.asarray(poses[j][:2]))))
            if d < width:
                raise StartOverlapError(
                    f"{names[i]} and {names[j]} start {d:.3f} m apart, closer than the chassis "
                    f"({width:.3f} m): their bodies interpenetrate (replay with --backend "
                    "kinematic, or move them apart)"
                )


# PhysicsParams fields that live in the model's options, shared by all worlds of one batch.
_OPTION_FIELDS = ("timestep_s", "integrator", "cone", "impratio", "noslip_iterations")


class BatchedReplay:
    """Replays one command log under many physics parameter sets at once: one world each.

    Every call of :meth:`replay` runs its parameter sets as worlds of a
    :class:`~siege_mj.sim.batched.BatchedMujocoBackend` (the same commands in every world, each
    world's physics and latency through ``set_world_physics``). The backends are kept between
    calls, one per number of worlds, so that a caller evaluating batches of the same sizes (a
    least-squares fit) builds each MuJoCo model once.

    World w's log is bit-identical, whatever the batch replayed before, to :func:`replay_on` of a
    fresh :class:`MujocoBackend` built with ``base`` whose physics were set once to ``physics[w]``
    with ``set_vehicle_physics``, and to :func:`replay_log` with ``physics[w]`` when its
    ``vehicle_mass_kg`` equals ``base``'s: a model compiled with another mass holds inertias that
    differ in the last bits from the written ones.

    A world whose simulation diverges raises :class:`PhysicsDivergenceError` naming its parameters
    (as :func:`replay_log` raises for one), never a silent reset or a made-up residual.
    """

    def __init__(
        self,
        commands: TrajectoryLog,
        base: PhysicsParams | None = None,
        vehicle: VehicleSpec | None = None,
        nthread: int | None = None,
        max_worlds: int = 128,
    ) -> None:
        if max_worlds < 1:
            raise ValueError(f"max_worlds must be >= 1, got {max_worlds}")
        self.commands = commands
        self.base = base or PhysicsParams()
        self.vehicle = vehicle or VehicleSpec()
        self.nthread = default_threads() if nthread is None else nthread
        self.max_worlds = max_worlds
        self._tracks = [commands.track(name) for name in commands.vehicles]
        self._starts = start_poses(commands)
        check_start_apart(commands.vehicles, list(self._starts), self.vehicle)
        self._times = np.unique(np.concatenate([track.t for track in self._tracks]))
        self._backends: dict[int, BatchedMujocoBackend] = {}

    def replay(self, physics: Sequence[PhysicsParams]) -> list[TrajectoryLog]:
        """One simulated log per parameter set (in order); every vehicle gets that set's physics."""
        for params in physics:
            changed = [f for f in _OPTION_FIELDS if getattr(params, f) != getattr(self.base, f)]
            if changed:
                raise ValueError(
                    f"physics.{changed[0]} differs from the batch's ({getattr(params, changed[0])!r}"
                    f" vs {getattr(self.base, changed[0])!r}): option fields are shared by all "
                    "worlds; replay it with replay_log"
                )
        logs: list[TrajectoryLog] = []
        for first in range(0, len(physics), self.max_worlds):
            logs += self._replay_chunk(physics[first : first + self.max_worlds], first)
        return logs

    def _backend(self, n_worlds: int) -> BatchedMujocoBackend:
        if n_worlds not in self._backends:
            self._backends[n_worlds] = BatchedMujocoBackend(
                self.commands.vehicles, n_worlds, self.base, self.vehicle, self.nthread
            )
        return self._backends[n_worlds]

    def _replay_chunk(self, physics: Sequence[PhysicsParams], offset: int) -> list[TrajectoryLog]:
        k, names, tracks = len(physics), self.commands.vehicles, self._tracks
        sim = self._backend(k)
        for world, params in enumerate(physics):
            # The writer scales the inertia from the compiled model's, whatever the world held.
            sim.set_world_physics(world, [params] * len(names), params.actuation_latency_s)
        sim.reset(np.arange(k), np.broadcast_to(self._starts, (k, *self._starts.shape)))
        self._raise_if_diverged(sim, physics, offset)
        # The loop of replay_on, with (k, m, 3) poses and the same commands in every world.
        poses_at = [np.empty((k, len(track.t), 3)) for track in tracks]
        row = [0] * len(names)
        active = np.zeros((len(names), 2))
        for step, t in enumerate(self._times):
            pose_now = sim.poses()
            for i, track in enumerate(tracks):
                if row[i] < len(track.t) and track.t[row[i]] == t:
                    poses_at[i][:, row[i]] = pose_now[:, i]
                    active[i] = track.held_cmd[row[i]]
                    row[i] += 1
            if step + 1 < len(self._times):
                sim.step(
                    np.broadcast_to(active, (k, *active.shape)), float(self._times[step + 1] - t)
                )
                self._raise_if_diverged(sim, physics, offset)
        return [
            TrajectoryLog(
                {
                    name: VehicleTrack(name=name, t=track.t, pose=poses[w], cmd=track.cmd)
                    for name, track, poses in zip(names, tracks, poses_at, strict=True)
                }
            )
            for w in range(k)
        ]

    def _raise_if_diverged(
        self, sim: BatchedMujocoBackend, physics: Sequence[PhysicsParams], offset: int
    ) -> None:
        reasons = sim.divergence_reasons()
        if not reasons:
            return
        world, reason = next(iter(reasons.items()))
        params = physics[world]
        # The fields that set this world apart, so the message stays one readable line.
        changed = [
            f"{f.name}={getattr(params, f.name):g}"
            for f in dataclasses.fields(params)
            if f.name not in _OPTION_FIELDS
            and getattr(params, f.name) != getattr(self.base, f.name)
        ]
        others = f"; {len(reasons) - 1} other set(s) diverged too" if len(reasons) > 1 else ""
        raise PhysicsDivergenceError(
            f"replay diverged under physics set {offset + world} "
            f"({', '.join(changed) or 'the base physics'}): {reason}{others} (the simulation "
            "diverged or was given invalid input; it was not silently reset)"
        )


def replay_log_batched(
    commands: TrajectoryLog,
    physics: Sequence[PhysicsParams],
    vehicle: VehicleSpec | None = None,
    nthread: int | None = None,
) -> list[TrajectoryLog]:
    """:func:`replay_log` of ``commands`` under each of ``physics`` at once, as worlds of one batch
    (:class:`BatchedReplay` with ``physics[0]`` as its base; ``nthread`` default: :func:`siege_mj.cores.default_threads`)."""
    if not physics:
        return []
    return BatchedReplay(commands, physics[0], vehicle, nthread).replay(physics)


def rollout(
    backend: Backend, start_poses: np.ndarray, commands: np.ndarray, control_dt_s: float
) -> np.ndarray:
    """Poses (K+1, m, 3) from ``start_poses`` (m, 3) under commands (K, m, 2), each held ``control_dt_s``."""
    backend.reset(start_poses)
    poses = [backend.poses()]
    for command in commands:
        backend.step(command, control_dt_s)
        poses.append(backend.poses())
    return np.array(poses)


@dataclasses.dataclass(frozen=True)
class Gap:
    """Difference between two simulated trajectories of the same commands."""

    position_rmse_m: float
    heading_rmse_rad: float
    final_position_error_m: float


def trajectory_gap(reference: np.ndarray, other: np.ndarray) -> Gap:
    """Position and heading RMSE between two (K, m, 3) pose arrays (heading difference wrapped)."""
    position_error = np.linalg.norm(reference[..., :2] - other[..., :2], axis=-1)
    heading_error = wrap_angle(reference[..., 2] - other[..., 2])
    return Gap(
        position_rmse_m=float(np.sqrt(np.mean(position_error**2))),
        heading_rmse_rad=float(np.sqrt(np.mean(heading_error**2))),
        final_position_error_m=float(np.max(position_error[-1])),
    )


def kinematic_vs_physics_gap(
    commands: np.ndarray,
    control_dt_s: float = 0.1,
    start_poses: np.ndarray | None = None,
    physics: PhysicsParams | None = None,
    vehicle: VehicleSpec | None = None,
) -> Gap:
    """Gap between eq. (1) and MuJoCo physics for commands (K, m, 2) [v, ω] held ``control_dt_s`` each.

    ``start_poses`` defaults to vehicles 1 m apart on the x axis, heading +x.
    """
    commands = np.asarray(commands, dtype=float)
    if commands.ndim == 2:
        commands = commands[:, None, :]
    n_vehicles = commands.shape[1]
    if start_poses is None:
        start_poses = np.array([[float(i), 0.0, 0.0] for i in range(n_vehicles)])
    vehicles = [f"pursuer{i}" for i in range(n_vehicles)]
    kinematic = rollout(
        make_backend("kinematic", vehicles, vehicle_spec=vehicle),
        start_poses,
        commands,
        control_dt_s,
    )
    physical = rollout(
        make_backend("mujoco", vehicles, physics, vehicle), start_poses, commands, control_dt_s
    )
    return trajectory_gap(kinematic, physical)


@dataclasses.dataclass(frozen=True)
class Manoeuvre:
    """One vehicle driven from rest at the origin under a constant command."""

    poses: np.ndarray  # (K+1, 3)
    velocities: np.ndarray  # (K, 2) forward speed, yaw rate after each step
    rim_speeds: np.ndarray  # (K, 2) left/right wheel rim speed after each step


def drive_from_rest(
    command: tuple[float, float],
    seconds: float,
    physics: PhysicsParams | None = None,
    step_s: float = 0.1,
    backend: str = "mujoco",
    vehicle: VehicleSpec | None = None,
) -> Manoeuvre:
    """Hold ``command`` = (v, ω) for ``seconds`` on one vehicle (geometry ``vehicle``) starting at
    rest at the origin."""
    sim = make_backend(backend, ["pursuer0"], physics, vehicle)
    sim.reset(np.zeros((1, 3)))
    poses, velocities, rims = [sim.poses()[0]], [], []
    for _ in range(round(seconds / step_s)):
        sim.step(np.array([command], dtype=float), step_s)
        poses.append(sim.poses()[0])
        velocities.append(sim.body_velocities()[0])
        rims.append(sim.wheel_rim_speeds()[0])
    return Manoeuvre(np.array(poses), np.array(velocities), np.array(rims))


def fit_circle_radius(xy: np.ndarray) -> float:
    """Radius of the least-squares (Kasa) circle through points (k, 2)."""
    a = np.c_[2 * xy, np.ones(len(xy))]
    cx, cy, c = np.linalg.lstsq(a, (xy**2).sum(axis=1), rcond=None)[0]
    return float(np.sqrt(c + cx**2 + cy**2))
