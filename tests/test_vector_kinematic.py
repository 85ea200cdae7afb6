"""The vectorized kinematic twin: world w is bit for bit a KinematicBackend given the same input."""

from __future__ import annotations

import numpy as np
import pytest

from siege_mj.config import VehicleSpec
from siege_mj.geometry import wrap_angle
from siege_mj.sim.backends import KinematicBackend
from siege_mj.sim.dynamics import arc_step
from siege_mj.sim.scene import vehicle_names
from siege_mj.sim.vector_kinematic import VectorKinematicBackend

VEHICLES = vehicle_names(3)
M = len(VEHICLES)


def random_commands(rng: np.random.Generator, n_worlds: int) -> np.ndarray:
    """Commands beyond the envelope on both sides, many exact ω = 0 and tiny-ω straight lines."""
    commands = np.stack(
        [rng.uniform(-0.2, 0.7, (n_worlds, M)), rng.uniform(-1.5, 1.5, (n_worlds, M))], axis=-1
    )
    commands[rng.random((n_worlds, M)) < 0.3, 1] = 0.0
    commands[rng.random((n_worlds, M)) < 0.05, 1] = 1e-10
    return commands


def random_poses(rng: np.random.Generator, k: int) -> np.ndarray:
    return rng.uniform(-2.0, 2.0, (k, M, 3)) * [1.0, 1.0, 4.0]  # yaws beyond ±π get wrapped


def bits(a: np.ndarray | float) -> bytes:
    """Exact bytes: equality here also tells +0.0 from -0.0."""
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


@pytest.mark.parametrize("n_worlds", [1, 7, 1024])
def test_each_world_is_bit_identical_to_a_single_backend(n_worlds: int) -> None:
    rng = np.random.default_rng(n_worlds)
    vector = VectorKinematicBackend(VEHICLES, n_worlds)
    singles = [KinematicBackend(VEHICLES) for _ in range(n_worlds)]
    start = random_poses(rng, n_worlds)
    vector.reset(np.arange(n_worlds), start)
    for single, poses in zip(singles, start, strict=True):
        single.reset(poses)
    for step in range(100):
        if step % 10 == 5:  # a different subset of worlds restarts each time
            worlds = np.flatnonzero(rng.random(n_worlds) < 0.3)
            poses = random_poses(rng, worlds.size)
            vector.reset(worlds, poses)
            for world, pose in zip(worlds, poses, strict=True):
                singles[world].reset(pose)
        commands = random_commands(rng, n_worlds)
        duration_s = (0.1, 0.05, 1 / 30)[step % 3]
        vector.step(commands, duration_s)
        for world, single in enumerate(singles):
            single.step(commands[world], duration_s)
        poses, velocities = vector.poses_and_velocities()
        rims, times = vector.wheel_rim_speeds(), vector.time_s
        for world, single in enumerate(singles):
            p, v = single.poses_and_velocities()
            assert bits(poses[world]) == bits(p), (step, world)
            assert bits(velocities[world]) == bits(v), (step, world)
            assert bits(rims[world]) == bits(single.wheel_rim_speeds()), (step, world)
            assert bits(times[world]) == bits(single.time_s), (step, world)


def test_arc_step_is_layout_independent() -> None:
    """The same pose and command give the same bits alone, in a batch, and at any batch position."""
    rng = np.random.default_rng(3)
    poses = random_poses(rng, 4096).reshape(-1, 3)
    commands = np.clip(random_commands(rng, 4096).reshape(-1, 2), [0.0, -1.0], [0.5, 1.0])
    batch = arc_step(poses, commands, 0.1)
    pieces = np.concatenate(
        [arc_step(poses[i : i + 5], commands[i : i + 5], 0.1) for i in range(0, len(poses), 5)]
    )
    assert bits(batch) == bits(pieces)
    for i in rng.choice(len(poses), 50, replace=False):
        assert bits(batch[i]) == bits(arc_step(poses[i : i + 1], commands[i : i + 1], 0.1))


