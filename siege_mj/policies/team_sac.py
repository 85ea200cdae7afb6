"""Multi-agent SAC for teams of any size: one shared actor per pursuer, a centralized attention critic.

The policy acts on :func:`siege_mj.envs.agents.TeamWorldVecEnv`'s observation: every pursuer's ego
observation stacked (``n_max`` rows, absent pursuers all zero) and every pursuer's action.

- **Actor** (:class:`SharedGaussianActor`): SB3's squashed-Gaussian SAC actor, computed per pursuer
  with one network on its own ego observation (:class:`~siege_mj.policies.ego_set.EgoSetEncoder`,
  a hidden layer, a mean and a log-std head), so what a pursuer does depends only on what it sees,
  and the network runs at any n. Absent pursuers get mean 0 and log std 0, constants with no
  gradient; the env ignores their actions. Its deterministic action, tanh(mean), is
  ``SharedActor(squash="tanh")`` with the same weights (:func:`shared_actor`), the shipped
  ``team_bc``'s shape, so ``team_bc`` can start it (:func:`load_shared_actor`).
- **Critic** (:class:`CentralAttentionCritic`): the paper's idea made multi-agent, as in MAAC:
  each pursuer's token is its encoded ego observation and its action; every token attends over
  all present tokens (scaled dot product, absent ones masked), and Q(s, a) is an MLP of the mean
  over pursuers of [token, attended]. Its parameters do not depend on n either, and it sees the
  joint action, which a per-agent critic cannot.
"""

from __future__ import annotations

import math
from typing import Any

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, Actor, SACPolicy
from torch import nn

from siege_mj.policies.ego_set import EgoSetEncoder, SharedActor

EMBEDDING = 64


def _agents(obs: th.Tensor, n_max: int) -> tuple[th.Tensor, th.Tensor]:
    """(B, n_max, size) rows and the (B, n_max) mask of present pursuers (a row not all zero)."""
    rows = obs.reshape(obs.shape[0], n_max, -1)
    return rows, (rows != 0).any(dim=-1)


class SharedGaussianActor(Actor):
    """SB3's SAC actor, one network per pursuer (see the module docstring)."""

    def __init__(self, *args: Any, hidden: int = 64, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if self.use_sde:
            raise ValueError("the shared actor does not use gSDE")
        self.n_max = self.action_space.shape[0] // 2
        self.encoder = EgoSetEncoder(embedding=EMBEDDING)
        self.latent_pi = nn.Sequential(nn.Linear(3 * EMBEDDING, hidden), nn.ReLU())
        self.mu = nn.Linear(hidden, 2)
        self.log_std = nn.Linear(hidden, 2)

    def get_action_dist_params(
        self, obs: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor, dict[str, th.Tensor]]:
        rows, present = _agents(obs.float(), self.n_max)
        latent = self.latent_pi(self.encoder(rows.reshape(-1, rows.shape[-1])))
        keep = present.reshape(-1, 1)
        mean = th.where(keep, self.mu(latent), 0.0).reshape(obs.shape[0], -1)
        log_std = th.where(keep, self.log_std(latent).clamp(LOG_STD_MIN, LOG_STD_MAX), 0.0)
        return mean, log_std.reshape(obs.shape[0], -1), {}


class CentralAttentionCritic(ContinuousCritic):
    """``n_critics`` centralized attention critics Q(s, a) (see the module docstring)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.n_max = self.action_space.shape[0] // 2
        for idx in range(self.n_critics):  # SB3's MLP critics, replaced
            delattr(self, f"qf{idx}")
        self.q_networks = nn.ModuleList([_AttentionQ() for _ in range(self.n_critics)])

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        rows, present = _agents(obs.float(), self.n_max)
        actions = actions.reshape(obs.shape[0], self.n_max, 2)
        return tuple(q(rows, actions, present) for q in self.q_networks)

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        rows, present = _agents(obs.float(), self.n_max)
        return self.q_networks[0](rows, actions.reshape(obs.shape[0], self.n_max, 2), present)


class _AttentionQ(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.encoder = EgoSetEncoder(embedding=EMBEDDING)
        self.token = nn.Sequential(nn.Linear(3 * EMBEDDING + 2, EMBEDDING), nn.ReLU())
        self.query = nn.Linear(EMBEDDING, EMBEDDING, bias=False)
        self.key = nn.Linear(EMBEDDING, EMBEDDING, bias=False)
        self.value = nn.Linear(EMBEDDING, EMBEDDING)
        self.head = nn.Sequential(
            nn.Linear(2 * EMBEDDING, EMBEDDING), nn.ReLU(), nn.Linear(EMBEDDING, 1)
        )
        self.scale = 1.0 / math.sqrt(EMBEDDING)

    def forward(self, rows: th.Tensor, actions: th.Tensor, present: th.Tensor) -> th.Tensor:
        batch, n_max, size = rows.shape
        encoded = self.encoder(rows.reshape(-1, size)).reshape(batch, n_max, -1)
        tokens = self.token(th.cat([encoded, actions], dim=-1))  # (B, n, E)
        scores = th.einsum("bie,bje->bij", self.query(tokens), self.key(tokens)) * self.scale
        scores = scores.masked_fill(~present[:, None, :], -th.inf)
        attended = th.einsum("bij,bje->bie", th.softmax(scores, dim=-1), self.value(tokens))
        weight = present.float().unsqueeze(-1)
        pooled = (th.cat([tokens, attended], dim=-1) * weight).sum(1) / weight.sum(1).clamp_min(1)
        return self.head(pooled)


class TeamSACPolicy(SACPolicy):
    """SB3 ``SACPolicy`` with :class:`SharedGaussianActor` and :class:`CentralAttentionCritic`."""

    def __init__(self, *args: Any, hidden: int = 64, **kwargs: Any) -> None:
        self.hidden = hidden
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: Any = None) -> Actor:
        kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        return SharedGaussianActor(**kwargs, hidden=self.hidden).to(self.device)

    def make_critic(self, features_extractor: Any = None) -> ContinuousCritic:
        kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return CentralAttentionCritic(**kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "hidden": self.hidden}


def load_shared_actor(actor: SharedGaussianActor, shared: SharedActor, std: float = 0.3) -> None:
    """Start ``actor`` from a tanh :class:`SharedActor` (mean = its pre-tanh output), with the
    Gaussian's std ``std`` everywhere (in the pre-tanh space)."""
    if shared.squash != "tanh" or shared.hidden != actor.latent_pi[0].out_features:
        raise ValueError(
            f"the actor is SharedActor(squash={shared.squash!r}, hidden={shared.hidden}); team_sac "
            f"starts from squash='tanh', hidden={actor.latent_pi[0].out_features}"
        )
    actor.encoder.load_state_dict(shared.encoder.state_dict())
    actor.latent_pi[0].load_state_dict(shared.head[0].state_dict())
    actor.mu.load_state_dict(shared.head[2].state_dict())
    with th.no_grad():
        actor.log_std.weight.zero_()
        actor.log_std.bias.fill_(math.log(std))


def shared_actor(actor: SharedGaussianActor) -> SharedActor:
    """The deterministic actor, tanh(mean), as a :class:`SharedActor` (``squash="tanh"``)."""
    import copy

    out = SharedActor(hidden=actor.latent_pi[0].out_features)
    out.encoder.load_state_dict(copy.deepcopy(actor.encoder.state_dict()))
    out.head[0].load_state_dict(actor.latent_pi[0].state_dict())
    out.head[2].load_state_dict(actor.mu.state_dict())
    out.eval()
    return out
