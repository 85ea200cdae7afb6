"""PPO with parameter sharing (IPPO): one per-agent policy on the ego observation, for any team size.

Trained by :class:`siege_mj.training.team.TeamTrainingRun` on batched worlds of several team
sizes at once; its runs export shared actor files (``best.agent.pt``) instead of SB3 policy files.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from siege_mj.algorithms import Algorithm, baseline_path, register, sb3_class

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig


def policy_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """The actor's width and the Gaussian's initial log std."""
    return {"hidden": int(train.net_arch[0]), "log_std_init": train.log_std_init}


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """SB3's ``ActorCriticPolicy`` with the ego-set encoder (:func:`ppo_policy_kwargs`)."""
    import dataclasses

    from stable_baselines3.common.policies import ActorCriticPolicy

    from siege_mj.config import TrainConfig
    from siege_mj.training.team import ppo_policy_kwargs

    train = dataclasses.replace(
        TrainConfig(), net_arch=(int(options["hidden"]),), log_std_init=options["log_std_init"]
    )
    return ActorCriticPolicy, ppo_policy_kwargs(train)


def run_class() -> type:
    from siege_mj.training.team import TeamTrainingRun

    return TeamTrainingRun


ALGORITHM = register(
    Algorithm(
        name="team_ppo",
        summary="SB3 PPO, one shared per-agent policy for any team size (IPPO)",
        model_class=sb3_class("PPO"),
        policy_options=policy_options,
        policy_spec=policy_spec,
        baseline_config=baseline_path("team_ppo"),
        run_class=run_class,
    )
)