def test_straight_line_and_arc() -> None:
    vector = VectorKinematicBackend(["pursuer0"], 2)
    vector.reset([0, 1], np.array([[[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]]]))
    vector.step(np.array([[[0.5, 0.0]], [[0.5, 1.0]]]), 1.0)
    poses = vector.poses()
    np.testing.assert_allclose(poses[0, 0], [0.5, 0.0, 0.0])
    # Radius v/ω = 0.5 m, turned 1 rad: x = r·sin 1, y = r·(1 − cos 1).
    np.testing.assert_allclose(poses[1, 0], [0.5 * np.sin(1.0), 0.5 * (1 - np.cos(1.0)), 1.0])


def test_reset_touches_only_the_given_worlds() -> None:
    rng = np.random.default_rng(0)
    vector = VectorKinematicBackend(VEHICLES, 5)
    vector.reset(np.arange(5), random_poses(rng, 5))
    vector.step(random_commands(rng, 5), 0.1)
    before_poses, before_velocities = vector.poses_and_velocities()
    new = random_poses(rng, 2)
    vector.reset([3, 1], new)
    poses, velocities = vector.poses_and_velocities()
    for world in (0, 2, 4):
        assert bits(poses[world]) == bits(before_poses[world])
        assert bits(velocities[world]) == bits(before_velocities[world])
    np.testing.assert_allclose(poses[[3, 1], :, :2], new[..., :2])
    assert np.all(poses[..., 2] >= -np.pi) and np.all(poses[..., 2] < np.pi)
    assert not velocities[[1, 3]].any()
    np.testing.assert_array_equal(vector.time_s, [0.1, 0.0, 0.1, 0.0, 0.1])
    vector.reset([], np.zeros((0, M, 3)))  # nothing to reset is not an error
    np.testing.assert_array_equal(vector.time_s, [0.1, 0.0, 0.1, 0.0, 0.1])


def test_commands_are_saturated_to_the_vehicle_spec() -> None:
    spec = VehicleSpec(max_speed_mps=0.3, max_yaw_rate_radps=0.5)
    vector = VectorKinematicBackend(["pursuer0"], 1, spec)
    vector.reset([0], np.zeros((1, 1, 3)))
    vector.step(np.array([[[2.0, -3.0]]]), 0.1)
    np.testing.assert_array_equal(vector.body_velocities(), [[[0.3, -0.5]]])


def test_bad_input_is_an_error() -> None:
    vector = VectorKinematicBackend(VEHICLES, 3)
    with pytest.raises(ValueError, match="shape"):
        vector.step(np.zeros((2, M, 2)), 0.1)
    commands = np.zeros((3, M, 2))
    commands[2, 1, 1] = np.nan
    with pytest.raises(ValueError, match="world 2 vehicle 1"):
        vector.step(commands, 0.1)
    with pytest.raises(ValueError, match="duration"):
        vector.step(np.zeros((3, M, 2)), -0.1)
    with pytest.raises(ValueError, match="not a mask"):
        vector.reset(np.array([True, False, True]), np.zeros((2, M, 3)))
    with pytest.raises(ValueError, match="unique"):
        vector.reset([1, 1], np.zeros((2, M, 3)))
    with pytest.raises(ValueError, match=r"\[0, 3\)"):
        vector.reset([3], np.zeros((1, M, 3)))
    with pytest.raises(ValueError, match="poses"):
        vector.reset([0], np.zeros((2, M, 3)))
    with pytest.raises(ValueError, match="n_worlds"):
        VectorKinematicBackend(VEHICLES, 0)
    with pytest.raises(ValueError, match="unknown vehicle"):
        VectorKinematicBackend(["car"], 2)


def test_wrap_angle_in_place_matches_the_allocating_path() -> None:
    """The in-place path skips the remainder inside [0, 2π); the bits must not change."""
    rng = np.random.default_rng(0)
    edges = [0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, 3 * np.pi, 1e-300, -5e-324, 1e17]
    edges += [np.nextafter(np.pi, 0.0), np.nextafter(-np.pi, 0.0), np.nextafter(-np.pi, -4.0)]
    angles = np.concatenate([edges, rng.uniform(-4.0, 4.0, 100_000), rng.uniform(-1e3, 1e3, 1000)])
    expected = wrap_angle(angles)
    assert bits(wrap_angle(angles, out=np.empty_like(angles))) == bits(expected)
