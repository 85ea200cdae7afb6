"""MAPPO: PPO with parameter sharing and a centralized critic that reads the true state.

As ``team_ppo``, one per-agent actor on the ego observation for any team size, trained by
:class:`siege_mj.training.team.MAPPORun` on batched worlds of several team sizes; its value
function reads the ego observation of the true state instead of the measured one
(:mod:`siege_mj.policies.privileged`), which differs where the task adds pose noise (the hard
tier). Its runs export the same shared actor files as team_ppo's.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from siege_mj.algorithms import Algorithm, baseline_path, register, sb3_class
from siege_mj.algorithms.hyperparameters import PPO
from siege_mj.algorithms.team_ppo import policy_options


@dataclasses.dataclass(frozen=True)
class Config(PPO):
    """PPO's settings on the team's batched worlds; no safety layer (it would read the true half
    of the critic's observation too)."""


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """:class:`~siege_mj.policies.privileged.PrivilegedCriticPolicy` with team_ppo's network."""
    from siege_mj.algorithms.team_ppo import ppo_policy_kwargs
    from siege_mj.policies.privileged import HalfEgoSetExtractor, PrivilegedCriticPolicy

    kwargs = {**ppo_policy_kwargs(options), "features_extractor_class": HalfEgoSetExtractor}
    return PrivilegedCriticPolicy, kwargs


ALGORITHM = register(
    Algorithm(
        name="mappo",
        summary="SB3 PPO, one shared per-agent actor and a critic on the true state (MAPPO)",
        config=Config,
        model_class=sb3_class("PPO"),
        policy_options=policy_options,
        policy_spec=policy_spec,
        baseline_config=baseline_path("mappo"),
        loop="mappo",
        step_unit="agent-steps",
        team=True,
    )
)
