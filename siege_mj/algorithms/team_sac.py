"""Multi-agent SAC: one shared per-agent actor and a centralized attention critic, for any team size.

Trained by :class:`siege_mj.training.team.TeamSACRun` on batched worlds of several team sizes
(:mod:`siege_mj.policies.team_sac`); its runs export shared actor files (``best.agent.pt``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from siege_mj.algorithms import NO_DEMONSTRATIONS, Algorithm, baseline_path, register, sb3_class

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig


def policy_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """The actor's width."""
    return {"hidden": int(train.net_arch[0])}


def policy_spec(options: Mapping[str, Any]) -> tuple[type, dict[str, Any]]:
    """:class:`~siege_mj.policies.team_sac.TeamSACPolicy` with that width."""
    from siege_mj.policies.team_sac import TeamSACPolicy

    return TeamSACPolicy, {"hidden": int(options["hidden"])}


ALGORITHM = register(
    Algorithm(
        name="team_sac",
        summary="multi-agent SAC, shared per-agent actor, centralized attention critic",
        model_class=sb3_class("SAC"),
        policy_options=policy_options,
        policy_spec=policy_spec,
        baseline_config=baseline_path("team_sac"),
        loop="team_sac",
        step_unit="world-steps",
        team=True,
        unsupported=NO_DEMONSTRATIONS,  # bc_weight keeps the actor near its init_policy instead
    )
)
