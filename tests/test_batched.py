"""BatchedMujocoBackend: each world bit-identical to its own MujocoBackend; divergence per world."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from siege_mj.config import PhysicsParams
from siege_mj.sim.backends import MujocoBackend
from siege_mj.sim.batched import BatchedMujocoBackend
from siege_mj.sim.scene import vehicle_names

VEHICLES = vehicle_names(3)
W = 4
DT = 0.1
NOMINAL = PhysicsParams()
# Per-world physics draws and latencies: world 0 nominal, the others differ in friction, torque
# limit, mass and latency (1 and 3 physics steps).
WORLD_PHYSICS = {
    1: (
        [
            dataclasses.replace(NOMINAL, wheel_friction=0.6, vehicle_mass_kg=0.7),
            dataclasses.replace(NOMINAL, wheel_torque_limit_nm=0.05),
            NOMINAL,
            dataclasses.replace(NOMINAL, wheel_friction=1.4, actuator_kv=0.2),
        ],
        0.005,
    ),
    2: ([dataclasses.replace(NOMINAL, vehicle_mass_kg=0.35)] * 4, 0.0),
    3: ([dataclasses.replace(NOMINAL, wheel_torque_limit_nm=0.2)] * 4, 0.015),
}


def _unchecked(params: PhysicsParams, **values: float) -> PhysicsParams:
    """``params`` with ``values`` written past the range check (config.PHYSICS_BOUNDS refuses them)."""
    params = dataclasses.replace(params)
    for name, value in values.items():
        object.__setattr__(params, name, value)
    return params


# Huge gain and torque make the implicit servo blow up (MuJoCo's mjWARN_BADQACC); validation
# refuses them, so they are written past it to get a world that diverges.
BLOW_UP = [_unchecked(NOMINAL, actuator_kv=1e12, wheel_torque_limit_nm=1e12)] * 4


def random_poses(rng: np.random.Generator) -> np.ndarray:
    """Four vehicles on a jittered grid, so they start apart."""
    grid = np.array([[0.0, 0.0], [0.8, 0.0], [0.0, 0.8], [0.8, 0.8]])
    xy = grid + rng.uniform(-0.1, 0.1, grid.shape)
    return np.column_stack([xy, rng.uniform(-np.pi, np.pi, len(grid))])


def random_commands(rng: np.random.Generator) -> np.ndarray:
    """(W, m, 2) commands, some beyond the envelope so that the clipping is exercised too."""
    return np.stack(
        [rng.uniform(-0.2, 0.7, (W, len(VEHICLES))), rng.uniform(-3.0, 3.0, (W, len(VEHICLES)))],
        axis=-1,
    )


def assert_world_equals(batched: BatchedMujocoBackend, world: int, single: MujocoBackend) -> None:
    """Bit-identical state, read-outs and clock (assert_array_equal on floats is exact)."""
    np.testing.assert_array_equal(batched.batch.bind("qpos")[world], single.data.qpos)
    np.testing.assert_array_equal(batched.batch.bind("qvel")[world], single.data.qvel)
    poses, velocities = batched.poses_and_velocities()
    single_poses, single_velocities = single.poses_and_velocities()
    np.testing.assert_array_equal(poses[world], single_poses)
    np.testing.assert_array_equal(velocities[world], single_velocities)
    np.testing.assert_array_equal(batched.wheel_rim_speeds()[world], single.wheel_rim_speeds())
    assert batched.time_s[world] == single.time_s


@pytest.mark.parametrize("nthread", [1, 2])
def test_each_world_bit_identical_to_its_single_backend(nthread):
    rng = np.random.default_rng(7)
    batched = BatchedMujocoBackend(VEHICLES, W, nthread=nthread)
    singles = [MujocoBackend(VEHICLES) for _ in range(W)]
    for world, (physics, latency) in WORLD_PHYSICS.items():
        batched.set_world_physics(world, physics, latency)
        singles[world].set_vehicle_physics(physics, latency)
    assert batched.latency_steps.tolist() == [0, 1, 0, 3]
    starts = np.stack([random_poses(rng) for _ in range(W)])
    batched.reset(np.arange(W), starts)
    for single, start in zip(singles, starts, strict=True):
        single.reset(start)
    for step in range(30):
        if step == 12:  # a subset reset mid-run, given out of order
            again = np.stack([random_poses(rng) for _ in range(2)])
            batched.reset([3, 1], again)
            singles[3].reset(again[0])
            singles[1].reset(again[1])
        commands = random_commands(rng)
        batched.step(commands, DT)
        for world, single in enumerate(singles):
            single.step(commands[world], DT)
    assert not batched.diverged.any()
    for world, single in enumerate(singles):
        assert_world_equals(batched, world, single)
    assert batched.time_s.tolist() == [single.time_s for single in singles]


def test_uneven_durations_keep_exact_clocks():
    """A 30 Hz log's durations: the substep rounding of each world follows its own clock."""
    rng = np.random.default_rng(3)
    batched = BatchedMujocoBackend(VEHICLES, 2, nthread=1)
    singles = [MujocoBackend(VEHICLES) for _ in range(2)]
    starts = np.stack([random_poses(rng) for _ in range(2)])
    batched.reset([0, 1], starts)
    for single, start in zip(singles, starts, strict=True):
        single.reset(start)
    for step in range(20):
        if step == 5:
            batched.reset([1], starts[1:])
            singles[1].reset(starts[1])
        commands = random_commands(rng)[:2]
        batched.step(commands, 1 / 30)
        for world, single in enumerate(singles):
            single.step(commands[world], 1 / 30)
    for world, single in enumerate(singles):
        assert_world_equals(batched, world, single)


