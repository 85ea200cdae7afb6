"""Plain SB3 SAC with an MLP actor and twin MLP critics (``net_arch`` for both)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from siege_mj.algorithms import Algorithm, baseline_path, off_policy_kwargs, register

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig


def model_class() -> type:
    """SB3's SAC."""
    from stable_baselines3 import SAC

    return SAC


def policy_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """The MLP widths."""
    return {"net_arch": list(train.net_arch)}


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """SB3's SAC ``MlpPolicy`` with ``net_arch``."""
    from stable_baselines3.sac.policies import MlpPolicy

    return MlpPolicy, {"net_arch": list(options["net_arch"])}


def build(
    train: TrainConfig, task: TaskConfig, vec_env: Any, seed: int, tensorboard_dir: Path | None
) -> Any:
    """A fresh SAC model."""
    policy_class, policy_kwargs = policy_spec(policy_options(train, task))
    return model_class()(
        policy_class,
        vec_env,
        ent_coef=train.ent_coef,
        policy_kwargs=policy_kwargs,
        **off_policy_kwargs(train, seed, tensorboard_dir),
    )


ALGORITHM = register(
    Algorithm(
        name="sac",
        summary="SB3 SAC, MLP actor and critics",
        model_class=model_class,
        policy_options=policy_options,
        policy_spec=policy_spec,
        build=build,
        baseline_config=baseline_path("sac"),
    )
)
