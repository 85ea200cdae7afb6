"""SAC with the paper's actor and attention critic (:mod:`siege_mj.policies`).

``[train] critic`` picks the critic: ``"paper"`` (:class:`~siege_mj.policies.AttentionSACPolicy`)
or ``"entity"`` (:class:`~siege_mj.policies.EntityAttentionSACPolicy`); ``actor_std_head`` the
actor's std head.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from siege_mj.algorithms import Algorithm, baseline_path, register, sb3_class
from siege_mj.algorithms.hyperparameters import Demonstrations, OffPolicy, TunedEntropy
from siege_mj.config import check_choice

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig


@dataclasses.dataclass(frozen=True)
class Config(Demonstrations, TunedEntropy, OffPolicy):
    """SAC's settings (as ``sac``'s), and the actor's std head and the critic's kind."""

    actor_std_head: str = "sb3"  # "sb3" or "paper"
    critic: str = "paper"  # the paper's attention critic, or "entity" (MAAC-style tokens)

    def check(self) -> None:
        super().check()
        check_choice("train", "critic", self.critic, ("paper", "entity"))
        check_choice("train", "actor_std_head", self.actor_std_head, ("sb3", "paper"))


def policy_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """Actor trunk widths, std head and critic kind; the entity critic also needs the layout of
    the task's observation (its tokens are slices of it)."""
    hp = train.hp
    options: dict[str, Any] = {
        "net_arch": list(hp.net_arch),
        "actor_std_head": hp.actor_std_head,
        "critic": hp.critic,
    }
    if hp.critic == "entity":
        from siege_mj.task.observation import observation_layout

        options["observation_layout"] = observation_layout(task.observation, task.n_pursuers)
    return options


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """The attention SAC policy class of ``options["critic"]`` and its kwargs."""
    from siege_mj.policies import AttentionSACPolicy, EntityAttentionSACPolicy

    arch = list(options["net_arch"])
    policy_class = EntityAttentionSACPolicy if options["critic"] == "entity" else AttentionSACPolicy
    kwargs: dict[str, Any] = {
        "net_arch": {"pi": arch, "qf": arch},
        "actor_std_head": options["actor_std_head"],
    }
    if options["critic"] == "entity":
        kwargs["observation_layout"] = dict(options["observation_layout"])
    return policy_class, kwargs


ALGORITHM = register(
    Algorithm(
        name="attn_sac",
        summary="SAC with the paper's actor and attention critic",
        config=Config,
        model_class=sb3_class("SAC"),  # the policy class carries the architecture
        policy_options=policy_options,
        policy_spec=policy_spec,
        model_kwargs=lambda train, vec_env: {"ent_coef": train.hp.ent_coef},
        baseline_config=baseline_path("attn_sac"),
    )
)
