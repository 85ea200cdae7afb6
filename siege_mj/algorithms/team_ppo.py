"""PPO with parameter sharing (IPPO): one per-agent policy on the ego observation, for any team size.

Trained by :class:`siege_mj.training.team.TeamTrainingRun` on batched worlds of several team
sizes at once; its runs export shared actor files (``best.agent.pt``) instead of SB3 policy files.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from siege_mj.algorithms import Algorithm, baseline_path, register, sb3_class
from siege_mj.algorithms.hyperparameters import PPO, SAFETY_HORIZON
from siege_mj.config import Bound

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig


@dataclasses.dataclass(frozen=True)
class Config(PPO):
    """PPO's settings on the team's batched worlds, and the safety layer: ``safety_keep_distance_m``
    > 0 puts it (siege_mj/policies/safety.py) in training and in the exported actors (an
    init_policy's own layer is not carried over: this setting decides)."""

    safety_keep_distance_m: float = 0.0
    safety_horizon_s: float = 0.2

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "safety_keep_distance_m": Bound(0.0, 10.0, "a distance between vehicles", "m"),
        "safety_horizon_s": SAFETY_HORIZON,
    }


def policy_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """The actor's width and the Gaussian's initial log std."""
    return {"hidden": int(train.hp.net_arch[0]), "log_std_init": train.hp.log_std_init}


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """SB3's ``ActorCriticPolicy`` with the ego-set encoder (:func:`ppo_policy_kwargs`)."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    return ActorCriticPolicy, ppo_policy_kwargs(options)


def ppo_policy_kwargs(options: Mapping[str, Any]) -> dict[str, Any]:
    """SB3 ``ActorCriticPolicy`` arguments whose actor is ``SharedActor(squash="clip")``: the
    shared ego-set encoder, one ReLU layer of ``hidden`` units for the actor and for the value
    function, and the Gaussian's initial log std (``options``: :func:`policy_options`)."""
    from torch import nn

    from siege_mj.policies.ego_set import EgoSetExtractor

    hidden = int(options["hidden"])
    return {
        "features_extractor_class": EgoSetExtractor,
        # The value function has an encoder of its own: through a shared one, its loss (returns
        # of +-30 and more) reshaped the cloned actor's features, and the policy fell from 69 % to
        # 8 % success in 400k steps (docs/decisions.md, "team_ppo").
        "share_features_extractor": False,
        "net_arch": {"pi": [hidden], "vf": [hidden]},
        "activation_fn": nn.ReLU,
        "log_std_init": options["log_std_init"],
    }


def model_kwargs(train: TrainConfig, seed: int, tensorboard_dir: Path | None) -> dict[str, Any]:
    """PPO's constructor arguments from ``[train]`` (``batch_size``: minibatch of agent steps)."""
    hp = train.hp
    return {
        "learning_rate": hp.learning_rate,
        "n_steps": hp.n_steps,
        "batch_size": hp.batch_size,
        "n_epochs": hp.n_epochs,
        "gamma": hp.gamma,
        "gae_lambda": hp.gae_lambda,
        "clip_range": hp.clip_range,
        "ent_coef": float(hp.ent_coef),
        "seed": seed,
        "verbose": 0,
        "device": "cpu",
        "tensorboard_log": str(tensorboard_dir) if tensorboard_dir else None,
        "policy_kwargs": ppo_policy_kwargs(policy_options(train, None)),
    }


ALGORITHM = register(
    Algorithm(
        name="team_ppo",
        summary="SB3 PPO, one shared per-agent policy for any team size (IPPO)",
        config=Config,
        model_class=sb3_class("PPO"),
        policy_options=policy_options,
        policy_spec=policy_spec,
        baseline_config=baseline_path("team_ppo"),
        loop="team_ppo",
        step_unit="agent-steps",  # every pursuer's step: a world step of n pursuers is n
        team=True,
    )
)
