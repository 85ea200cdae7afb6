"""The PettingZoo ParallelEnv: API and seed conformance, ego observations, reward split, actions."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import siege_mj
from siege_mj.envs.gym_env import SiegeEnv
from siege_mj.envs.pettingzoo_env import SiegeParallelEnv
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.task.observation import observation_size, observe, target_bearing_in_pursuer_frame


def kinematic(**overrides):
    return siege_mj.parallel_env(backend="kinematic", **overrides)


def test_parallel_api_test_kinematic():
    env = kinematic()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker reports soft problems as warnings
        parallel_api_test(env, num_cycles=400)


def test_parallel_seed_test_kinematic():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_seed_test(lambda: kinematic(), num_cycles=50)


def test_parallel_api_and_seed_tests_mujoco():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(siege_mj.parallel_env(backend="mujoco"), num_cycles=60)
        parallel_seed_test(lambda: siege_mj.parallel_env(backend="mujoco"), num_cycles=20)


def test_agents_and_cached_spaces():
    env = kinematic(n_pursuers=4)
    assert isinstance(env, SiegeParallelEnv)
    assert env.possible_agents == ["pursuer0", "pursuer1", "pursuer2", "pursuer3"]
    assert env.agents == []
    obs, infos = env.reset(seed=1)
    assert env.agents == env.possible_agents and env.agents is not env.possible_agents
    assert set(obs) == set(infos) == set(env.agents)
    m = observation_size("paper", 4)
    for agent in env.agents:
        assert env.observation_space(agent) is env.observation_space(agent)
        assert env.action_space(agent) is env.action_space(agent)
        assert env.action_space(agent) == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        assert env.observation_space(agent).shape == (m + 2,)
        assert obs[agent].dtype == np.float32 and env.observation_space(agent).contains(obs[agent])
    assert env.state().shape == (m,) and env.state_space.contains(env.state())


def test_ego_centric_observation():
    env = kinematic(n_pursuers=4)
    obs, _ = env.reset(seed=3)
    for _ in range(3):
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    n, m = 4, observation_size("paper", 4)
    s = env.task.state()
    state = env.state()
    # Agent 0 sees the global vector, then its own bearing.
    np.testing.assert_array_equal(obs["pursuer0"][:m], state)
    bearing = target_bearing_in_pursuer_frame(s.target_pose[:2], s.pursuer_poses)
    for i in range(n):
        o = obs[f"pursuer{i}"]
        order = np.roll(np.arange(n), -i)
        expected = observe(
            "paper",
            s.target_pose,
            s.pursuer_poses[order],
            s.target_velocity[0],
            s.pursuer_velocities[order, 0],
        )
        np.testing.assert_array_equal(o[:m], expected)
        assert o[0] == state[i]  # own distance first
        yaws = 2 * n + 2 * (n * (n - 1) // 2)  # index of the first yaw
        assert o[yaws] == state[yaws + i]  # own yaw first
        assert o[m - 1] == state[m - 1]  # target yaw last
        np.testing.assert_allclose(o[m:], [np.sin(bearing[i]), np.cos(bearing[i])], atol=1e-6)


def test_ego_observation_with_paper_bearing():
    env = kinematic(observation="paper_bearing")
    obs, _ = env.reset(seed=2)
    np.testing.assert_array_equal(obs["pursuer0"], env.state())
    m = observation_size("paper", 3)
    state = env.state()
    # Agent 1's bearings: its own, then pursuer 2's, then pursuer 0's.
    np.testing.assert_array_equal(
        obs["pursuer1"][m:], np.concatenate([state[m + 2 :], state[m : m + 2]])
    )
    assert all(env.observation_space(a).contains(obs[a]) for a in env.agents)


@pytest.mark.parametrize("kind", ["paper", "shaped", "traditional"])
def test_reward_split_and_team_reward(kind):
    env = kinematic(reward={"kind": kind})
    gym_env = SiegeEnv(backend="kinematic", reward={"kind": kind})
    env.reset(seed=11)
    gym_env.reset(seed=11)
    rng = np.random.default_rng(0)
    n = env.n
    for _ in range(40):
        actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
        _, rewards, terms, truncs, infos = env.step(actions)
        flat = np.concatenate([actions[a] for a in env.possible_agents])
        gym_obs, team, gym_term, gym_trunc, _ = gym_env.step(flat)
        info = infos["pursuer0"]
        coop = info["cooperative_reward"]
        for i, agent in enumerate(env.possible_agents):
            assert rewards[agent] == pytest.approx(info["individual_rewards"][i] + coop)
            assert infos[agent]["team_reward"] == team
        assert sum(rewards.values()) == pytest.approx(team + (n - 1) * coop)
        np.testing.assert_array_equal(env.state(), gym_obs)
        assert all(v == gym_term for v in terms.values()) and all(
            v == gym_trunc for v in truncs.values()
        )
        if gym_term or gym_trunc:
            break


def test_involved_collision_credit_charges_only_the_colliding_pursuers():
    # The paper's start at n = 3 has pursuers 1 and 2 0.53 m apart and every pursuer > 0.63 m from
    # the target: at 0.6 m, a standstill collides that pair alone.
    rewards = {}
    for credit in ("team", "involved"):
        env = kinematic(
            scenarios="paper", collision_distance_m=0.6,
            reward={"kind": "shaped", "collision_credit": credit},
        )  # fmt: skip
        env.reset(seed=0)
        standstill = {a: np.array([-1.0, 0.0], np.float32) for a in env.agents}
        _, rewards[credit], _, _, infos = env.step(standstill)
        assert infos["pursuer0"]["outcome"] == "collision"
    penalty = -10.0
    team, involved = rewards["team"], rewards["involved"]
    assert involved["pursuer0"] == pytest.approx(team["pursuer0"] - penalty)
    for agent in ("pursuer1", "pursuer2"):
        assert involved[agent] == pytest.approx(team[agent] - penalty + penalty / 2)
    # The team's reward is the same: the pair shares the penalty.
    assert infos["pursuer0"]["team_reward"] == pytest.approx(
        sum(involved.values()) - (env.n - 1) * infos["pursuer0"]["cooperative_reward"]
    )


def test_action_mapping():
    env = kinematic()
    env.reset(seed=0)
    actions = {
        "pursuer0": np.array([-1.0, 0.0], np.float32),  # standstill
        "pursuer1": np.array([1.0, 1.0], np.float32),  # full speed, full left turn
        "pursuer2": np.array([3.0, -7.0], np.float32),  # clipped to (1, -1)
    }
    env.step(actions)
    velocities = env.task.backend.body_velocities()[:3]  # eq. (1) reports the held command
    np.testing.assert_allclose(velocities, [[0.0, 0.0], [0.5, 1.0], [0.5, -1.0]])
    env.step({a: np.array([0.0, -0.5], np.float32) for a in env.agents})
    expected = vehicle_dynamics().actions_to_commands(np.tile([0.0, -0.5], 3))
    np.testing.assert_allclose(env.task.backend.body_velocities()[:3], expected)
    np.testing.assert_allclose(expected[0], [0.25, -0.5])


def test_same_seed_same_observations():
    a, b = kinematic(), kinematic()
    obs_a, _ = a.reset(seed=7)
    obs_b, _ = b.reset(seed=7)
    for agent in a.possible_agents:
        np.testing.assert_array_equal(obs_a[agent], obs_b[agent])
    # A seedless reset draws from the generator that reset(seed=...) re-seeded.
    obs_a, info_a = a.reset()
    obs_b, info_b = b.reset()
    assert info_a["pursuer0"]["seed"] == info_b["pursuer0"]["seed"]
    np.testing.assert_array_equal(obs_a["pursuer1"], obs_b["pursuer1"])
    obs_c, _ = a.reset(seed=8)
    assert not np.array_equal(obs_c["pursuer0"], obs_b["pursuer0"])
    # Seed s plays the Gymnasium env's scenario s.
    gym_obs, _ = SiegeEnv(backend="kinematic").reset(seed=8)
    np.testing.assert_array_equal(a.state(), gym_obs)


def test_termination_removes_every_agent():
    env = kinematic(scenarios="paper", collision_distance_m=10.0)  # the start is a "collision"
    env.reset(seed=0)
    _, rewards, terms, truncs, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert set(rewards) == set(env.possible_agents)
    assert all(terms.values()) and not any(truncs.values())
    assert all(info["outcome"] == "collision" for info in infos.values())
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset(seed=0)
    assert env.agents == env.possible_agents


def test_truncation_applies_to_every_agent():
    env = kinematic(max_steps=2, scenarios="paper")
    env.reset(seed=0)
    standstill = {a: np.array([-1.0, 0.0], np.float32) for a in env.agents}
    _, _, terms, truncs, _ = env.step(standstill)
    assert not any(terms.values()) and not any(truncs.values()) and env.agents
    _, _, terms, truncs, infos = env.step(standstill)
    assert all(truncs.values()) and not any(terms.values())
    assert infos["pursuer2"]["outcome"] == "timeout" and env.agents == []


def test_bad_actions_name_the_agent():
    env = kinematic()
    env.reset(seed=0)
    good = {a: np.zeros(2, np.float32) for a in env.agents}
    with pytest.raises(ValueError, match="pursuer2"):
        env.step({k: v for k, v in good.items() if k != "pursuer2"})
    with pytest.raises(ValueError, match="pursuer1"):
        env.step({**good, "pursuer1": np.array([np.nan, 0.0])})
    with pytest.raises(ValueError, match="pursuer0"):
        env.step({**good, "pursuer0": np.zeros(3)})
    with pytest.raises(ValueError, match="pursuer9"):
        env.step({**good, "pursuer9": np.zeros(2)})
    env.step(good)  # the rejected calls did not advance the episode
    assert env.task.steps == 1


def test_state_and_step_before_reset_raise():
    env = kinematic()
    with pytest.raises(RuntimeError, match="reset"):
        env.state()
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_render_mode_none_and_live_mujoco_objects():
    env = siege_mj.parallel_env(backend="mujoco", render_mode=None)
    env.reset(seed=0)
    assert env.render() is None
    assert env.model.nu == 2 * (env.n + 1) and env.data.qpos.shape[0] == env.model.nq
    with pytest.raises(ValueError, match="render_mode"):
        kinematic(render_mode="human")
    with pytest.raises(AttributeError, match="kinematic"):
        _ = kinematic().model


def test_aec_conversion_passes_the_aec_api_test():
    from pettingzoo.test import api_test
    from pettingzoo.utils.conversions import parallel_to_aec

    with warnings.catch_warnings():
        # Agent names follow the vehicle names (pursuer0), not PettingZoo's suggested "pursuer_0".
        warnings.filterwarnings("ignore", message="We recommend agents to be named")
        api_test(parallel_to_aec(kinematic()), num_cycles=100)


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_rgb_array_render(backend):
    from siege_mj.sim.rendering import RenderingUnavailableError

    env = siege_mj.parallel_env(backend=backend, render_mode="rgb_array")
    env.reset(seed=0)
    try:
        frame = env.render()
    except RenderingUnavailableError as err:
        pytest.skip(str(err))
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    env.close()
