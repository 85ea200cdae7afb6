"""The off-policy learning aids as optional hooks of the run loop (:class:`~siege_mj.training.run.TrainingRun`).

An aid is active when the algorithm's config composes
:class:`~siege_mj.algorithms.hyperparameters.Demonstrations` and the aid's setting is on; the loop
calls the hooks of the active aids only, in :data:`AIDS` order, so a run of an algorithm without
them never reads their settings. Each hook does nothing unless an aid overrides it:

- ``phases(phases)``: the (backend, end step) phases of training (kinematic pre-training adds one);
- ``task_at(task, step)``: the task the envs hold at ``step`` (the curriculum widens the capture);
- ``on_step(callback, n)``: after each env step of SB3's ``learn`` (the curriculum's updates);
- ``before_rl(model, phase)``: work before RL, from the checkpoint ``phase`` it resumes at, which it
  returns advanced (demonstrations, then behaviour cloning and critic warm-up, each checkpointed);
- ``install(model)``: changes to the model's updates, and random generators to checkpoint with it
  (the behaviour-cloning term).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, ClassVar

from siege_mj.algorithms.hyperparameters import Demonstrations
from siege_mj.training.demonstrations import (
    add_demonstrations,
    install_bc_regularizer,
    pretrain_from_demonstrations,
)

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig

CURRICULUM_UPDATE_STEPS = 1_000


class Aid:
    """One learning aid of a run; the hooks are no-ops (see the module docstring)."""

    name: ClassVar[str]

    def __init__(self, run: Any) -> None:  # a TrainingRun (the module below it never imports it)
        self.run = run
        self.hp: Any = run.train.hp

    @staticmethod
    def wanted(hp: Demonstrations) -> bool:
        """Whether the run's settings turn this aid on."""
        raise NotImplementedError

    def phases(self, phases: list[tuple[str, int]]) -> list[tuple[str, int]]:
        return phases

    def task_at(self, task: TaskConfig, step: int) -> TaskConfig:
        return task

    def on_step(self, callback: Any, n: int) -> None:
        return None

    def before_rl(self, model: Any, phase: str) -> str:
        return phase

    def install(self, model: Any) -> dict[str, Any]:
        return {}


class KinematicPretraining(Aid):
    """The first ``pretrain_kinematic_steps`` on the kinematic twin, then the task's backend."""

    name = "kinematic_pretraining"

    @staticmethod
    def wanted(hp: Demonstrations) -> bool:
        return hp.pretrain_kinematic_steps > 0

    def phases(self, phases: list[tuple[str, int]]) -> list[tuple[str, int]]:
        steps = min(self.hp.pretrain_kinematic_steps, self.run.train.total_steps)
        return [("kinematic", steps), *phases]


class Curriculum(Aid):
    """The capture band and angle tolerance shrink linearly to the task's over
    ``curriculum_steps``; the envs get the new capture every :data:`CURRICULUM_UPDATE_STEPS`."""

    name = "curriculum"

    @staticmethod
    def wanted(hp: Demonstrations) -> bool:
        return hp.curriculum_steps > 0

    def task_at(self, task: TaskConfig, step: int) -> TaskConfig:
        steps = self.hp.curriculum_steps
        if step >= steps:
            return task
        capture = task.capture
        left = 1.0 - step / steps
        return dataclasses.replace(
            task,
            capture=dataclasses.replace(
                capture,
                d_max_m=capture.d_max_m
                + left * (self.hp.curriculum_start_d_max_m - capture.d_max_m),
                angle_tol_deg=capture.angle_tol_deg
                + left * (self.hp.curriculum_start_angle_tol_deg - capture.angle_tol_deg),
            ),
        )

    def on_step(self, callback: Any, n: int) -> None:
        # n grows by n_envs a step: update where it passes a multiple (n_envs = 1: at it)
        passed = n // CURRICULUM_UPDATE_STEPS * CURRICULUM_UPDATE_STEPS
        if passed > n - callback.training_env.num_envs and passed <= self.hp.curriculum_steps:
            capture = self.run.task_at(n).capture
            callback.training_env.env_method("set_capture", capture)
            self.run.env_task_step = n
            callback.logger.record("curriculum/d_max_m", capture.d_max_m)
            callback.logger.record("curriculum/angle_tol_deg", capture.angle_tol_deg)


