"""The dm_env.Environment: dm_env conformance, specs, discounts, seeding, actions, live physics."""

from __future__ import annotations

import unittest

import dm_env
import numpy as np
import pytest
from dm_env import specs, test_utils

import siege_mj
from siege_mj.envs.dmenv import OBSERVATION_KEYS, SiegeDmEnv
from siege_mj.envs.gym_env import SiegeEnv
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.task.observation import observation_size, observe


def kinematic(**kwargs):
    return siege_mj.dm_env(backend="kinematic", **kwargs)


def flat(observation) -> np.ndarray:
    return np.concatenate([np.asarray(v).reshape(-1) for v in observation.values()])


class TestDmEnvConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own contract checks; short episodes so that LAST -> FIRST is exercised."""

    def make_object_under_test(self):
        return kinematic(seed=0, max_steps=6)

    def make_action_sequence(self):
        rng = np.random.default_rng(0)
        spec = self.environment.action_spec()
        for _ in range(20):
            yield rng.uniform(spec.minimum, spec.maximum, spec.shape).astype(spec.dtype)


class TestDmEnvConformanceTermination(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """The same checks when every episode ends by termination on its first step."""

    def make_object_under_test(self):
        return kinematic(seed=0, scenarios="paper", collision_distance_m=10.0)


def test_specs():
    env = kinematic(n_pursuers=4)
    assert isinstance(env, SiegeDmEnv) and isinstance(env, dm_env.Environment)
    obs_spec = env.observation_spec()
    assert tuple(obs_spec) == OBSERVATION_KEYS
    shapes = {k: s.shape for k, s in obs_spec.items()}
    assert shapes == {
        "distances": (4,),
        "pair_distances": (6,),
        "pair_angles": (6,),
        "speed_differences": (4,),
        "yaws": (5,),
        "target_bearing": (4, 2),
    }
    assert all(
        isinstance(s, specs.BoundedArray) and s.dtype == np.float32 for s in obs_spec.values()
    )
    assert all(s.name == k for k, s in obs_spec.items())
    action = env.action_spec()
    assert (
        isinstance(action, specs.BoundedArray)
        and action.shape == (8,)
        and action.dtype == np.float32
    )
    np.testing.assert_array_equal(action.minimum, -1.0)
    np.testing.assert_array_equal(action.maximum, 1.0)
    assert env.pair_indices == [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]


def test_observation_is_the_split_vector():
    env = kinematic(seed=4)
    gym_env = SiegeEnv(backend="kinematic", observation="paper_bearing")
    paper_env = SiegeEnv(backend="kinematic")
    step = env.reset()
    gym_obs, _ = gym_env.reset(seed=4)
    paper_obs, _ = paper_env.reset(seed=4)
    np.testing.assert_array_equal(flat(step.observation), gym_obs)
    np.testing.assert_array_equal(flat(step.observation)[: observation_size("paper", 3)], paper_obs)
    np.testing.assert_array_equal(
        step.observation["distances"], env.info["distances_m"].astype(np.float32)
    )
    s = env.task.state()
    expected = observe(
        "paper_bearing",
        s.target_pose,
        s.pursuer_poses,
        s.target_velocity[0],
        s.pursuer_velocities[:, 0],
    )
    np.testing.assert_array_equal(flat(step.observation), expected)


def test_discounts_mid_truncation_termination():
    env = kinematic(seed=0, scenarios="paper", max_steps=3)
    standstill = np.tile(np.array([-1.0, 0.0], np.float32), 3)
    first = env.reset()
    assert first.first() and first.reward is None and first.discount is None
    for _ in range(2):
        mid = env.step(standstill)
        assert mid.mid() and mid.discount == 1.0
    last = env.step(standstill)
    assert last.last() and last.discount == 1.0 and env.info["outcome"] == "timeout"
    assert env.step(standstill).first() and env.episode_seed == 1

    env = kinematic(seed=0, scenarios="paper", collision_distance_m=10.0)
    env.reset()
    last = env.step(standstill)
    assert last.last() and last.discount == 0.0 and env.info["outcome"] == "collision"
    weights, terms = env.info["reward_weights"], env.info["reward_terms"]
    assert terms["collision"] == 1.0
    assert last.reward == pytest.approx(sum(weights[k] * terms[k] for k in terms))


def test_reward_matches_the_gym_env():
    env = kinematic(seed=9, reward={"kind": "shaped"})
    gym_env = SiegeEnv(backend="kinematic", reward={"kind": "shaped"})
    env.reset()
    gym_env.reset(seed=9)
    rng = np.random.default_rng(1)
    for _ in range(30):
        action = rng.uniform(-1, 1, 6).astype(np.float32)
        step = env.step(action)
        _, reward, terminated, truncated, info = gym_env.step(action)
        assert step.reward == reward
        assert step.reward == pytest.approx(
            sum(info["individual_rewards"]) + info["cooperative_reward"]
        )
        assert step.last() == (terminated or truncated)
        if step.last():
            assert step.discount == (0.0 if terminated else 1.0)
            break


def test_seed_plays_seed_plus_episode_index():
    a, b = kinematic(seed=5), kinematic(seed=5)
    gym_env = SiegeEnv(backend="kinematic")
    rng = np.random.default_rng(2)
    for k in range(3):
        step_a, step_b = a.reset(), b.reset()
        assert a.episode_seed == 5 + k
        gym_obs, _ = gym_env.reset(seed=5 + k)
        np.testing.assert_array_equal(flat(step_a.observation)[:16], gym_obs)
        for _ in range(5):
            action = rng.uniform(-1, 1, 6).astype(np.float32)
            step_a, step_b = a.step(action), b.step(action)
            for key in OBSERVATION_KEYS:
                np.testing.assert_array_equal(step_a.observation[key], step_b.observation[key])
            assert step_a.reward == step_b.reward
    c = kinematic(seed=6)
    assert not np.array_equal(
        flat(c.reset().observation), flat(kinematic(seed=5).reset().observation)
    )
    assert kinematic().seed >= 0  # seed=None draws one
    with pytest.raises(TypeError):
        kinematic(seed=1.5)


def test_action_mapping():
    env = kinematic(seed=0)
    env.reset()
    action = np.array([-1.0, 0.0, 1.0, 1.0, 0.0, -0.5], np.float32)
    env.step(action)
    # The kinematic backend reports the held command as the body velocity.
    np.testing.assert_allclose(
        env.task.backend.body_velocities()[:3], [[0.0, 0.0], [0.5, 1.0], [0.25, -0.5]]
    )
    np.testing.assert_allclose(
        env.task.backend.body_velocities()[:3], vehicle_dynamics().actions_to_commands(action)
    )
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0, 0, 0, 0, 0]))


def test_mujoco_smoke_and_named_physics():
    env = siege_mj.dm_env(seed=0)
    with pytest.raises(AttributeError, match="kinematic"):
        _ = kinematic().physics
    step = env.reset()
    physics = env.physics
    assert physics.model.ptr is env.task.backend.model and physics.data.ptr is env.task.backend.data
    for _ in range(3):
        spec = env.observation_spec()
        for key, value in step.observation.items():
            spec[key].validate(value)
        root = physics.named.data.qpos["pursuer0/root"]
        assert root.shape == (7,)
        np.testing.assert_allclose(root[:2], env.task.state().pursuer_poses[0, :2])
        np.testing.assert_allclose(
            physics.named.data.qpos["target/root"][:2], env.task.state().target_pose[:2]
        )
        before = root[:2].copy()
        step = env.step(np.tile(np.array([1.0, 0.2], np.float32), 3))
        assert step.mid() and step.discount == 1.0
        # A live view: pursuer 0 drove forward and the view shows it.
        assert np.linalg.norm(physics.named.data.qpos["pursuer0/root"][:2] - before) > 0.01