def test_a_diverged_world_is_flagged_and_frozen_while_the_others_go_on():
    rng = np.random.default_rng(11)
    batched = BatchedMujocoBackend(VEHICLES, W, nthread=2)
    singles = [MujocoBackend(VEHICLES) for _ in range(W)]
    batched.set_world_physics(2, BLOW_UP, 0.0)
    starts = np.stack([random_poses(rng) for _ in range(W)])
    batched.reset(np.arange(W), starts)
    for world in (0, 1, 3):
        singles[world].reset(starts[world])
    frozen = None
    for step in range(10):
        commands = random_commands(rng)
        if step > 0:
            commands[2] = np.nan  # a diverged world's commands are ignored
        batched.step(commands, DT)
        if step == 0:
            frozen = batched.batch.bind("qpos")[2].copy()
        for world in (0, 1, 3):
            singles[world].step(commands[world], DT)
    assert batched.diverged.tolist() == [False, False, True, False]
    reasons = batched.divergence_reasons()
    assert list(reasons) == [2] and "mjWARN_BADQACC" in reasons[2]
    np.testing.assert_array_equal(batched.batch.bind("qpos")[2], frozen)
    for world in (0, 1, 3):
        assert_world_equals(batched, world, singles[world])
    # A reset with sane physics clears the flag, and the world runs like a single backend again.
    batched.set_world_physics(2, [NOMINAL] * 4, 0.0)
    singles[2].set_vehicle_physics(BLOW_UP, 0.0)
    singles[2].set_vehicle_physics([NOMINAL] * 4, 0.0)  # the same history of physics writes
    batched.reset([2], starts[2:3])
    singles[2].reset(starts[2])
    commands = random_commands(rng)
    batched.step(commands, DT)
    singles[2].step(commands[2], DT)
    assert not batched.diverged.any() and batched.divergence_reasons() == {}
    assert_world_equals(batched, 2, singles[2])


def test_a_nan_injected_into_a_worlds_state_flags_that_world_only():
    rng = np.random.default_rng(5)
    batched = BatchedMujocoBackend(VEHICLES, 3, nthread=2)
    singles = [MujocoBackend(VEHICLES) for _ in range(3)]
    starts = np.stack([random_poses(rng) for _ in range(3)])
    batched.reset(np.arange(3), starts)
    for single, start in zip(singles, starts, strict=True):
        single.reset(start)
    for step in range(5):
        if step == 2:
            batched.batch.bind("qvel")[1, 0] = np.nan  # the test hook: a corrupt state row
        commands = random_commands(rng)[:3]
        batched.step(commands, DT)
        for world in (0, 2):
            singles[world].step(commands[world], DT)
    assert batched.diverged.tolist() == [False, True, False]
    assert "mjWARN_BADQVEL" in batched.divergence_reasons()[1]
    assert "t = 0.300 s" in batched.divergence_reasons()[1]
    for world in (0, 2):
        assert_world_equals(batched, world, singles[world])


@pytest.mark.parametrize("nthread", [1, 2])
def test_nthread_is_the_batchs(nthread):
    assert BatchedMujocoBackend(VEHICLES, 3, nthread=nthread).batch.nthread == nthread


def test_bad_input_is_an_error():
    batched = BatchedMujocoBackend(VEHICLES, 2, nthread=1)
    poses = np.stack([random_poses(np.random.default_rng(0))] * 2)
    with pytest.raises(ValueError, match="unique"):
        batched.reset([1, 1], poses)
    with pytest.raises(ValueError, match="in \\[0, 2\\)"):
        batched.reset([0, 2], poses)
    with pytest.raises(ValueError, match="shape"):
        batched.step(np.zeros((2, 2)), DT)
    commands = np.zeros((2, len(VEHICLES), 2))
    commands[1, 0, 1] = np.inf
    with pytest.raises(ValueError, match="world 1, vehicle 0"):
        batched.step(commands, DT)
    with pytest.raises(ValueError, match="nthread"):
        BatchedMujocoBackend(VEHICLES, 2, nthread=0)
