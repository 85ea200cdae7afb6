"""The vehicle dynamics interface: one drive model behind every backend, and the twin's physics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from siege_mj.config import PHYSICS_BOUNDS, ParamsFile, PhysicsParams, VehicleSpec
from siege_mj.sim.backends import KinematicBackend, MujocoBackend
from siege_mj.sim.dynamics import DifferentialDrive, vehicle_dynamics
from siege_mj.sim.scene import vehicle_names
from siege_mj.sim.vector_kinematic import VectorKinematicBackend
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack
from siege_mj.sim2real.predict import prediction_benchmark
from siege_mj.sim2real.replay import replay_log

GRITSBOT_LIKE = VehicleSpec(
    wheel_radius_m=0.016,
    track_m=0.105,
    min_speed_mps=-0.2,
    max_speed_mps=0.2,
    max_yaw_rate_radps=3.6364,
)


def drive_straight(backend, seconds: float, speed: float = 0.3, dt: float = 0.1) -> np.ndarray:
    backend.reset(np.zeros((1, 3)))
    for _ in range(round(seconds / dt)):
        backend.step(np.array([[speed, 0.0]]), dt)
    return backend.poses()[0]


def test_one_dynamics_object_per_spec_and_every_backend_uses_it() -> None:
    assert vehicle_dynamics(GRITSBOT_LIKE) is vehicle_dynamics(GRITSBOT_LIKE)
    assert isinstance(vehicle_dynamics(), DifferentialDrive)
    for backend in (
        KinematicBackend(["pursuer0"], GRITSBOT_LIKE),
        VectorKinematicBackend(["pursuer0"], 2, GRITSBOT_LIKE),
        MujocoBackend(["pursuer0"], vehicle_spec=GRITSBOT_LIKE),
    ):
        assert backend.dynamics is vehicle_dynamics(GRITSBOT_LIKE)


def test_the_action_map_round_trips_an_envelope_with_reverse() -> None:
    dynamics = vehicle_dynamics(GRITSBOT_LIKE)
    commands = np.array([[-0.2, 3.0], [0.0, 0.0], [0.2, -3.6364], [0.05, 1.0]])
    action = dynamics.commands_to_action(commands)
    np.testing.assert_allclose(action[::2], [-1.0, 0.0, 1.0, 0.25], atol=1e-7)
    np.testing.assert_allclose(dynamics.actions_to_commands(action), commands, atol=1e-6)
    # the wheel map and its inverse
    wheels = dynamics.wheel_speeds(commands)
    np.testing.assert_allclose(dynamics.body_speeds(wheels), commands, atol=1e-12)
    np.testing.assert_allclose(wheels[3], [(0.05 - 1.0 * 0.0525) / 0.016, (0.05 + 0.0525) / 0.016])


def test_the_calibratable_list_names_physics_fields_inside_their_bounds() -> None:
    fields = {f.name for f in dataclasses.fields(PhysicsParams)}
    for parameter in DifferentialDrive.calibratable:
        assert parameter.name in fields
        bound = PHYSICS_BOUNDS[parameter.name]
        assert bound.low <= parameter.low < parameter.high <= bound.high
    twin = set(vehicle_dynamics().calibratable_in("twin"))
    assert twin == {"actuation_latency_s", "speed_scale", "yaw_rate_scale"}
    assert twin < set(vehicle_dynamics().calibratable_in("mujoco"))


def test_calibrate_fits_exactly_the_calibratable_parameters() -> None:
    from siege_mj.sim2real.calibrate import BOUNDS, CALIBRATABLE

    assert tuple(p.name for p in DifferentialDrive.calibratable) == CALIBRATABLE
    assert all(
        BOUNDS[p.name] == (p.low, p.high, p.log_space) for p in DifferentialDrive.calibratable
    )


@pytest.mark.parametrize("latency_s", [0.25, 0.13, 0.0])
def test_the_twin_holds_still_for_its_latency_then_follows_the_command(latency_s: float) -> None:
    physics = PhysicsParams(actuation_latency_s=latency_s, speed_scale=0.9)
    x, y, yaw = drive_straight(KinematicBackend(["pursuer0"], physics=physics), 1.0)
    assert x == pytest.approx(0.3 * 0.9 * (1.0 - latency_s), abs=1e-12)
    assert (y, yaw) == (0.0, 0.0)


def test_the_twin_at_nominal_physics_is_eq_1_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    vehicles = vehicle_names(3)
    plain = KinematicBackend(vehicles)
    explicit = KinematicBackend(vehicles, physics=PhysicsParams())
    start = rng.uniform(-1, 1, (len(vehicles), 3))
    plain.reset(start)
    explicit.reset(start)
    for _ in range(50):
        commands = rng.uniform(-1, 1, (len(vehicles), 2))
        plain.step(commands, 0.1)
        explicit.step(commands, 0.1)
    assert plain.poses().tobytes() == explicit.poses().tobytes()


def test_each_world_of_the_delayed_twin_is_the_single_twin_bit_for_bit() -> None:
    """Latency and scales, with worlds reset at different times and some steps of a subset."""
    physics = PhysicsParams(actuation_latency_s=0.17, speed_scale=1.1, yaw_rate_scale=0.8)
    vehicles = vehicle_names(1)  # a pursuer and the evader
    n_worlds = 5
    rng = np.random.default_rng(7)
    batch = VectorKinematicBackend(vehicles, n_worlds, physics=physics)
    singles = [KinematicBackend(vehicles, physics=physics) for _ in range(n_worlds)]
    starts = rng.uniform(-1, 1, (n_worlds, 2, 3))
    batch.reset(np.arange(n_worlds), starts)
    for world, single in enumerate(singles):
        single.reset(starts[world])
    for step in range(60):
        commands = rng.uniform(-0.5, 0.8, (n_worlds, 2, 2))
        if step % 7 == 3:  # some worlds start a new episode mid-way
            again = np.array([step % n_worlds])
            fresh = rng.uniform(-1, 1, (1, 2, 3))
            batch.reset(again, fresh)
            singles[int(again[0])].reset(fresh[0])
        moving = np.arange(n_worlds) if step % 5 else np.array([0, 2])
        batch.step(commands, 0.1, worlds=None if step % 5 else moving)
        for world in moving:
            singles[world].step(commands[world], 0.1)
    poses, velocities = batch.poses(), batch.body_velocities()
    for world, single in enumerate(singles):
        assert poses[world].tobytes() == single.poses().tobytes()
        assert velocities[world].tobytes() == single.body_velocities().tobytes()


def test_the_task_twin_and_the_fitted_twin_of_sim2real_are_one_model() -> None:
    """A log the twin writes under latency and scales is predicted exactly by predict's
    ``kinematic_fitted`` with the same physics: calibration fits the twin the tasks run."""
    rate_hz = 20
    t = np.arange(8 * rate_hz) / rate_hz
    rng = np.random.default_rng(0)
    blocks = np.column_stack([rng.uniform(0.1, 0.4, 9), rng.uniform(-0.8, 0.8, 9)])
    pose = np.full((len(t), 3), np.nan)
    pose[0] = 0.0
    commands = blocks[(t // 1.0).astype(int)]
    log = TrajectoryLog.from_tracks([VehicleTrack("pursuer0", t, pose, commands)])
    truth = PhysicsParams(actuation_latency_s=0.13, speed_scale=0.85, yaw_rate_scale=1.2)
    written = replay_log(log, "kinematic", truth)
    result = prediction_benchmark(
        written,
        ParamsFile(PhysicsParams(), None),
        ParamsFile(truth, None),
        (1, 2),
        models=("kinematic_nominal", "kinematic_fitted"),
    )
    for horizon in ("1", "2"):
        assert result.errors["kinematic_fitted"][horizon].position_rmse_m < 1e-9
        assert result.errors["kinematic_nominal"][horizon].position_rmse_m > 1e-3