class DemonstrationSeeding(Aid):
    """``demo_transitions`` of Traditional-controller rollouts in the replay buffer before RL
    (checkpoint ``pre_1_demonstrations``); an interrupted seeding is simply redone."""

    name = "demonstrations"

    @staticmethod
    def wanted(hp: Demonstrations) -> bool:
        return hp.demo_transitions > 0

    def before_rl(self, model: Any, phase: str) -> str:
        if phase != "start":
            return phase
        run = self.run
        first_backend = run.phases()[run.phase_index][0]
        try:
            run.demo_info = add_demonstrations(
                model,
                dataclasses.replace(run.train, backend=first_backend),
                run.task_at(0),
                self.hp.demo_transitions,
                run.seed,
                should_stop=lambda: run.stop_requested,
            )
        except KeyboardInterrupt:
            run.log(
                "interrupted during the demonstrations (no checkpoint needed): --resume "
                "starts them again"
            )
            raise
        run.log(
            f"replay buffer seeded with {run.demo_info['transitions']} demonstration transitions "
            f"({run.demo_info['episode_outcomes']})"
        )
        run.checkpoint(model, "demonstrations", "pre_1_demonstrations")
        return "demonstrations"


class Pretraining(Aid):
    """``bc_pretrain_steps`` of behaviour cloning on the demonstrations, then
    ``critic_warmup_steps`` of critic-only updates, before RL; an interruption checkpoints
    ``pre_2_<bc>_<critic>``, the end ``pre_3_pretrained``."""

    name = "pretraining"

    @staticmethod
    def wanted(hp: Demonstrations) -> bool:
        return hp.bc_pretrain_steps > 0 or hp.critic_warmup_steps > 0

    def before_rl(self, model: Any, phase: str) -> str:
        if phase not in ("demonstrations", "pretraining"):
            return phase
        run, hp = self.run, self.hp
        assert run.demo_info is not None
        info = pretrain_from_demonstrations(
            model,
            hp.bc_pretrain_steps,
            hp.critic_warmup_steps,
            hp.batch_size,
            progress=run.demo_info.get("pretraining"),
            should_stop=lambda: run.stop_requested,
        )
        run.demo_info["pretraining"] = info
        if (info["bc_done"], info["critic_done"]) != (
            hp.bc_pretrain_steps,
            hp.critic_warmup_steps,
        ):
            name = f"pre_2_{info['bc_done']:09d}_{info['critic_done']:09d}"
            path = run.checkpoint(model, "pretraining", name)
            run.log(f"interrupted in the pretraining: checkpoint {path}; continue with --resume")
            raise KeyboardInterrupt
        run.log(f"pretrained from the demonstrations: {info}")
        run.checkpoint(model, "pretrained", "pre_3_pretrained")
        return "pretrained"


class BCRegularizer(Aid):
    """During RL, also descend ``bc_weight`` * MSE(actor, demonstrated action) (TD3+BC-style);
    its sampling generator is checkpointed with the run's."""

    name = "bc_regularizer"

    @staticmethod
    def wanted(hp: Demonstrations) -> bool:
        return hp.bc_weight > 0 and hp.demo_transitions > 0

    def install(self, model: Any) -> dict[str, Any]:
        rng = install_bc_regularizer(
            model, self.hp.demo_transitions, self.hp.bc_weight, self.run.seed
        )
        return {"bc": rng}


# The aids in the order the loop calls them (the demonstrations come before the cloning on them).
AIDS: tuple[type[Aid], ...] = (
    KinematicPretraining,
    Curriculum,
    DemonstrationSeeding,
    Pretraining,
    BCRegularizer,
)


def active_aids(run: Any) -> list[Aid]:
    """The aids ``run``'s settings turn on (none for an algorithm whose config has none)."""
    hp = run.train.hp
    if not isinstance(hp, Demonstrations):
        return []
    return [aid(run) for aid in AIDS if aid.wanted(hp)]
