"""Tests for siege_mj.control.traditional: the Traditional encirclement baseline."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from siege_mj.config import TaskConfig, VehicleSpec
from siege_mj.control.traditional import (
    TraditionalController,
    TraditionalGains,
    default_capture_radius,
)
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.task import capture
from siege_mj.task.task import SiegeState, SiegeTask

SPEC = VehicleSpec()

# Measured with the default gains (tune_traditional.py --backend kinematic --episodes 20):
# 14/20 captured (the 6 others collide). The floor leaves a margin for changes elsewhere; the
# ceiling keeps the baseline a baseline (the paper's Traditional row is 66%).
BATCH_SEEDS = range(20)
BATCH_FLOOR = 0.5
BATCH_CEILING = 0.9


def run_episode(task: SiegeTask, ctrl: TraditionalController, seed: int, check=None) -> dict:
    task.reset(seed)
    ctrl.reset()
    while True:
        state = task.state()
        commands = ctrl.commands(state)
        if check is not None:
            check(state, commands)
        result = task.step(commands)
        if result.terminated or result.truncated:
            return result.info["episode"]


def state_of(
    target_pose, pursuer_poses, target_velocity=(0.0, 0.0), pursuer_velocities=None
) -> SiegeState:
    pursuer_poses = np.asarray(pursuer_poses, dtype=float)
    if pursuer_velocities is None:
        pursuer_velocities = np.zeros((len(pursuer_poses), 2))
    return SiegeState(
        time_s=0.0,
        target_pose=np.asarray(target_pose, dtype=float),
        pursuer_poses=pursuer_poses,
        target_velocity=np.asarray(target_velocity, dtype=float),
        pursuer_velocities=np.asarray(pursuer_velocities, dtype=float),
        endpoint=np.array([3.0, 0.0]),
    )


def assert_in_envelope(commands: np.ndarray, n: int) -> None:
    assert commands.shape == (n, 2)
    assert np.all(np.isfinite(commands))
    assert np.all(commands[:, 0] >= SPEC.min_speed_mps)
    assert np.all(commands[:, 0] <= SPEC.max_speed_mps)
    assert np.all(np.abs(commands[:, 1]) <= SPEC.max_yaw_rate_radps)


def test_commands_stay_in_the_task_vehicles_envelope() -> None:
    slow = VehicleSpec(max_speed_mps=0.3, max_yaw_rate_radps=0.6)
    config = TaskConfig(scenarios="random", vehicle=slow)
    task = SiegeTask(config, "kinematic")
    ctrl = TraditionalController(config)
    task.reset(0)
    ctrl.reset()
    steps = []
    for _ in range(30):
        steps.append(ctrl.commands(task.state()))
        task.step(steps[-1])
    commands = np.concatenate(steps)
    assert commands[:, 0].max() == pytest.approx(0.3)
    assert np.abs(commands[:, 1]).max() <= 0.6


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_paper_scenario_is_captured(backend: str) -> None:
    config = TaskConfig(scenarios="paper")
    episode = run_episode(SiegeTask(config, backend), TraditionalController(config), seed=0)
    assert episode["outcome"] == "captured", episode
    assert episode["capture_time_s"] < 10.0
    assert episode["formation_time_s"] is not None


def test_paper_scenario_with_four_pursuers_is_captured() -> None:
    config = TaskConfig(scenarios="paper", n_pursuers=4)
    episode = run_episode(SiegeTask(config, "kinematic"), TraditionalController(config), seed=0)
    assert episode["outcome"] == "captured", episode


def test_commands_stay_in_the_envelope_along_episodes() -> None:
    config = TaskConfig(scenarios="random")
    task = SiegeTask(config, "kinematic")
    ctrl = TraditionalController(config)
    checked = []

    def check(state: SiegeState, commands: np.ndarray) -> None:
        assert_in_envelope(commands, config.n_pursuers)
        checked.append(commands)

    for seed in range(3):
        run_episode(task, ctrl, seed, check)
    all_commands = np.concatenate(checked)
    # The law uses the whole envelope: full speed, standstill and both yaw-rate limits occur.
    assert all_commands[:, 0].max() == pytest.approx(SPEC.max_speed_mps)
    assert all_commands[:, 0].min() == 0.0
    assert all_commands[:, 1].max() == pytest.approx(SPEC.max_yaw_rate_radps)
    assert all_commands[:, 1].min() == pytest.approx(-SPEC.max_yaw_rate_radps)


@pytest.mark.parametrize("n", [3, 4, 6])
def test_commands_stay_in_the_envelope_on_arbitrary_states(n: int) -> None:
    rng = np.random.default_rng(n)
    ctrl = TraditionalController(TaskConfig(n_pursuers=n))
    for _ in range(200):
        pursuers = np.c_[rng.uniform(-2, 2, (n, 2)), rng.uniform(-10, 10, n)]
        state = state_of(
            [*rng.uniform(-2, 2, 2), rng.uniform(-10, 10)],
            pursuers,
            target_velocity=[rng.uniform(-0.1, 0.4), rng.uniform(-1.5, 1.5)],
            pursuer_velocities=np.c_[rng.uniform(-0.1, 0.6, n), rng.uniform(-1.5, 1.5, n)],
        )
        assert_in_envelope(ctrl.commands(state), n)
    # Degenerate: a pursuer exactly on the target, two pursuers on top of each other.
    state = state_of([0.0, 0.0, 0.0], [[0.0, 0.0, 0.0]] + [[0.5, 0.5, 1.0]] * (n - 1))
    assert_in_envelope(ctrl.commands(state), n)


def test_act_round_trips_through_the_env_action_mapping() -> None:
    config = TaskConfig(scenarios="paper")
    task = SiegeTask(config, "kinematic")
    task.reset(0)
    ctrl = TraditionalController(config)
    for _ in range(30):
        state = task.state()
        ctrl.reset()
        commands = ctrl.commands(state)
        ctrl.reset()
        action = ctrl.act(state)
        assert action.dtype == np.float32
        assert action.shape == (2 * config.n_pursuers,)
        assert np.all(np.abs(action) <= 1.0)
        np.testing.assert_allclose(
            vehicle_dynamics().actions_to_commands(action), commands, atol=1e-6
        )
        task.step(commands)


def test_random_batch_success_rate() -> None:
    config = TaskConfig(scenarios="random")
    task = SiegeTask(config, "kinematic")
    ctrl = TraditionalController(config)
    episodes = [run_episode(task, ctrl, seed) for seed in BATCH_SEEDS]
    rate = np.mean([e["success"] for e in episodes])
    outcomes = [e["outcome"] for e in episodes]
    assert BATCH_FLOOR <= rate <= BATCH_CEILING, outcomes


def test_gradual_shrink_avoids_the_closing_collisions() -> None:
    """The documented stronger variant: a gradually shrinking circle captures almost every start."""
    config = TaskConfig(scenarios="random")
    task = SiegeTask(config, "kinematic")
    default = TraditionalController(config)
    gradual = TraditionalController(config, shrink_speed_mps=0.1)
    base = sum(run_episode(task, default, seed)["success"] for seed in BATCH_SEEDS)
    better = sum(run_episode(task, gradual, seed)["success"] for seed in BATCH_SEEDS)
    assert better >= 18 > base


def test_slots_keep_bearing_order_and_sit_on_an_ideal_formation() -> None:
    config = TaskConfig(n_pursuers=5)
    ctrl = TraditionalController(config)
    target = np.array([0.3, -0.2])
    ideal = capture.ideal_capture_positions(target, 0.5, 5, 0.7)
    shuffled = ideal[[3, 0, 4, 1, 2]]
    slots = ctrl.slot_bearings(target, shuffled)
    # Pursuers already on an ideal formation keep their own bearings (zero travel).
    np.testing.assert_allclose(np.cos(slots - capture.bearings(target, shuffled)), 1.0, atol=1e-12)

    # Perturbed bearings: the slots are evenly spaced, in the pursuers' bearing order.
    rng = np.random.default_rng(1)
    bearings = 0.7 + 2 * np.pi * np.arange(5) / 5 + rng.uniform(-0.4, 0.4, 5)
    pursuers = target + 0.6 * np.c_[np.cos(bearings), np.sin(bearings)]
    slots = ctrl.slot_bearings(target, pursuers[[3, 0, 4, 1, 2]])
    order = capture.bearing_order(target, pursuers[[3, 0, 4, 1, 2]])
    gaps = np.diff(np.unwrap(slots[order]))
    np.testing.assert_allclose(gaps, 2 * np.pi / 5, atol=1e-9)

    # The rotation is the circular mean of the offsets: it beats rotating it by ±2°.
    def travel(s):
        return np.sum(1 - np.cos(s - capture.bearings(target, pursuers[[3, 0, 4, 1, 2]])))

    for delta in (math.radians(2), -math.radians(2)):
        assert travel(slots) < travel(slots + delta)


def test_drive_law_turns_in_place_when_the_goal_is_behind() -> None:
    # Target standing at the origin; one pursuer east of it, facing east (away from its slot path
    # and away from the target): it has to come back, so it turns in place, never reverses.
    ctrl = TraditionalController(TaskConfig(), standoff_radius_m=None, lead_time_s=0.0)
    pursuers = [[1.0, 0.0, 0.0], [-0.13, 0.23, 0.0], [-0.13, -0.23, 0.0]]
    commands = ctrl.commands(state_of([0.0, 0.0, 0.0], pursuers))
    assert commands[0, 0] == 0.0
    assert abs(commands[0, 1]) == pytest.approx(SPEC.max_yaw_rate_radps)


def test_in_the_band_pursuers_match_the_target_velocity() -> None:
    # A perfect capture formation moving with the target at 0.3 m/s: everybody drives at 0.3 m/s
    # straight ahead (no correction is needed).
    config = TaskConfig()
    ctrl = TraditionalController(config, standoff_radius_m=None)
    radius = default_capture_radius(config)
    xy = capture.ideal_capture_positions(np.zeros(2), radius, 3, 0.3)
    pursuers = np.c_[xy, np.zeros(3)]
    state = state_of([0.0, 0.0, 0.0], pursuers, [0.3, 0.0], np.tile([0.3, 0.0], (3, 1)))
    np.testing.assert_allclose(ctrl.commands(state), np.tile([0.3, 0.0], (3, 1)), atol=1e-9)


def test_gains() -> None:
    gains = TraditionalGains()
    assert dataclasses.is_dataclass(gains)
    with pytest.raises(dataclasses.FrozenInstanceError):
        gains.heading_gain = 1.0  # type: ignore[misc]
    ctrl = TraditionalController(TaskConfig(), heading_gain=2.0)
    assert ctrl.gains.heading_gain == 2.0
    assert ctrl.gains.radial_gain == gains.radial_gain
    ctrl = TraditionalController(
        TaskConfig(), gains=TraditionalGains(path="straight"), lead_time_s=0.0
    )
    assert (ctrl.gains.path, ctrl.gains.lead_time_s) == ("straight", 0.0)
    with pytest.raises(TypeError, match="headinggain"):
        TraditionalController(TaskConfig(), headinggain=2.0)
    with pytest.raises(ValueError, match="heading_gain"):
        TraditionalGains(heading_gain=0.0)
    with pytest.raises(ValueError, match="lead_time_s"):
        TraditionalGains(lead_time_s=float("nan"))
    with pytest.raises(ValueError, match="path"):
        TraditionalGains(path="zigzag")
    with pytest.raises(ValueError, match="regroup"):
        TraditionalGains(shrink_angle_deg=50.0, regroup_angle_deg=40.0)


def test_default_capture_radius_keeps_neighbours_clear() -> None:
    for n in range(3, 8):
        config = TaskConfig(n_pursuers=n)
        r = default_capture_radius(config)
        assert config.capture.d_min_m < r < config.capture.d_max_m
        assert 2 * r * math.sin(math.pi / n) > config.collision_distance_m
    assert default_capture_radius(TaskConfig()) == pytest.approx(0.266)
