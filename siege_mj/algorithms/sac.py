"""Plain SB3 SAC with an MLP actor and twin MLP critics (``net_arch`` for both)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from siege_mj.algorithms import Algorithm, baseline_path, mlp_options, register, sb3_class
from siege_mj.algorithms.hyperparameters import Demonstrations, OffPolicy, TunedEntropy


@dataclasses.dataclass(frozen=True)
class Config(Demonstrations, TunedEntropy, OffPolicy):
    """SAC's ``[train]`` settings: SB3's off-policy ones, the tuned entropy, the learning aids."""


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """SB3's SAC ``MlpPolicy`` with ``net_arch``."""
    from stable_baselines3.sac.policies import MlpPolicy

    return MlpPolicy, {"net_arch": list(options["net_arch"])}


ALGORITHM = register(
    Algorithm(
        name="sac",
        summary="SB3 SAC, MLP actor and critics",
        config=Config,
        model_class=sb3_class("SAC"),
        policy_options=mlp_options,
        policy_spec=policy_spec,
        model_kwargs=lambda train, vec_env: {"ent_coef": train.hp.ent_coef},
        baseline_config=baseline_path("sac"),
    )
)
