"""A PPO policy whose critic has privileged information (MAPPO's centralized value function).

The observation is two ego observations side by side (:func:`~siege_mj.envs.agents.SiegeAgentVecEnv`
with ``privileged=True``): the one of the measured state, which the actor reads, and the one of
the true state, which only the value function reads. At execution the actor alone acts, on what a
pursuer measures, so the exported actor is an ordinary :class:`~siege_mj.policies.ego_set.SharedActor`;
the true state only lowers the variance of the advantages PPO learns from (Yu et al., 2022, "The
Surprising Effectiveness of PPO in Cooperative Multi-Agent Games"; Pinto et al., 2018, asymmetric
actor-critic). Without pose noise both halves are equal.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy

from siege_mj.policies.ego_set import EgoSetExtractor


class HalfEgoSetExtractor(EgoSetExtractor):
    """:class:`EgoSetExtractor` of one half of a two-part observation: ``half=0`` the measured
    one (the actor's), ``half=1`` the true one (the critic's)."""

    def __init__(self, observation_space: gym.spaces.Box, half: int = 0, **kwargs: Any) -> None:
        if half not in (0, 1):
            raise ValueError(f"half must be 0 or 1, got {half!r}")
        size = int(observation_space.shape[0]) // 2
        one = gym.spaces.Box(observation_space.low[:size], observation_space.high[:size])
        super().__init__(one, **kwargs)
        self.half, self.size = half, size

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.encoder(observations[:, self.half * self.size : (self.half + 1) * self.size])


class PrivilegedCriticPolicy(ActorCriticPolicy):
    """SB3's ``ActorCriticPolicy`` with separate extractors, the actor's on the measured half and
    the value function's on the true half (``features_extractor_class`` must be
    :class:`HalfEgoSetExtractor`)."""

    def make_features_extractor(self) -> HalfEgoSetExtractor:
        # ActorCriticPolicy.__init__ makes the actor's extractor first, then (unshared) the value
        # function's: the second one reads the true half.
        half = getattr(self, "_extractors_made", 0)
        self._extractors_made = half + 1
        if self.share_features_extractor or half > 1:
            raise ValueError("PrivilegedCriticPolicy needs share_features_extractor=False")
        return HalfEgoSetExtractor(
            self.observation_space, half=half, **self.features_extractor_kwargs
        )
