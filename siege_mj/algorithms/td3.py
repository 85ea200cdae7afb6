"""SB3 TD3 with MLP actor and critics, Gaussian exploration noise and a delayed actor update."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from siege_mj.algorithms import Algorithm, baseline_path, mlp_options, register, sb3_class
from siege_mj.algorithms.hyperparameters import Demonstrations, OffPolicy
from siege_mj.config import Bound

if TYPE_CHECKING:
    from siege_mj.config import TrainConfig


@dataclasses.dataclass(frozen=True)
class Config(Demonstrations, OffPolicy):
    """TD3's ``[train]`` settings: SB3's off-policy ones, the learning aids, its exploration noise
    and the delayed actor update."""

    policy_delay: int = 2
    action_noise_std: float = 0.1  # in action units

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "policy_delay": Bound(1, 1_000_000, "critic updates per actor update"),
        "action_noise_std": Bound(0.0, 10.0, "a noise level in action units"),
    }


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """SB3's TD3 ``MlpPolicy`` with ``net_arch``."""
    from stable_baselines3.td3.policies import MlpPolicy

    return MlpPolicy, {"net_arch": list(options["net_arch"])}


def model_kwargs(train: TrainConfig, vec_env: Any) -> dict[str, Any]:
    """``action_noise_std`` Gaussian action noise and the delayed actor update."""
    from stable_baselines3.common.noise import NormalActionNoise

    hp = train.hp
    n_actions = vec_env.action_space.shape[0]
    noise = NormalActionNoise(np.zeros(n_actions), hp.action_noise_std * np.ones(n_actions))
    return {"action_noise": noise, "policy_delay": hp.policy_delay}


ALGORITHM = register(
    Algorithm(
        name="td3",
        summary="SB3 TD3, MLP actor and critics",
        config=Config,
        model_class=sb3_class("TD3"),
        policy_options=mlp_options,
        policy_spec=policy_spec,
        model_kwargs=model_kwargs,
        baseline_config=baseline_path("td3"),
    )
)
