"""An entity-attention critic (MAAC-style, eqs. (3)-(5) of the paper): one token per vehicle.

Every pursuer's token (its distance to the target, speed difference, heading, the target's bearing in
its frame when observed, and its own action) goes through one shared encoder: the parameters are
shared across pursuers, so the critic is permutation-equivariant and does not grow with n. Each
pursuer attends over the other pursuers and the target (query/key/value, scaled dot product):
x_i = Σ_j α_ij v_j with α_ij ∝ exp(k_jᵀ q_i / √d). Q(s, a) = head(mean_i [e_i, x_i]).

The policy sees tensors only: where each block sits in the flat observation comes from its
``observation_layout`` argument (``{block: [start, stop]}``, as
``siege_mj.task.observation.observation_layout`` gives it for ``paper`` or ``paper_bearing``), which
SB3 saves with the model. n = |A| / 2.
"""

from __future__ import annotations

import math
from typing import Any

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from siege_mj.policies.attention_sac import AttentionSACPolicy

EMBEDDING = 64


class ObservationLayout:
    """Index ranges of the blocks the tokens are made of, from an ``observation_layout`` mapping."""

    def __init__(self, layout: dict[str, list[int]], observation_dim: int, n_pursuers: int) -> None:
        missing = {"distances", "speed_differences", "yaws"} - set(layout)
        if missing:
            raise ValueError(
                f"the entity critic needs the observation blocks {sorted(missing)} "
                f"(the 'paper' or 'paper_bearing' observation); the layout has {sorted(layout)}"
            )
        end = max(stop for _, stop in layout.values())
        if end != observation_dim:
            raise ValueError(
                f"the layout covers {end} values, the observation has {observation_dim}"
            )
        self.n = n_pursuers
        self.distances = slice(*layout["distances"])
        self.speeds = slice(*layout["speed_differences"])
        yaws = layout["yaws"]  # the pursuers' yaws, then the target's
        self.yaws = slice(yaws[0], yaws[1] - 1)
        self.target_yaw = yaws[1] - 1
        self.has_bearing = "target_bearing" in layout
        self.bearings = slice(*layout.get("target_bearing", (0, 0)))
        self.pursuer_features = 4 + (2 if self.has_bearing else 0) + 2  # + the pursuer's action

    def tokens(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Pursuer tokens (batch, n, features) and the target token (batch, 1, 2)."""
        batch = obs.shape[0]
        yaw = obs[:, self.yaws]
        parts = [
            obs[:, self.distances, None],
            obs[:, self.speeds, None],
            th.sin(yaw)[..., None],
            th.cos(yaw)[..., None],
        ]
        if self.has_bearing:
            parts.append(obs[:, self.bearings].reshape(batch, self.n, 2))
        parts.append(actions.reshape(batch, self.n, 2))
        target_yaw = obs[:, self.target_yaw]
        target = th.stack([th.sin(target_yaw), th.cos(target_yaw)], dim=-1)[:, None, :]
        return th.cat(parts, dim=-1), target


class EntityAttentionQ(nn.Module):
    """One Q(s, a) over vehicle tokens."""

    def __init__(self, layout: ObservationLayout) -> None:
        super().__init__()
        self.layout = layout
        self.pursuer_encoder = nn.Sequential(
            nn.Linear(layout.pursuer_features, EMBEDDING), nn.ReLU()
        )
        self.target_encoder = nn.Sequential(nn.Linear(2, EMBEDDING), nn.ReLU())
        self.query = nn.Linear(EMBEDDING, EMBEDDING, bias=False)
        self.key = nn.Linear(EMBEDDING, EMBEDDING, bias=False)
        self.value = nn.Sequential(nn.Linear(EMBEDDING, EMBEDDING), nn.ReLU())
        self.head = nn.Sequential(
            nn.Linear(2 * EMBEDDING, 128),
            nn.ReLU(),
            nn.Linear(128, 64),
            nn.ReLU(),
            nn.Linear(64, 1),
        )
        self.last_attention: th.Tensor | None = None  # (batch, n, n + 1)

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        pursuer_tokens, target_token = self.layout.tokens(obs, actions)
        e = self.pursuer_encoder(pursuer_tokens)  # (B, n, d)
        entities = th.cat([e, self.target_encoder(target_token)], dim=1)  # (B, n + 1, d)
        scores = (
            self.query(e) @ self.key(entities).transpose(1, 2) / math.sqrt(EMBEDDING)
        )  # (B, n, n + 1)
        n = e.shape[1]
        self_mask = th.eye(
            n, n + 1, dtype=th.bool, device=obs.device
        )  # a pursuer attends to the others
        attention = th.softmax(scores.masked_fill(self_mask, float("-inf")), dim=-1)
        self.last_attention = attention.detach()
        context = attention @ self.value(entities)  # (B, n, d)
        return self.head(th.cat([e, context], dim=-1).mean(dim=1))


class EntityAttentionCritic(ContinuousCritic):
    """SB3's twin critic with :class:`EntityAttentionQ` networks (they read the raw observation)."""

    def __init__(
        self,
        *args: Any,
        observation_layout: dict[str, list[int]],
        n_critics: int = 2,
        **kwargs: Any,
    ) -> None:
        # SB3 passes ContinuousCritic's arguments; its MLP critics are replaced by ours (n_critics=0).
        super().__init__(*args, n_critics=0, **kwargs)
        self.n_critics = n_critics
        layout = ObservationLayout(
            observation_layout,
            self.features_extractor.features_dim,
            get_action_dim(self.action_space) // 2,
        )
        for idx in range(n_critics):
            q_net = EntityAttentionQ(layout)
            self.add_module(f"qf{idx}", q_net)
            self.q_networks.append(q_net)

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        with th.set_grad_enabled(not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)
        return tuple(q(features, actions) for q in self.q_networks)

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        with th.no_grad():
            features = self.extract_features(obs, self.features_extractor)
        return self.q_networks[0](features, actions)


class EntityAttentionSACPolicy(AttentionSACPolicy):
    """The paper's actor with the entity-attention critic.

    ``SAC(EntityAttentionSACPolicy, env, policy_kwargs={"observation_layout": layout})`` with
    ``layout = siege_mj.task.observation.observation_layout(kind, n_pursuers)``.
    """

    def __init__(
        self, *args: Any, observation_layout: dict[str, list[int]] | None = None, **kwargs: Any
    ) -> None:
        if observation_layout is None:
            raise ValueError(
                "EntityAttentionSACPolicy needs policy_kwargs['observation_layout'] "
                "(siege_mj.task.observation.observation_layout(kind, n_pursuers))"
            )
        self.observation_layout = {k: list(v) for k, v in observation_layout.items()}
        super().__init__(*args, **kwargs)

    def make_critic(
        self, features_extractor: BaseFeaturesExtractor | None = None
    ) -> EntityAttentionCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return EntityAttentionCritic(
            **critic_kwargs, observation_layout=self.observation_layout
        ).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["observation_layout"] = self.observation_layout
        return data
