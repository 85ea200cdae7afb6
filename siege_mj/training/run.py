"""Training runs of the registered algorithms (:mod:`siege_mj.algorithms`) with stable-baselines3.

A run folder holds:

- ``config.toml``: the resolved ``[train]`` and ``[task]`` tables (a resumed run must match it);
- ``checkpoints/``: ``pre_1_demonstrations``, ``pre_2_...`` (an interrupted pretraining),
  ``pre_3_pretrained``, then ``step_<N>``, each with ``model.zip``, ``replay_buffer.pkl``,
  ``run_state.pkl`` (random generators, the envs' running episodes) and ``state.json`` (counters,
  wall time, evaluation history, monitor row counts, checksums), written into a temporary folder
  and renamed, so a checkpoint is either complete or absent; the last two valid ones are kept;
- ``tb/``: TensorBoard scalars (SB3's rollout/train scalars plus ``eval/success_rate``, ...);
- ``monitor_<backend>_<k>.monitor.csv`` (``n_envs`` = 1) or ``monitor_<backend>_worlds.monitor.csv``
  (``n_envs`` > 1, all worlds): every training episode's reward, length and outcome;
  ``eval_history.json``;
- ``best_model.zip`` (best periodic evaluation) and ``final_model.zip``, each also written as a
  policy-only file (``best.policy.pt``/``final.policy.pt`` with its ``.policy.json``: the actor's
  weights and a JSON description, loaded without unpickling, so it can be shared and evaluated
  without ``--trust-checkpoint``).

Ctrl-C or SIGTERM asks the run to stop at the next point a checkpoint reproduces exactly (the start
of an SB3 rollout, an update of the pretraining; the demonstrations are simply redone), so a
resumed run equals the uninterrupted one bit for bit; a second one aborts without a checkpoint.

With ``n_envs`` > 1 the run steps one :func:`~siege_mj.envs.vector.SiegeVecEnv` of ``n_envs``
batched worlds; ``[train] train_freq`` and ``gradient_steps`` keep their meaning per env step
(:func:`sb3_update_schedule`; docs/decisions.md, "Training on batched worlds").

Periodic evaluation uses seeds from ``eval_seed`` on (1,000,000 by default), disjoint from the
seeds 0..99 that reports and regression tests use, so checkpoint selection never sees the test set.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from siege_mj import algorithms
from siege_mj.config import ConfigError, TaskConfig, TrainConfig, config_to_toml
from siege_mj.files import folder_lock, make_folder, sha256_file
from siege_mj.training.aids import active_aids
from siege_mj.training.checkpoints import (
    CheckpointError,
    checkpoint_folders,
    latest_valid_checkpoint,
    load_run_state,
    verify_checkpoint,
    write_checkpoint,
)
from siege_mj.training.resume_state import (
    EpisodeLog,
    WorldLog,
    monitor_rows,
    restore_envs,
    restore_rngs,
    snapshot_envs,
    snapshot_rngs,
)

# What a run writes besides its checkpoints; a fresh start removes an abandoned attempt's.
OUTPUT_FILES = (
    "best_model.zip",
    "best.policy.pt",
    "best.policy.json",
    "final_model.zip",
    "final.policy.pt",
    "final.policy.json",
)
# SB3's state between two iterations of learn(): the observation it acts on next, and so on
SB3_ROLLOUT_STATE = ("_last_obs", "_last_episode_starts", "_last_original_obs")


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


def sb3_update_schedule(train: TrainConfig) -> tuple[int, int]:
    """SB3's (``train_freq``, ``gradient_steps``) for ``train``: SB3 counts both per *vec-env* step
    (``n_envs`` env steps), ``[train]`` per env step, so that a config learns as many updates per
    env step whatever ``n_envs`` is: every ``train_freq / g`` vec steps, ``gradient_steps * n_envs
    / g`` updates, with g = gcd(train_freq, n_envs) (n_envs = 1: the config's values)."""
    common = math.gcd(train.hp.train_freq, train.n_envs)
    return train.hp.train_freq // common, train.hp.gradient_steps * (train.n_envs // common)


def make_vec_env(train: TrainConfig, task: TaskConfig, seed: int, run_dir: Path | None) -> Any:
    """The training env: ``n_envs`` = 1, one Gymnasium siege env in a DummyVecEnv (the shipped
    runs); more, :func:`make_batched_vec_env`."""
    if train.n_envs > 1:
        return make_batched_vec_env(train, task, seed, run_dir)
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from siege_mj.envs.gym_env import SiegeEnv

    def factory(rank: int) -> Any:
        def make() -> Any:
            env = EpisodeLog(SiegeEnv(train.backend, task=task))  # replayable on --resume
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


def make_batched_vec_env(
    train: TrainConfig, task: TaskConfig, seed: int, run_dir: Path | None
) -> Any:
    """``VecMonitor(WorldLog(SiegeVecEnv))``: ``n_envs`` batched worlds (world w's first episode is
    scenario seed + w, as env w's is in a DummyVecEnv), replayable on --resume, one monitor CSV."""
    from stable_baselines3.common.monitor import ResultsWriter
    from stable_baselines3.common.vec_env import VecMonitor

    from siege_mj.envs.vector import SiegeVecEnv

    # MuJoCo threads = the learner's torch threads: SB3 alternates simulating and learning, so the
    # run never uses more cores than torch_threads (1 on the shared 2-core machine), and 2 threads
    # gave only ~13 % more env steps/s at 8 worlds (docs/decisions.md).
    worlds = SiegeVecEnv(
        train.n_envs,
        train.backend,
        task,
        nthread=train.torch_threads,
        seed=seed,
        info_format="rich",  # the monitor's outcome column holds names
    )
    vec_env = VecMonitor(WorldLog(worlds), None, info_keywords=("outcome",))
    if run_dir is not None:
        # VecMonitor always truncates its file; appending on --resume needs our own writer.
        monitor_file = run_dir / f"monitor_{train.backend}_worlds.monitor.csv"
        vec_env.results_writer = ResultsWriter(
            str(monitor_file),
            header={"t_start": vec_env.t_start, "env_id": f"SiegeVecEnv({train.n_envs})"},
            extra_keys=("outcome",),
            override_existing=not monitor_file.exists(),
        )
    vec_env.seed(seed)
    return vec_env


def build_model(
    train: TrainConfig, task: TaskConfig, vec_env: Any, seed: int, tensorboard_dir: Path | None
) -> Any:
    """A fresh SB3 model of ``train.algo`` for ``task``, built by its registry entry (with
    :func:`sb3_update_schedule`'s train_freq and gradient_steps)."""
    train_freq, gradient_steps = sb3_update_schedule(train)
    sb3_train = dataclasses.replace(train, train_freq=train_freq, gradient_steps=gradient_steps)
    return algorithms.get(train.algo).build(sb3_train, task, vec_env, seed, tensorboard_dir)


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
                and not any(p["step"] == 0 for p in self.run.eval_history)  # not again on resume
            ):
                self.run.evaluate(
                    self.model, self.logger
                )  # the starting point (after any pretraining)

        def _on_rollout_start(self) -> None:
            # Between two SB3 iterations: every transition is stored and every update done, the
            # one point inside learn() that a checkpoint reproduces exactly.
            n = self.model.num_timesteps
            if self.run.stop_requested:
                path = self.run.checkpoint(self.model)
                self.bar.close()
                self.run.log(f"interrupted at step {n}: checkpoint {path}; continue with --resume")
                raise KeyboardInterrupt
            if n - self.run.last_checkpoint_step >= self.run.train.checkpoint_every_steps:
                self.run.checkpoint(self.model)

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            self.bar.update(n - self.bar.n)
            if n - self.run.last_eval_step >= self.run.train.eval_every_steps:
                self.run.evaluate(self.model, self.logger)
            for aid in self.run.aids:
                aid.on_step(self, n)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return RunCallback


