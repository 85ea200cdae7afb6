"""Which run trains each registered algorithm: the training loop its
:class:`~siege_mj.algorithms.Algorithm` names (``loop``), a run class registered under that name
with :func:`~siege_mj.training.run.training_loop` (the algorithm registry sits below training and
never names it); ``off_policy`` is :class:`~siege_mj.training.run.TrainingRun`, the SB3 loop on
whole-team envs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from siege_mj import algorithms
from siege_mj.config import TaskConfig, TrainConfig
from siege_mj.training import team  # noqa: F401  (registers the team loops)
from siege_mj.training.run import LOOPS, TrainingRun


def run_class(algo: str) -> type[TrainingRun]:
    """The run class of ``algo`` (an unknown name gets TrainingRun, which refuses it by name)."""
    try:
        loop = algorithms.get(algo).loop
    except algorithms.UnknownAlgorithmError:
        return TrainingRun
    try:
        return LOOPS[loop]
    except KeyError:
        raise ValueError(
            f"algorithm {algo!r} names the training loop {loop!r}, which is not registered "
            f"(registered: {', '.join(LOOPS)})"
        ) from None


def is_team_algorithm(algo: str) -> bool:
    """Whether ``algo`` trains one shared per-agent actor (its runs export ``.agent.pt`` files)."""
    try:
        return algorithms.get(algo).team
    except algorithms.UnknownAlgorithmError:
        return False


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
