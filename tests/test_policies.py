"""The paper's actor and attention critic as SB3 policies, and the entity-attention variant."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th

pytest.importorskip("stable_baselines3")
from stable_baselines3 import SAC

import siege_mj  # noqa: F401
from siege_mj.policies import AttentionSACPolicy, EntityAttentionSACPolicy
from siege_mj.task.observation import observation_layout


def make(policy, std_head="sb3", **env_kwargs):
    env = gym.make("siege_mj/SiegeKinematic-v0", observation="paper_bearing", **env_kwargs)
    policy_kwargs = {"actor_std_head": std_head}
    if policy is EntityAttentionSACPolicy:
        n = env.unwrapped.config.n_pursuers
        policy_kwargs["observation_layout"] = observation_layout("paper_bearing", n)
    return SAC(policy, env, learning_starts=10, batch_size=16, policy_kwargs=policy_kwargs, seed=0)


def test_layers_follow_table_and_text():
    model = make(AttentionSACPolicy)
    actor = model.policy.actor
    linear = [m for m in actor.latent_pi if isinstance(m, th.nn.Linear)]
    assert [m.out_features for m in linear] == [256, 128]
    assert [m.out_features for m in actor.mu if isinstance(m, th.nn.Linear)] == [64, 6]
    q = model.policy.critic.q_ensemble
    assert q.members == 2
    assert [layer.weight.shape[-1] for layer in q.attention_path if hasattr(layer, "weight")] == [
        128,
        64,
        16,
    ]
    obs = th.as_tensor(np.stack([model.env.observation_space.sample() for _ in range(5)]))
    q1, q2 = model.policy.critic(obs, th.zeros(5, 6))
    assert q1.shape == (5, 1) and not th.allclose(q1, q2)  # two independent critics
    weights = q.last_attention
    assert weights.shape == (2, 5, 16) and th.allclose(weights.sum(-1), th.ones(2, 5))


def test_paper_std_head_cannot_go_below_ln2():
    model = make(AttentionSACPolicy, std_head="paper")
    obs = th.as_tensor(np.stack([model.env.observation_space.sample() for _ in range(64)]))
    _, log_std, _ = model.policy.actor.get_action_dist_params(obs)
    assert th.all(log_std.exp() >= math.log(2) - 1e-6)


@pytest.mark.parametrize("policy", [AttentionSACPolicy, EntityAttentionSACPolicy])
def test_save_load_round_trip(tmp_path, policy):
    model = make(policy, std_head="paper")
    model.learn(40)
    model.save(tmp_path / "m.zip")
    loaded = SAC.load(tmp_path / "m.zip", device="cpu")
    assert type(loaded.policy) is policy and loaded.policy.actor_std_head == "paper"
    obs = np.stack([model.env.observation_space.sample() for _ in range(4)])
    np.testing.assert_allclose(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    o, a = th.as_tensor(obs), th.rand(4, 6) * 2 - 1
    for q_model, q_loaded in zip(model.critic(o, a), loaded.critic(o, a), strict=True):
        assert th.allclose(q_model, q_loaded)


def permute_observation(obs: np.ndarray, order: list[int], n: int) -> np.ndarray:
    """The paper_bearing observation with the pursuers relabelled (pair blocks left as they are:
    the entity critic does not read them)."""
    out = obs.copy()
    pairs = n * (n - 1) // 2
    for start in (0, n + 2 * pairs, 2 * n + 2 * pairs):
        out[..., start : start + n] = obs[..., start : start + n][..., order]
    bearings = 3 * n + 2 * pairs + 1
    out[..., bearings : bearings + 2 * n] = (
        obs[..., bearings : bearings + 2 * n]
        .reshape(*obs.shape[:-1], n, 2)[..., order, :]
        .reshape(*obs.shape[:-1], 2 * n)
    )
    return out


@pytest.mark.parametrize("n_pursuers", [3, 4])
def test_entity_critic_is_invariant_to_pursuer_order(n_pursuers):
    model = make(EntityAttentionSACPolicy, n_pursuers=n_pursuers)
    rng = np.random.default_rng(0)
    obs = np.stack([model.env.observation_space.sample() for _ in range(8)])
    actions = rng.uniform(-1, 1, (8, 2 * n_pursuers)).astype(np.float32)
    order = list(rng.permutation(n_pursuers))
    permuted_actions = actions.reshape(8, n_pursuers, 2)[:, order].reshape(8, -1)
    q = model.critic(th.as_tensor(obs), th.as_tensor(actions))[0]
    q_permuted = model.critic(
        th.as_tensor(permute_observation(obs, order, n_pursuers)), th.as_tensor(permuted_actions)
    )[0]
    assert th.allclose(q, q_permuted, atol=1e-5)
    attention = model.critic.q_networks[0].last_attention
    assert attention.shape == (8, n_pursuers, n_pursuers + 1)
    assert th.all(attention.diagonal(dim1=1, dim2=2) == 0)  # no pursuer attends to itself
