"""Domain randomization: its own seeded generator, per-vehicle physics, pose noise on observations only."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from siege_mj.config import PhysicsParams, RandomizationConfig, TaskConfig
from siege_mj.sim.randomization import episode_rng, sample_physics
from siege_mj.sim.scene import apply_vehicle_physics, build_model, vehicle_names
from siege_mj.task import capture
from siege_mj.task.task import SiegeTask

RANDOMIZED = TaskConfig(randomization=RandomizationConfig(enabled=True))


def test_model_path_equals_spec_path():
    params = PhysicsParams(
        wheel_friction=0.4, actuator_kv=0.2, wheel_torque_limit_nm=0.05, vehicle_mass_kg=0.8
    )
    vehicles = vehicle_names(3)
    built = build_model(vehicles, params)
    patched = build_model(vehicles)
    apply_vehicle_physics(patched, vehicles, [params] * len(vehicles))
    for field in (
        "geom_friction",
        "actuator_gainprm",
        "actuator_biasprm",
        "actuator_forcerange",
        "body_mass",
        "body_subtreemass",
    ):
        np.testing.assert_allclose(getattr(patched, field), getattr(built, field), err_msg=field)
    np.testing.assert_allclose(patched.body_inertia, built.body_inertia, rtol=1e-12)


def test_draws_are_seeded_per_vehicle_and_within_ranges():
    config = RandomizationConfig(enabled=True)
    first = sample_physics(config, PhysicsParams(), 4, episode_rng(5))
    again = sample_physics(config, PhysicsParams(), 4, episode_rng(5))
    other = sample_physics(config, PhysicsParams(), 4, episode_rng(6))
    assert first == again and first != other
    frictions = [p.wheel_friction for p in first[0]]
    assert len(set(frictions)) == 4  # each vehicle its own draw
    for params in first[0]:
        assert config.wheel_friction[0] <= params.wheel_friction <= config.wheel_friction[1]
        assert config.vehicle_mass_kg[0] <= params.vehicle_mass_kg <= config.vehicle_mass_kg[1]
    assert config.actuation_latency_s[0] <= first[1] <= config.actuation_latency_s[1]


def test_randomization_does_not_change_the_scenario_of_a_seed():
    plain, randomized = SiegeTask(TaskConfig(), "kinematic"), SiegeTask(RANDOMIZED, "kinematic")
    assert plain.reset(11)[1]["scenario"] == randomized.reset(11)[1]["scenario"]


def test_reset_applies_the_draw_to_the_live_model():
    task = SiegeTask(RANDOMIZED, "mujoco")
    info = task.reset(3)[1]
    drawn = info["randomized_physics"]["vehicles"]["pursuer1"]
    model = task.backend.model
    assert model.geom("pursuer1/left_wheel_contact").friction[0] == pytest.approx(
        drawn["wheel_friction"]
    )
    assert model.actuator("pursuer1/right_motor").forcerange[1] == pytest.approx(
        drawn["wheel_torque_limit_nm"]
    )
    assert model.body_subtreemass[model.body("pursuer1/base").id] == pytest.approx(
        drawn["vehicle_mass_kg"]
    )
    latency = info["randomized_physics"]["actuation_latency_s"]
    assert task.backend.latency_steps == round(latency / task.backend.substep_s)
    assert task.reset(4)[1]["randomized_physics"] != info["randomized_physics"]


def test_pose_noise_reaches_observations_but_not_the_capture_test():
    task = SiegeTask(RANDOMIZED, "kinematic")
    task.reset(0)
    result = task.step(np.zeros((3, 2)))
    true, measured = task._state, task.state()
    error = np.linalg.norm(measured.pursuer_poses[:, :2] - true.pursuer_poses[:, :2], axis=1)
    assert np.all(error > 0) and np.all(error < 0.05)
    true_distances = capture.pursuer_target_distances(
        true.target_pose[:2], true.pursuer_poses[:, :2]
    )
    np.testing.assert_allclose(result.info["distances_m"], true_distances)
    assert not np.allclose(
        result.observation[:3], true_distances, atol=1e-4
    )  # the policy sees noise


def test_disabled_randomization_keeps_the_nominal_physics_and_exact_state():
    task = SiegeTask(dataclasses.replace(RANDOMIZED, randomization=RandomizationConfig()), "mujoco")
    info = task.reset(3)[1]
    assert "randomized_physics" not in info and task.state() is task._state
    assert (
        task.backend.model.geom("pursuer0/left_wheel_contact").friction[0]
        == PhysicsParams().wheel_friction
    )
