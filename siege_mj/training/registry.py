"""Which run trains each registered algorithm: :class:`~siege_mj.training.run.TrainingRun` (the
off-policy SB3 loop on whole-team envs) unless the algorithm is listed in :data:`RUN_CLASSES`.

The algorithm registry (:mod:`siege_mj.algorithms`) sits below training and never names it, so the
algorithms that need a run of their own are listed here, above both: adding one is its module in
``siege_mj/algorithms/``, its run class and a line here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from siege_mj.config import TaskConfig, TrainConfig
from siege_mj.training.run import TrainingRun
from siege_mj.training.team import MAPPORun, TeamSACRun, TeamTrainingRun

RUN_CLASSES: dict[str, type[TrainingRun]] = {
    "team_ppo": TeamTrainingRun,
    "team_sac": TeamSACRun,
    "mappo": MAPPORun,
}
# What each run counts as a step (SB3's num_timesteps): PPO on agent envs counts every pursuer's
# step, team SAC one world step; the default run counts env steps.
STEP_UNITS: dict[str, str] = {
    "team_ppo": "agent-steps",
    "team_sac": "world-steps",
    "mappo": "agent-steps",
}


def run_class(algo: str) -> type[TrainingRun]:
    """The run class of ``algo`` (an unknown name gets TrainingRun, which refuses it by name)."""
    return RUN_CLASSES.get(algo, TrainingRun)


def is_team_algorithm(algo: str) -> bool:
    """Whether ``algo`` trains one shared per-agent actor (its runs export ``.agent.pt`` files)."""
    return algo in RUN_CLASSES


def training_run(
    train: TrainConfig,
    task: TaskConfig,
    run_dir: Path,
    seed: int,
    progress: bool = True,
    log: Any = print,
) -> TrainingRun:
    """The run of ``train.algo`` in ``run_dir`` (:func:`run_class`)."""
    return run_class(train.algo)(train, task, run_dir, seed, progress, log)
