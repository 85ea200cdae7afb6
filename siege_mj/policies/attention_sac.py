"""The paper's actor and attention critic (section 3.1, Table 1) as a stable-baselines3 SAC policy.

Use as ``stable_baselines3.SAC(AttentionSACPolicy, env)``.

How we read the ambiguous text (docs/design.md section 1):

- **Actor**: FC 256 → FC 128 (ReLU) trunk; mean branch FC 64 (ReLU) → FC |A|; std branch
  FC |A| → ReLU → softplus. ``actor_std_head="paper"`` is that literal std head, which can never go
  below softplus(0) = ln 2 ≈ 0.69 (in the pre-tanh space): exploration noise never anneals.
  ``"sb3"`` (the default) keeps the paper's trunk and mean branch but uses SB3's clamped log-std
  head, so that SAC's entropy tuning can shrink the noise. Both are reported in results files.
- **Critic**: a shared trunk FC 256 → FC 128 (ReLU) on the observation. Observation path: FC 128 →
  FC 64 (ReLU). Attention path: FC 128 → FC 64 (ReLU) → FC 16 → softmax: 16 attention weights, one
  per group of 4 of the 64 observation-path features (64 = 16 × 4), multiplied in and rescaled by 16
  so that uniform attention is the identity. Action path: FC 64 (ReLU) on the action. The weighted
  observation and the action path are concatenated → FC 64 (ReLU) → FC 1 = Q(s, a).
  :attr:`AttentionQEnsemble.last_attention` keeps the weights of the last forward pass, so that what
  the critic attends to is inspectable and testable. The twin critics are evaluated as one
  ensemble (batched matmuls), which is numerically the same as two separate networks.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, Actor, SACPolicy
from torch import nn

ATTENTION_WEIGHTS = 16
OBSERVATION_PATH_WIDTH = 64
STD_HEADS = ("sb3", "paper")


class PaperActor(Actor):
    """SB3's squashed-Gaussian actor with the paper's layer sizes and (optionally) its std head."""

    def __init__(self, *args: Any, std_head: str = "sb3", **kwargs: Any) -> None:
        if std_head not in STD_HEADS:
            raise ValueError(f"actor_std_head must be one of {STD_HEADS}, got {std_head!r}")
        super().__init__(*args, **kwargs)
        if self.use_sde:
            raise ValueError("the paper's actor does not use gSDE")
        action_dim = get_action_dim(self.action_space)
        last = self.net_arch[-1] if self.net_arch else self.features_dim
        self.std_head = std_head
        self.mu = nn.Sequential(nn.Linear(last, 64), nn.ReLU(), nn.Linear(64, action_dim))
        if std_head == "paper":
            self.log_std = nn.Sequential(nn.Linear(last, action_dim), nn.ReLU(), nn.Softplus())

    def get_action_dist_params(
        self, obs: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor, dict[str, th.Tensor]]:
        features = self.extract_features(obs, self.features_extractor)
        latent_pi = self.latent_pi(features)
        mean_actions = self.mu(latent_pi)
        head = self.log_std(latent_pi)  # type: ignore[operator]
        log_std = th.log(head) if self.std_head == "paper" else head
        return mean_actions, th.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX), {}


class EnsembleLinear(nn.Module):
    """``members`` independent linear layers applied in one batched matmul.

    Input (members, batch, in) -> (members, batch, out). Evaluating SAC's twin critics this way
    halves the number of kernels per update, which is what costs time at these layer sizes on a CPU.
    """

    def __init__(self, members: int, in_features: int, out_features: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(th.empty(members, in_features, out_features))
        self.bias = nn.Parameter(th.empty(members, 1, out_features))
        bound = 1.0 / math.sqrt(in_features)  # nn.Linear's default initialisation, per member
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return th.baddbmm(self.bias, x, self.weight)


class AttentionQEnsemble(nn.Module):
    """``members`` attention critics Q(s, a) (the layout in the module docstring), evaluated together."""

    def __init__(self, members: int, features_dim: int, action_dim: int) -> None:
        super().__init__()
        self.members = members

        def mlp(*sizes: int, last_relu: bool = True) -> nn.Sequential:
            layers: list[nn.Module] = []
            for i, (a, b) in enumerate(itertools.pairwise(sizes)):
                layers.append(EnsembleLinear(members, a, b))
                if last_relu or i < len(sizes) - 2:
                    layers.append(nn.ReLU())
            return nn.Sequential(*layers)

        self.trunk = mlp(features_dim, 256, 128)
        self.observation_path = mlp(128, 128, OBSERVATION_PATH_WIDTH)
        self.attention_path = mlp(128, 128, 64, ATTENTION_WEIGHTS, last_relu=False)
        self.action_path = mlp(action_dim, 64)
        self.head = mlp(OBSERVATION_PATH_WIDTH + 64, 64, 1, last_relu=False)
        self.last_attention: th.Tensor | None = None  # (members, batch, 16) of the last forward

    def forward(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Q values, shape (members, batch, 1)."""
        batch = features.shape[0]
        hidden = self.trunk(features.unsqueeze(0).expand(self.members, batch, -1))
        observed = self.observation_path(hidden)
        attention = th.softmax(self.attention_path(hidden), dim=-1)
        self.last_attention = attention.detach()
        group = OBSERVATION_PATH_WIDTH // ATTENTION_WEIGHTS
        weights = attention.repeat_interleave(group, dim=-1) * ATTENTION_WEIGHTS
        acted = self.action_path(actions.unsqueeze(0).expand(self.members, batch, -1))
        return self.head(th.cat([observed * weights, acted], dim=-1))


class AttentionCritic(ContinuousCritic):
    """SB3's twin critic, its Q networks replaced by an :class:`AttentionQEnsemble`."""

    def __init__(self, *args: Any, n_critics: int = 2, **kwargs: Any) -> None:
        # SB3 passes ContinuousCritic's arguments; its MLP critics are replaced by ours (n_critics=0).
        super().__init__(*args, n_critics=0, **kwargs)
        self.n_critics = n_critics
        self.q_ensemble = AttentionQEnsemble(
            n_critics, self.features_extractor.features_dim, get_action_dim(self.action_space)
        )

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        # As in SB3: a shared features extractor is trained by the actor's loss only.
        with th.set_grad_enabled(not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)
        return tuple(self.q_ensemble(features, actions).unbind(0))

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        with th.no_grad():
            features = self.extract_features(obs, self.features_extractor)
        return self.q_ensemble(features, actions)[0]


class AttentionSACPolicy(SACPolicy):
    """SACPolicy with the paper's actor (:class:`PaperActor`) and critic (:class:`AttentionCritic`).

    ``actor_std_head``: ``"sb3"`` (default) or ``"paper"`` (see the module docstring).
    ``net_arch`` defaults to the paper's 256-128 actor trunk; the critic's layout is fixed.
    """

    def __init__(self, *args: Any, actor_std_head: str = "sb3", **kwargs: Any) -> None:
        self.actor_std_head = actor_std_head
        kwargs.setdefault("net_arch", {"pi": [256, 128], "qf": [256, 128]})
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> PaperActor:
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        return PaperActor(**actor_kwargs, std_head=self.actor_std_head).to(self.device)

    def make_critic(
        self, features_extractor: BaseFeaturesExtractor | None = None
    ) -> AttentionCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return AttentionCritic(**critic_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["actor_std_head"] = self.actor_std_head
        return data