LOOPS: dict[str, type[TrainingRun]] = {}  # an Algorithm's ``loop`` name -> its run class


def training_loop(name: str) -> Callable[[type[TrainingRun]], type[TrainingRun]]:
    """Register the decorated run class as the training loop ``name`` (what an algorithm's
    ``loop`` names; :func:`siege_mj.training.registry.run_class` looks it up)."""

    def register(cls: type[TrainingRun]) -> type[TrainingRun]:
        if name in LOOPS:
            raise ValueError(f"a training loop named {name!r} is already registered")
        LOOPS[name] = cls
        return cls

    return register


@training_loop("off_policy")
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
        self.train, self.task, self.run_dir, self.seed = train, task, Path(run_dir), seed
        self.progress, self.log = progress, log
        self.eval_history: list[dict[str, Any]] = []
        self.best_success = -1.0
        self.last_eval_step = 0
        self.last_checkpoint_step = 0
        self.wall_s_before = 0.0
        self.demo_info: dict[str, Any] | None = None
        self.stop_requested = False
        # the step whose curriculum task the training envs hold (set at creation and each update)
        self.env_task_step = 0
        self.phase_index = 0  # index into phases() of the training envs' backend
        self.monitor_rows: dict[str, int] = {}  # episodes of each monitor CSV in this timeline
        self.aid_rngs: dict[str, Any] = {}  # the aids' random generators, checkpointed
        self.aids = active_aids(self)  # the learning aids the settings turn on
        self._started = time.monotonic()

    def wall_s(self) -> float:
        return self.wall_s_before + time.monotonic() - self._started

    def _state(self, phase: str) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "phase": phase,
            "wall_s": self.wall_s(),
            "eval_history": self.eval_history,
            "best_success": self.best_success,
            "last_eval_step": self.last_eval_step,
            "demonstrations": self.demo_info,
            "env_task_step": self.env_task_step,
            "phase_index": self.phase_index,
            "monitor_rows": self.monitor_rows,
        }

    def _generators(self) -> dict[str, Any]:
        return self.aid_rngs

    def checkpoint(self, model: Any, phase: str = "rl", name: str | None = None) -> Path:
        """Write a checkpoint of ``phase``; in RL (between two SB3 iterations) with the envs."""
        vec_env = model.get_env()
        self.monitor_rows.update(monitor_rows(vec_env))
        run_state = {
            "phase": phase,
            "rngs": snapshot_rngs(model, self._generators()),
            "envs": snapshot_envs(vec_env) if phase == "rl" else None,
            # SB3's load() drops these (its force_reset) to reset the envs; an exact resume keeps them
            "sb3": {name: getattr(model, name, None) for name in SB3_ROLLOUT_STATE},
        }
        path = write_checkpoint(self.run_dir, model, self._state(phase), name, run_state)
        self.last_checkpoint_step = int(model.num_timesteps)
        return path

    def _export_policy(self, model: Any, name: str) -> None:
        """``NAME.policy.pt`` + ``.policy.json`` beside ``NAME_model.zip``, which it came from."""
        from siege_mj.algorithms.policy_file import save_policy_file, zip_policy_sha256

        model_zip = self.run_dir / f"{name}_model.zip"
        source = {
            "file": model_zip.name,
            "sha256": sha256_file(model_zip),
            "policy_pth_sha256": zip_policy_sha256(model_zip),
        }
        command = (
            f"siege-mj train {self.train.algo} --seed {self.seed} (step {model.num_timesteps})"
        )
        save_policy_file(
            model, self.train, self.task, self.run_dir / f"{name}.policy.pt", source, command
        )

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
        keys = ("success_rate", "capture_time_s", "collision_rate", "escape_rate", "timeout_rate")
        self.record_evaluation(model, logger, point, {k: summary.get(k) for k in keys})
        self.log(
            f"step {point['step']}: eval success {summary['success_rate']:.0%} "
            f"(best {self.best_success:.0%}), wall {point['wall_s'] / 60:.1f} min"
        )
        return point

    def record_evaluation(
        self, model: Any, logger: Any, point: dict[str, Any], scalars: dict[str, Any]
    ) -> None:
        """Keep an evaluation ``point`` (its ``success_rate`` picks the best model): the history
        file, TensorBoard's ``eval/`` scalars (None: not recorded), and the best model's files."""
        self.eval_history.append(point)
        self.last_eval_step = int(model.num_timesteps)
        for key, value in scalars.items():
            if value is not None:
                logger.record(f"eval/{key}", value)
        logger.dump(model.num_timesteps)
        (self.run_dir / "eval_history.json").write_text(json.dumps(self.eval_history, indent=1))
        if point["success_rate"] > self.best_success:
            self.best_success = point["success_rate"]
            tmp = self.run_dir / ".best_model.zip"
            model.save(tmp)
            os.replace(tmp, self.run_dir / "best_model.zip")
            self._export_policy(model, "best")

    def _check_config(self, found: tuple[Path, dict[str, Any]] | None) -> None:
        """config.toml must match on resume, except ``total_steps`` (a larger one extends the
        run) and ``checkpoint_every_steps``; without a checkpoint the folder is free to reuse."""
        from siege_mj.config import load_train_config

        path = self.run_dir / "config.toml"
        text = config_to_toml(self.train, self.task)
        if (
            self.train.n_envs > 1 and type(self) is TrainingRun
        ):  # a comment: what SB3 was given (load_train_config ignores it)
            train_freq, gradient_steps = sb3_update_schedule(self.train)
            text += (
                f"\n# n_envs = {self.train.n_envs} batched worlds: SB3 train_freq = {train_freq} "
                f"vec-env step(s) ({train_freq * self.train.n_envs} env steps), gradient_steps = "
                f"{gradient_steps}\n# (train_freq/gradient_steps above are per env step: "
                "docs/decisions.md, 'Training on batched worlds')\n"
            )
        if found is not None and path.exists():
            old_train, old_task = load_train_config(path)
            same = dataclasses.replace(
                self.train,
                total_steps=old_train.total_steps,
                checkpoint_every_steps=old_train.checkpoint_every_steps,
            )
            if config_to_toml(same, self.task) != config_to_toml(old_train, old_task):
                raise ConfigError(
                    f"{path} differs from this run's configuration; resume with the same --config "
                    "(--steps may grow), or use a new --out folder"
                )
            step = int(found[1]["num_timesteps"])
            if self.train.total_steps < step:
                raise ConfigError(
                    f"{found[0]} is at step {step}: --steps {self.train.total_steps} is below it"
                )
        path.write_text(text)

    def phases(self) -> list[tuple[str, int]]:
        """(backend, end step) of each training phase: the task backend's, after any an aid adds
        (kinematic pre-training)."""
        phases = [(self.train.backend, self.train.total_steps)]
        for aid in self.aids:
            phases = aid.phases(phases)
        return phases

    def task_at(self, step: int) -> TaskConfig:
        """The task the training envs hold at ``step`` (the curriculum's, if on)."""
        task = self.task
        for aid in self.aids:
            task = aid.task_at(task, step)
        return task

    def _learn(self, model: Any, steps: int, reset: bool) -> None:
        callback = _callback_class()(self)
        try:
            model.learn(
                total_timesteps=steps,
                callback=callback,
                reset_num_timesteps=reset,
                tb_log_name="run",
                log_interval=10,
            )
        except KeyboardInterrupt:
            if not self.stop_requested:  # not through the handler (a second Ctrl-C)
                self.log(
                    f"aborted at step {model.num_timesteps} without a checkpoint; --resume "
                    "continues from the newest one"
                )
            raise

    def _on_signal(self, signum: int, frame: Any) -> None:
        if self.stop_requested:
            raise KeyboardInterrupt
        self.stop_requested = True
        self.log(
            f"{signal.Signals(signum).name}: stopping at the next checkpointable point "
            "(again to abort without a checkpoint)"
        )

    def run(self, resume: bool) -> Any:
        """Train to ``total_steps``; returns the model. Ctrl-C or SIGTERM stops at the next point
        a checkpoint reproduces exactly, writes it and raises ``KeyboardInterrupt``."""
        import torch

        torch.set_num_threads(self.train.torch_threads)
        make_folder(self.run_dir)
        # run.lock: a second train into the same --out stops here instead of replacing this one
        with folder_lock(self.run_dir, "another siege-mj train", self.log):
            return self._run_locked(resume)

    def _run_locked(self, resume: bool) -> Any:
        folders = checkpoint_folders(self.run_dir)
        found = None
        if resume:
            found = latest_valid_checkpoint(self.run_dir, self.log)
            if found is None and folders:
                reasons = []
                for folder in folders:
                    try:
                        verify_checkpoint(folder)
                    except CheckpointError as err:
                        reasons.append(str(err))
                raise CheckpointError(
                    f"--resume: no valid checkpoint under {self.run_dir / 'checkpoints'}: "
                    + "; ".join(reasons)
                )
            if found is None and not (self.run_dir / "config.toml").exists():
                raise CheckpointError(
                    f"--resume: no valid checkpoint under {self.run_dir / 'checkpoints'}"
                )
            if found is None:
                self.log(
                    f"--resume: {self.run_dir} has no checkpoint yet: starting from the beginning"
                )
        elif folders:
            raise ConfigError(
                f"{self.run_dir} already holds a run; pass --resume to continue it or choose a new --out"
            )
        self._check_config(found)
        handlers = {}
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                handlers[signum] = signal.signal(signum, self._on_signal)
        try:
            return self._run(found)
        finally:
            for signum, handler in handlers.items():
                signal.signal(signum, handler)

    def _truncate_monitors(self) -> None:
        """Keep each monitor CSV's comment and header lines plus this timeline's episodes."""
        for file in self.run_dir.glob("monitor_*.monitor.csv"):
            if file.name not in self.monitor_rows:
                file.unlink()
                continue
            lines = file.read_text().splitlines(keepends=True)
            file.write_text("".join(lines[: 2 + self.monitor_rows[file.name]]))

    def _tensorboard_logger(self, step: int) -> Any:
        """SB3's TensorBoard logger on ``tb/run_1``; over an earlier attempt's events it purges
        those at ``step`` and after, so the scalars hold one timeline with no step going back."""
        from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat
        from torch.utils.tensorboard import SummaryWriter

        folder = self.run_dir / "tb" / "run_1"
        purge_step = step if folder.exists() else None

        class Output(TensorBoardOutputFormat):
            def __init__(self) -> None:
                self.writer = SummaryWriter(log_dir=str(folder), purge_step=purge_step)
                self._is_closed = False

        return Logger(folder=str(folder), output_formats=[Output()])

    def _make_env(self, phase_index: int, env_seed: int) -> Any:
        backend = self.phases()[phase_index][0]
        self.phase_index = phase_index
        return make_vec_env(
            dataclasses.replace(self.train, backend=backend),
            self.task_at(self.env_task_step),
            env_seed,
            self.run_dir,
        )

    def _load(self, path: Path, state: dict[str, Any], vec_env: Any) -> Any:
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
        if hasattr(model, "load_replay_buffer"):  # off-policy; PPO (team_ppo) keeps none
            model.load_replay_buffer(path / "replay_buffer.pkl")
        self.eval_history = state["eval_history"]
        self.best_success = state["best_success"]
        self.last_eval_step = state["last_eval_step"]
        self.wall_s_before = state["wall_s"]
        self.demo_info = state.get("demonstrations")
        self.last_checkpoint_step = int(model.num_timesteps)
        (self.run_dir / "eval_history.json").write_text(json.dumps(self.eval_history, indent=1))
        self.log(f"resumed from {path} at step {model.num_timesteps}")
        return model

    def _run(self, found: tuple[Path, dict[str, Any]] | None) -> Any:
        phases = self.phases()
        start, phase, run_state = 0, "start", None
        if found is None:  # a fresh timeline: an abandoned attempt's outputs go
            for name in (*OUTPUT_FILES, "eval_history.json", "summary.json"):
                (self.run_dir / name).unlink(missing_ok=True)
        else:
            path, state = found
            start = int(state["num_timesteps"])
            run_state = load_run_state(path)
            phase = state.get("phase", "rl")
            self.monitor_rows = dict(state.get("monitor_rows", {}))
            self.env_task_step = int(state.get("env_task_step", start))
            if run_state is None:
                self.log(f"warning: {path} has no run_state.pkl: this resume is not bit-exact")
        self._truncate_monitors()
        index = next((i for i, (_, end) in enumerate(phases) if end > start), len(phases) - 1)
        saved_index = found[1].get("phase_index", index) if found else 0
        at_switch = phase == "rl" and index != saved_index  # stopped just before the switch
        if at_switch:
            self.env_task_step = start
        vec_env = self._make_env(index, self.seed + start if at_switch else self.seed)
        if found is None:
            model = build_model(self.train, self.task, vec_env, self.seed, self.run_dir / "tb")
        else:
            model = self._load(found[0], found[1], vec_env)
            if at_switch:  # SB3's load seeded the envs with the run's seed; the switch does not
                vec_env.seed(self.seed + start)
            if run_state is not None and phase != "rl":
                restore_rngs(model, {}, run_state["rngs"])
        for aid in self.aids:  # demonstrations and pretraining, each checkpointed
            phase = aid.before_rl(model, phase)
        for aid in self.aids:
            self.aid_rngs.update(aid.install(model))
        if phase == "rl" and run_state is not None:
            if at_switch:
                model._last_obs = None  # as set_env leaves it: learn() resets the new envs
            else:
                for name, value in run_state["sb3"].items():
                    setattr(model, name, value)
                restore_envs(vec_env, run_state["envs"], model._last_obs)
            restore_rngs(model, self._generators(), run_state["rngs"])
        model.set_logger(self._tensorboard_logger(start))
        reset = phase != "rl"
        for i, (phase_backend, end) in enumerate(phases):
            remaining = end - int(model.num_timesteps)
            if remaining <= 0:
                continue
            if i != self.phase_index:
                self.log(
                    f"step {model.num_timesteps}: switching the training env to the "
                    f"{phase_backend} backend"
                )
                self.env_task_step = int(model.num_timesteps)
                # the old env's episodes stay in the timeline even without a checkpoint in its phase
                self.monitor_rows.update(monitor_rows(model.get_env()))
                model.set_env(self._make_env(i, self.seed + int(model.num_timesteps)))
            self._learn(model, remaining, reset)
            reset = False
            if self.stop_requested and int(model.num_timesteps) < phases[-1][1]:
                path = self.checkpoint(model)
                self.log(
                    f"interrupted at step {model.num_timesteps}: checkpoint {path}; "
                    "continue with --resume"
                )
                raise KeyboardInterrupt
        self.checkpoint(model)
        tmp = self.run_dir / ".final_model.zip"
        model.save(tmp)
        os.replace(tmp, self.run_dir / "final_model.zip")
        self._export_policy(model, "final")
        summary = {
            "algo": self.train.algo,
            "num_timesteps": int(model.num_timesteps),
            "wall_s": self.wall_s(),
            "best_eval_success": self.best_success,
            "seed": self.seed,
        }
        if self.train.n_envs > 1:
            train_freq, gradient_steps = sb3_update_schedule(self.train)
            summary["sb3_schedule"] = {
                "n_envs": self.train.n_envs,
                "train_freq_vec_steps": train_freq,
                "gradient_steps": gradient_steps,
            }
        (self.run_dir / "summary.json").write_text(json.dumps(summary, indent=1))
        self.log(
            f"done: {summary['num_timesteps']} steps in {summary['wall_s'] / 60:.1f} min -> {self.run_dir}"
        )
        return model
