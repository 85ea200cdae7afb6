"""Networks for one agent's ego observation that do not depend on the team size.

The ego observation (``siege_mj/envs/siege_v1.py``, ``agent_observation="ego"``) is the agent's
own block of ``own_features`` values, then one block of ``mate_features`` values per teammate.
:class:`EgoSetEncoder` encodes the own block, encodes each teammate block together with the own
block (a shared MLP, so every teammate is treated alike), and pools the teammates two ways:
attention with the own encoding as the query (scaled dot product), and an element-wise max. Its
output, ``[own, attended, max]``, has the same size for any number of teammates, and none of its
parameters depends on that number, so weights trained at one n load and act at another
(``tests/test_ego_set.py``); all-zero blocks are padding and ignored, so teams of different sizes
can share one batch. It is wrapped as an SB3 features extractor (:class:`EgoSetExtractor`:
the SB3 policy is rebuilt for the other n's observation space and the same ``state_dict`` loaded)
and as a deterministic actor (:class:`SharedActor`, the shipped ``team_bc``). The layout comes in
as the two block sizes; the networks see tensors only.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from siege_mj.policies.safety import SafetyLayer


class EgoSetEncoder(nn.Module):
    """The encoding itself, for any number of teammates: (B, own + M * mate) -> (B, 3 * embedding)."""

    def __init__(self, own_features: int = 7, mate_features: int = 8, embedding: int = 64) -> None:
        super().__init__()
        self.own_features, self.mate_features, self.embedding = (
            own_features,
            mate_features,
            embedding,
        )
        self.own = nn.Sequential(
            nn.Linear(own_features, embedding),
            nn.ReLU(),
            nn.Linear(embedding, embedding),
            nn.ReLU(),
        )
        self.mate = nn.Sequential(
            nn.Linear(own_features + mate_features, embedding),
            nn.ReLU(),
            nn.Linear(embedding, embedding),
            nn.ReLU(),
        )
        self.query = nn.Linear(embedding, embedding, bias=False)
        self.key = nn.Linear(embedding, embedding, bias=False)
        self.scale = 1.0 / math.sqrt(embedding)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        own_values = observations[:, : self.own_features]
        mates = observations[:, self.own_features :].reshape(
            observations.shape[0], -1, self.mate_features
        )
        # An all-zero block is padding (a real one holds cosines, so it is never all zero): it
        # takes no attention and no part in the max, so a team padded to a larger n acts as itself.
        padding = (mates == 0).all(dim=-1, keepdim=True)  # (B, M, 1)
        own = self.own(own_values)  # (B, E)
        context = own_values.unsqueeze(1).expand(-1, mates.shape[1], -1)
        encoded = self.mate(th.cat([context, mates], dim=-1))  # (B, M, E)
        scores = th.einsum("be,bme->bm", self.query(own), self.key(encoded)) * self.scale
        scores = scores.masked_fill(padding[..., 0], -th.inf)
        # a row of padding only (an absent pursuer of a padded team) pools to zeros, not NaN
        weights = th.softmax(scores, dim=-1).nan_to_num(0.0)
        attended = th.einsum("bm,bme->be", weights, encoded)
        pooled = encoded.masked_fill(padding, -th.inf).max(dim=1).values
        pooled = th.where(padding.all(dim=1), 0.0, pooled)
        return th.cat([own, attended, pooled], dim=-1)


class EgoSetExtractor(BaseFeaturesExtractor):
    """:class:`EgoSetEncoder` as an SB3 features extractor (``features_dim = 3 * embedding``)."""

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        own_features: int = 7,
        mate_features: int = 8,
        embedding: int = 64,
    ) -> None:
        super().__init__(observation_space, features_dim=3 * embedding)
        size = int(observation_space.shape[0])
        if size < own_features or (size - own_features) % mate_features:
            raise ValueError(
                f"an ego observation of {size} values is not {own_features} own values plus "
                f"blocks of {mate_features}"
            )
        self.encoder = EgoSetEncoder(own_features, mate_features, embedding)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.encoder(observations)


class SharedActor(nn.Module):
    """A deterministic per-agent actor: :class:`EgoSetEncoder`, one hidden layer, then the two
    action values; (B, obs) -> (B, 2). ``squash="tanh"`` bounds them in the network (the cloned
    ``team_bc``); ``squash="clip"`` leaves ``forward`` linear and clips in :meth:`predict`, as SB3's
    PPO does with its Gaussian's mean, so a PPO actor (:func:`siege_mj.training.team.ppo_actor`)
    is this network with the same weights. Built from JSON-native :meth:`options`, so a file can
    rebuild it."""

    def __init__(
        self,
        own_features: int = 7,
        mate_features: int = 8,
        embedding: int = 64,
        hidden: int = 64,
        squash: str = "tanh",
        safety: dict[str, float] | None = None,
    ) -> None:
        super().__init__()
        if squash not in ("tanh", "clip"):
            raise ValueError(f"squash must be 'tanh' or 'clip', got {squash!r}")
        self.hidden, self.squash = hidden, squash
        self.safety = SafetyLayer(**safety) if safety else None
        self.encoder = EgoSetEncoder(own_features, mate_features, embedding)
        layers: list[nn.Module] = [
            nn.Linear(3 * embedding, hidden),
            nn.ReLU(),
            nn.Linear(hidden, 2),
        ]
        self.head = nn.Sequential(*layers, *([nn.Tanh()] if squash == "tanh" else []))

    def options(self) -> dict[str, Any]:
        e = self.encoder
        options: dict[str, Any] = {
            "own_features": e.own_features,
            "mate_features": e.mate_features,
            "embedding": e.embedding,
            "hidden": self.hidden,
        }
        if self.squash != "tanh":  # team_bc's file predates the option
            options["squash"] = self.squash
        if self.safety is not None:
            options["safety"] = self.safety.options()
        return options

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.head(self.encoder(observations))

    def predict(self, observations: Any, deterministic: bool = True) -> tuple[Any, None]:
        """SB3's ``predict`` shape: numpy (n, obs) in, (n, 2) actions in [-1, 1] out (speeds
        limited by the safety layer, when the actor has one)."""
        with th.no_grad():
            actions = self(th.as_tensor(observations, dtype=th.float32)).clamp(-1.0, 1.0).numpy()
        if self.safety is not None:
            actions = self.safety.limit(observations, actions)
        return actions, None
