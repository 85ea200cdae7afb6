"""Multi-agent SAC: one shared per-agent actor and a centralized attention critic, for any team size.

Trained by :class:`siege_mj.training.team.TeamSACRun` on batched worlds of several team sizes
(:mod:`siege_mj.policies.team_sac`); its runs export shared actor files (``best.agent.pt``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

from siege_mj.algorithms import Algorithm, baseline_path, register, sb3_class
from siege_mj.algorithms.hyperparameters import OffPolicy, Team, TunedEntropy
from siege_mj.config import Bound

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig


@dataclasses.dataclass(frozen=True)
class Config(Team, TunedEntropy, OffPolicy):
    """SB3's off-policy settings and the tuned entropy on the team's batched worlds; no
    demonstrations: ``bc_weight`` keeps the actor near its ``init_policy`` instead."""

    bc_weight: float = 0.0

    BOUNDS: ClassVar[dict[str, Bound]] = {"bc_weight": Bound(0.0, 1e6, "a finite weight")}


def policy_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """The actor's width."""
    return {"hidden": int(train.hp.net_arch[0])}


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """:class:`~siege_mj.policies.team_sac.TeamSACPolicy` with that width."""
    from siege_mj.policies.team_sac import TeamSACPolicy

    return TeamSACPolicy, {"hidden": int(options["hidden"])}


ALGORITHM = register(
    Algorithm(
        name="team_sac",
        summary="multi-agent SAC, shared per-agent actor, centralized attention critic",
        config=Config,
        model_class=sb3_class("SAC"),
        policy_options=policy_options,
        policy_spec=policy_spec,
        baseline_config=baseline_path("team_sac"),
        loop="team_sac",
        step_unit="world-steps",
        team=True,
    )
)
