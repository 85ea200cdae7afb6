"""PPO with parameter sharing (IPPO): one per-agent policy on the ego observation, for any team size.

Trained by :class:`siege_mj.training.team.TeamTrainingRun` on batched worlds of several team
sizes at once; its runs export shared actor files (``best.agent.pt``) instead of SB3 policy files.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from siege_mj.algorithms import NO_DEMONSTRATIONS, Algorithm, baseline_path, register, sb3_class

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig


def policy_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """The actor's width and the Gaussian's initial log std."""
    return {"hidden": int(train.net_arch[0]), "log_std_init": train.log_std_init}


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """SB3's ``ActorCriticPolicy`` with the ego-set encoder (:func:`ppo_policy_kwargs`)."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    from siege_mj.config import TrainConfig

    train = TrainConfig(net_arch=(int(options["hidden"]),), log_std_init=options["log_std_init"])
    return ActorCriticPolicy, ppo_policy_kwargs(train)


def ppo_policy_kwargs(train: TrainConfig) -> dict[str, Any]:
    """SB3 ``ActorCriticPolicy`` arguments whose actor is ``SharedActor(squash="clip")``: the
    shared ego-set encoder, one ReLU layer of ``net_arch[0]`` units for the actor and for the
    value function, and the Gaussian's initial log std."""
    from torch import nn

    from siege_mj.policies.ego_set import EgoSetExtractor

    hidden = int(train.net_arch[0])
    return {
        "features_extractor_class": EgoSetExtractor,
        # The value function has an encoder of its own: through a shared one, its loss (returns
        # of +-30 and more) reshaped the cloned actor's features, and the policy fell from 69 % to
        # 8 % success in 400k steps (docs/decisions.md, "team_ppo").
        "share_features_extractor": False,
        "net_arch": {"pi": [hidden], "vf": [hidden]},
        "activation_fn": nn.ReLU,
        "log_std_init": train.log_std_init,
    }


def model_kwargs(train: TrainConfig, seed: int, tensorboard_dir: Path | None) -> dict[str, Any]:
    """PPO's constructor arguments from ``[train]`` (``batch_size``: minibatch of agent steps)."""
    return {
        "learning_rate": train.learning_rate,
        "n_steps": train.n_steps,
        "batch_size": train.batch_size,
        "n_epochs": train.n_epochs,
        "gamma": train.gamma,
        "gae_lambda": train.gae_lambda,
        "clip_range": train.clip_range,
        "ent_coef": float(train.ent_coef),
        "seed": seed,
        "verbose": 0,
        "device": "cpu",
        "tensorboard_log": str(tensorboard_dir) if tensorboard_dir else None,
        "policy_kwargs": ppo_policy_kwargs(train),
    }


ALGORITHM = register(
    Algorithm(
        name="team_ppo",
        summary="SB3 PPO, one shared per-agent policy for any team size (IPPO)",
        model_class=sb3_class("PPO"),
        policy_options=policy_options,
        policy_spec=policy_spec,
        baseline_config=baseline_path("team_ppo"),
        loop="team_ppo",
        step_unit="agent-steps",  # every pursuer's step: a world step of n pursuers is n
        team=True,
        unsupported=(*NO_DEMONSTRATIONS, "bc_weight"),
        fixed_ent_coef=True,
        safety_layer=True,
    )
)
