"""Parameter sharing at any team size: SiegeAgentVecEnv (every pursuer of every batched world as one
SB3 env) trains SB3 PPO with EgoSetExtractor, and the trained weights load and act at other n."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor

from siege_mj.config import TaskConfig
from siege_mj.envs import siege_v1
from siege_mj.envs.agents import SiegeAgentVecEnv
from siege_mj.policies.ego_set import EgoSetExtractor


def agent_env(n: int, worlds: int = 4, seed: int = 0):
    return SiegeAgentVecEnv(worlds, "kinematic", TaskConfig(n_pursuers=n), seed=seed)


def test_agent_envs_see_what_the_pettingzoo_agents_see() -> None:
    vec = agent_env(4, worlds=2, seed=5)
    obs = vec.reset()
    assert obs.shape == (8, 7 + 8 * 3) and vec.num_envs == 8
    for world in range(2):
        penv = siege_v1.parallel_env(backend="kinematic", n_pursuers=4, agent_observation="ego")
        observations, _ = penv.reset(seed=5 + world)
        for i, agent in enumerate(penv.agents):
            np.testing.assert_array_equal(obs[world * 4 + i], observations[agent])
    actions = np.tile(np.array([[0.2, 0.1]], np.float32), (8, 1))
    vec.step_async(actions)
    obs2, rewards, *_ = vec.step_wait()
    penv.reset(seed=6)
    p_obs, p_rewards, *_ = penv.step({agent: actions[0] for agent in penv.agents})
    np.testing.assert_allclose(rewards[4:], [p_rewards[a] for a in penv.agents], rtol=1e-6)
    np.testing.assert_array_equal(obs2[4], p_obs["pursuer_0"])


def test_worlds_end_together_with_terminal_observations() -> None:
    vec = agent_env(3, worlds=3)
    vec.reset()
    for _ in range(400):
        vec.step_async(np.random.default_rng(0).uniform(-1, 1, (9, 2)).astype(np.float32))
        _, _, dones, infos = vec.step_wait()
        if dones.any():
            break
    ended = np.flatnonzero(dones)
    assert len(ended) % 3 == 0
    for k in ended:
        assert infos[k]["terminal_observation"].shape == (7 + 16,)
        assert isinstance(infos[k]["TimeLimit.truncated"], bool)


def test_one_set_of_weights_acts_at_every_team_size() -> None:
    th.manual_seed(0)
    kwargs = {"features_extractor_class": EgoSetExtractor, "net_arch": [64]}
    model = PPO(
        "MlpPolicy",
        VecMonitor(agent_env(3)),
        n_steps=32,
        batch_size=96,
        n_epochs=1,
        policy_kwargs=kwargs,
        device="cpu",
        seed=0,
    )
    model.learn(256)
    assert model.ep_info_buffer is not None
    weights = model.policy.state_dict()
    for n in (4, 5, 6):
        other = PPO("MlpPolicy", agent_env(n, worlds=1), policy_kwargs=kwargs, device="cpu")
        other.policy.load_state_dict(weights)  # strict: no parameter depends on n
        obs = other.env.reset()
        actions, _ = other.predict(obs, deterministic=True)
        assert actions.shape == (n, 2) and np.all(np.abs(actions) <= 1)


def test_the_extractor_refuses_a_wrong_layout() -> None:
    import gymnasium as gym

    with pytest.raises(ValueError, match="own values plus blocks of 8"):
        EgoSetExtractor(gym.spaces.Box(-1, 1, (10,)))


def test_the_shared_policy_plays_the_standard_episodes_at_any_n() -> None:
    from siege_mj.evaluation.policies import AgentPolicy
    from siege_mj.evaluation.runner import evaluate

    kwargs = {"features_extractor_class": EgoSetExtractor, "net_arch": [64]}
    trained = PPO("MlpPolicy", agent_env(3), n_steps=32, policy_kwargs=kwargs, device="cpu", seed=0)
    for n in (3, 5):
        model = PPO("MlpPolicy", agent_env(n, worlds=1), policy_kwargs=kwargs, device="cpu")
        model.policy.load_state_dict(trained.policy.state_dict())
        task = TaskConfig(n_pursuers=n, max_steps=40)
        one = evaluate(AgentPolicy(model), task, "kinematic", range(4), progress=False, n_worlds=1)
        batched = evaluate(AgentPolicy(model), task, "kinematic", range(4), progress=False)
        assert one.per_episode == batched.per_episode
        assert one.config["n_pursuers"] == n
