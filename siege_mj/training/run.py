"""Training runs of the registered algorithms (:mod:`siege_mj.algorithms`) with stable-baselines3.

A run folder holds:

- ``config.toml``: the resolved ``[train]`` and ``[task]`` tables (a resumed run must match it);
- ``checkpoints/step_<N>/``: ``model.zip``, ``replay_buffer.pkl`` and ``state.json`` (counters, wall
  time, evaluation history, file checksums), written into a temporary folder and renamed, so a
  checkpoint is either complete or absent; the last two are kept;
- ``tb/``: TensorBoard scalars (SB3's rollout/train scalars plus ``eval/success_rate``, ...);
- ``monitor.csv``: every training episode's reward and length; ``eval_history.json``;
- ``best_model.zip`` (best periodic evaluation) and ``final_model.zip``.

Periodic evaluation uses seeds from ``eval_seed`` on (1,000,000 by default), disjoint from the
seeds 0..99 that reports and regression tests use, so checkpoint selection never sees the test set.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import time
from pathlib import Path
from typing import Any

from siege_mj import algorithms
from siege_mj.config import ConfigError, TaskConfig, TrainConfig, config_to_toml
from siege_mj.files import make_folder
from siege_mj.training.checkpoints import (
    CheckpointError,
    latest_valid_checkpoint,
    write_checkpoint,
)
from siege_mj.training.demonstrations import (
    add_demonstrations,
    install_bc_regularizer,
    pretrain_from_demonstrations,
)

CURRICULUM_UPDATE_STEPS = 1_000


def baseline_config_path(algo: str) -> Path:
    """``baselines/<algo>.toml`` of a source checkout (the hyperparameter file behind each checkpoint)."""
    path = algorithms.get(algo).baseline_config
    if path is None or not path.exists():
        raise ConfigError(
            f"{path or f'baselines/{algo}.toml'} not found: pass --config FILE.toml "
            "(baselines/ ships with the source tree)"
        )
    return path


# -- model construction ----------------------------------------------------------------------


def make_vec_env(train: TrainConfig, task: TaskConfig, seed: int, run_dir: Path | None) -> Any:
    """``n_envs`` Gymnasium siege envs in a DummyVecEnv (one process: the learner needs the other core)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from siege_mj.envs.gym_env import SiegeEnv

    def factory(rank: int) -> Any:
        def make() -> Any:
            env = SiegeEnv(train.backend, task=task)
            # One file per backend and env, appended to on --resume.
            monitor_file = (
                str(run_dir / f"monitor_{train.backend}_{rank}") if run_dir is not None else None
            )
            # SB3 writes the header only when it overrides, so override exactly when the file is new.
            is_new = monitor_file is None or not Path(monitor_file + ".monitor.csv").exists()
            env = Monitor(env, monitor_file, info_keywords=("outcome",), override_existing=is_new)
            env.reset(seed=seed + rank)
            return env

        return make

    vec_env = DummyVecEnv([factory(rank) for rank in range(train.n_envs)])
    vec_env.seed(seed)
    return vec_env


def build_model(
    train: TrainConfig, task: TaskConfig, vec_env: Any, seed: int, tensorboard_dir: Path | None
) -> Any:
    """A fresh SB3 model of ``train.algo`` for ``task``, built by its registry entry."""
    return algorithms.get(train.algo).build(train, task, vec_env, seed, tensorboard_dir)


# -- the run ---------------------------------------------------------------------------------


def _callback_class() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class RunCallback(BaseCallback):
        """Progress bar, periodic evaluation, best model and checkpoints."""

        def __init__(self, run: TrainingRun) -> None:
            super().__init__()
            self.run = run

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            self.bar = tqdm(
                total=self.run.train.total_steps,
                initial=self.model.num_timesteps,
                unit="step",
                desc=f"train {self.run.train.algo}",
                disable=None if self.run.progress else True,
                smoothing=0.05,
            )
            if (
                self.model.num_timesteps == 0
                and self.run.train.eval_every_steps < self.run.train.total_steps
            ):
                self.run.evaluate(
                    self.model, self.logger
                )  # the starting point (after any pretraining)

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            self.bar.update(n - self.bar.n)
            train = self.run.train
            if n - self.run.last_eval_step >= train.eval_every_steps:
                self.run.evaluate(self.model, self.logger)
            if n - self.run.last_checkpoint_step >= train.checkpoint_every_steps:
                self.run.checkpoint(self.model)
            if (
                train.curriculum_steps
                and n % CURRICULUM_UPDATE_STEPS == 0
                and n <= train.curriculum_steps
            ):
                capture = self.run.curriculum_task(n).capture
                self.training_env.env_method("set_capture", capture)
                self.logger.record("curriculum/d_max_m", capture.d_max_m)
                self.logger.record("curriculum/angle_tol_deg", capture.angle_tol_deg)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return RunCallback


