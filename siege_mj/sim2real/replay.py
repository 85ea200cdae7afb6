"""Open-loop replay of logged commands, and the kinematic-vs-physics gap.

A command file is a trajectory log (``siege_mj.sim2real.logio``): each vehicle's first row is its start pose,
and its command ``(cmd_v, cmd_w)`` is held from that row's time until its next row. Later poses in a
command file are ignored. The simulated log has a row at each command time of each vehicle.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.geometry import wrap_angle
from siege_mj.sim.backends import Backend, make_backend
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
    tracks = [commands.track(name) for name in names]
    if backend == "mujoco":
        check_start_apart(names, [track.pose[0] for track in tracks], vehicle or VehicleSpec())
    sim = make_backend(backend, names, physics, vehicle)
    sim.reset(np.array([track.pose[0] for track in tracks]))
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
                active[i] = track.cmd[row[name]]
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
