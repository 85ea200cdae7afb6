"""SB3 TD3 with MLP actor and critics, Gaussian exploration noise and a delayed actor update."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from siege_mj.algorithms import Algorithm, baseline_path, off_policy_kwargs, register

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig


def model_class() -> type:
    """SB3's TD3."""
    from stable_baselines3 import TD3

    return TD3


def policy_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """The MLP widths."""
    return {"net_arch": list(train.net_arch)}


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """SB3's TD3 ``MlpPolicy`` with ``net_arch``."""
    from stable_baselines3.td3.policies import MlpPolicy

    return MlpPolicy, {"net_arch": list(options["net_arch"])}


def build(
    train: TrainConfig, task: TaskConfig, vec_env: Any, seed: int, tensorboard_dir: Path | None
) -> Any:
    """A fresh TD3 model with ``train.action_noise_std`` Gaussian action noise."""
    from stable_baselines3.common.noise import NormalActionNoise

    n_actions = vec_env.action_space.shape[0]
    noise = NormalActionNoise(np.zeros(n_actions), train.action_noise_std * np.ones(n_actions))
    policy_class, policy_kwargs = policy_spec(policy_options(train, task))
    return model_class()(
        policy_class,
        vec_env,
        action_noise=noise,
        policy_delay=train.policy_delay,
        policy_kwargs=policy_kwargs,
        **off_policy_kwargs(train, seed, tensorboard_dir),
    )


ALGORITHM = register(
    Algorithm(
        name="td3",
        summary="SB3 TD3, MLP actor and critics",
        model_class=model_class,
        policy_options=policy_options,
        policy_spec=policy_spec,
        build=build,
        baseline_config=baseline_path("td3"),
    )
)