class TrainingRun:
    """One run folder: fresh start or resume, learning, evaluation and checkpoints."""

    def __init__(
        self,
        train: TrainConfig,
        task: TaskConfig,
        run_dir: Path,
        seed: int,
        progress: bool = True,
        log: Any = print,
    ) -> None:
        try:
            algorithms.get(train.algo)
        except algorithms.UnknownAlgorithmError as err:
            raise ConfigError(f"train.algo: {err}") from None
        self.train, self.task, self.run_dir, self.seed = train, task, Path(run_dir), seed
        self.progress, self.log = progress, log
        self.eval_history: list[dict[str, Any]] = []
        self.best_success = -1.0
        self.last_eval_step = 0
        self.last_checkpoint_step = 0
        self.wall_s_before = 0.0
        self.demo_info: dict[str, Any] | None = None
        self._started = time.monotonic()

    def wall_s(self) -> float:
        return self.wall_s_before + time.monotonic() - self._started

    def _state(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "wall_s": self.wall_s(),
            "eval_history": self.eval_history,
            "best_success": self.best_success,
            "last_eval_step": self.last_eval_step,
            "demonstrations": self.demo_info,
        }

    def checkpoint(self, model: Any) -> Path:
        path = write_checkpoint(self.run_dir, model, self._state())
        self.last_checkpoint_step = int(model.num_timesteps)
        return path

    def evaluate(self, model: Any, logger: Any) -> dict[str, Any]:
        from siege_mj.evaluation.policies import SB3Policy
        from siege_mj.evaluation.runner import evaluate

        seeds = range(self.train.eval_seed, self.train.eval_seed + self.train.eval_episodes)
        result = evaluate(
            SB3Policy(model, self.task.vehicle),
            self.task,
            self.train.backend,
            seeds,
            progress=False,
            policy_name="training",
        )
        summary = result.summary
        point = {
            "step": int(model.num_timesteps),
            "wall_s": self.wall_s(),
            **{k: v for k, v in summary.items() if k != "per_episode"},
        }
        self.eval_history.append(point)
        self.last_eval_step = int(model.num_timesteps)
        for key in (
            "success_rate",
            "capture_time_s",
            "collision_rate",
            "escape_rate",
            "timeout_rate",
        ):
            if summary.get(key) is not None:
                logger.record(f"eval/{key}", summary[key])
        logger.dump(model.num_timesteps)
        (self.run_dir / "eval_history.json").write_text(json.dumps(self.eval_history, indent=1))
        if summary["success_rate"] > self.best_success:
            self.best_success = summary["success_rate"]
            tmp = self.run_dir / ".best_model.zip"
            model.save(tmp)
            os.replace(tmp, self.run_dir / "best_model.zip")
        self.log(
            f"step {point['step']}: eval success {summary['success_rate']:.0%} "
            f"(best {self.best_success:.0%}), wall {point['wall_s'] / 60:.1f} min"
        )
        return point

    def _check_config(self) -> None:
        path = self.run_dir / "config.toml"
        text = config_to_toml(self.train, self.task)
        if path.exists():
            if path.read_text() != text:
                raise ConfigError(
                    f"{path} differs from this run's configuration; resume with the same --config "
                    "(and --steps), or use a new --out folder"
                )
        else:
            path.write_text(text)

    def phases(self) -> list[tuple[str, int]]:
        """(backend, end step) of each training phase: kinematic pre-training, then the task backend."""
        pretrain = min(self.train.pretrain_kinematic_steps, self.train.total_steps)
        phases = [("kinematic", pretrain)] if pretrain else []
        return [*phases, (self.train.backend, self.train.total_steps)]

    def curriculum_task(self, step: int) -> TaskConfig:
        """The task at ``step``: the capture band and angle tolerance shrink linearly to the task's."""
        steps = self.train.curriculum_steps
        if steps <= 0 or step >= steps:
            return self.task
        capture = self.task.capture
        left = 1.0 - step / steps
        return dataclasses.replace(
            self.task,
            capture=dataclasses.replace(
                capture,
                d_max_m=capture.d_max_m
                + left * (self.train.curriculum_start_d_max_m - capture.d_max_m),
                angle_tol_deg=capture.angle_tol_deg
                + left * (self.train.curriculum_start_angle_tol_deg - capture.angle_tol_deg),
            ),
        )

    def _learn(self, model: Any, steps: int, reset: bool) -> None:
        callback = _callback_class()(self)
        previous = signal.signal(signal.SIGTERM, signal.default_int_handler)
        try:
            model.learn(
                total_timesteps=steps,
                callback=callback,
                reset_num_timesteps=reset,
                tb_log_name="run",
                log_interval=10,
            )
        except KeyboardInterrupt:
            path = self.checkpoint(model)
            self.log(
                f"interrupted at step {model.num_timesteps}: checkpoint {path}; continue with --resume"
            )
            raise
        finally:
            signal.signal(signal.SIGTERM, previous)

    def run(self, resume: bool) -> Any:
        """Train to ``total_steps``; returns the model. Ctrl-C writes a checkpoint first."""
        import torch

        torch.set_num_threads(self.train.torch_threads)
        make_folder(self.run_dir)
        found = latest_valid_checkpoint(self.run_dir, self.log) if resume else None
        if resume and found is None:
            raise CheckpointError(
                f"--resume: no valid checkpoint under {self.run_dir / 'checkpoints'}"
            )
        if not resume and any((self.run_dir / "checkpoints").glob("step_*")):
            raise ConfigError(
                f"{self.run_dir} already holds a run; pass --resume to continue it or choose a new --out"
            )
        self._check_config()
        phases = self.phases()
        start = int(found[1]["num_timesteps"]) if found else 0
        backend, _ = next((b, end) for b, end in phases if end > start or end == phases[-1][1])
        vec_env = make_vec_env(
            dataclasses.replace(self.train, backend=backend),
            self.curriculum_task(start),
            self.seed,
            self.run_dir,
        )
        if found is None:
            model = build_model(self.train, self.task, vec_env, self.seed, self.run_dir / "tb")
            if self.train.demo_transitions:
                self.demo_info = add_demonstrations(
                    model,
                    dataclasses.replace(self.train, backend=backend),
                    self.curriculum_task(0),
                    self.train.demo_transitions,
                    self.seed,
                )
                self.log(
                    f"replay buffer seeded with {self.demo_info['transitions']} demonstration transitions "
                    f"({self.demo_info['episode_outcomes']})"
                )
                if self.train.bc_pretrain_steps or self.train.critic_warmup_steps:
                    self.demo_info["pretraining"] = pretrain_from_demonstrations(
                        model,
                        self.train.bc_pretrain_steps,
                        self.train.critic_warmup_steps,
                        self.train.batch_size,
                    )
                    self.log(f"pretrained from the demonstrations: {self.demo_info['pretraining']}")
            reset = True
        else:
            path, state = found
            model = (
                algorithms.get(self.train.algo)
                .model_class()
                .load(
                    path / "model.zip",
                    env=vec_env,
                    device="cpu",
                    tensorboard_log=str(self.run_dir / "tb"),
                )
            )
            model.load_replay_buffer(path / "replay_buffer.pkl")
            self.eval_history = state["eval_history"]
            self.best_success = state["best_success"]
            self.last_eval_step = state["last_eval_step"]
            self.wall_s_before = state["wall_s"]
            self.demo_info = state.get("demonstrations")
            self.last_checkpoint_step = int(model.num_timesteps)
            self.log(f"resumed from {path} at step {model.num_timesteps}")
            reset = False
        if self.train.bc_weight > 0 and self.train.demo_transitions:
            install_bc_regularizer(
                model, self.train.demo_transitions, self.train.bc_weight, self.seed
            )
        for phase_backend, end in phases:
            remaining = end - int(model.num_timesteps)
            if remaining <= 0:
                continue
            if phase_backend != backend:
                backend = phase_backend
                self.log(
                    f"step {model.num_timesteps}: switching the training env to the {backend} backend"
                )
                model.set_env(
                    make_vec_env(
                        dataclasses.replace(self.train, backend=backend),
                        self.curriculum_task(int(model.num_timesteps)),
                        self.seed + int(model.num_timesteps),
                        self.run_dir,
                    )
                )
            self._learn(model, remaining, reset)
            reset = False
        self.checkpoint(model)
        tmp = self.run_dir / ".final_model.zip"
        model.save(tmp)
        os.replace(tmp, self.run_dir / "final_model.zip")
        summary = {
            "algo": self.train.algo,
            "num_timesteps": int(model.num_timesteps),
            "wall_s": self.wall_s(),
            "best_eval_success": self.best_success,
            "seed": self.seed,
        }
        (self.run_dir / "summary.json").write_text(json.dumps(summary, indent=1))
        self.log(
            f"done: {summary['num_timesteps']} steps in {summary['wall_s'] / 60:.1f} min -> {self.run_dir}"
        )
        return model
