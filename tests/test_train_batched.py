"""Training on batched worlds (``[train] n_envs`` > 1): SAC learns through SB3 on one SiegeVecEnv,
its checkpoints load and evaluate, updates per env step follow the config, the curriculum reaches
the worlds and ``--resume`` mid-episode is bit-exact (as tests/test_resume.py checks for 1 env)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch
from test_resume import assert_same_state, sigint_at_step  # tests/ is on sys.path

from siege_mj import algorithms
from siege_mj.config import TaskConfig, TrainConfig, config_to_toml, load_train_config
from siege_mj.training import checkpoints as checkpoint_module
from siege_mj.training import run as train_module
from siege_mj.training.resume_state import find_world_log
from siege_mj.training.run import TrainingRun, sb3_update_schedule

TINY = TrainConfig(
    algo="sac",
    total_steps=400,
    backend="kinematic",
    n_envs=8,
    buffer_size=4_000,
    learning_starts=80,
    batch_size=16,
    net_arch=(16, 16),
    eval_every_steps=200,
    eval_episodes=1,
    checkpoint_every_steps=100,
)
TASK = TaskConfig(observation="relative")
SEED = 7


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def quiet(*_args: Any) -> None:
    pass


def run(run_dir: Path, train: TrainConfig, resume: bool = False) -> Any:
    return TrainingRun(train, TASK, run_dir, seed=SEED, progress=False, log=quiet).run(resume)


def test_update_schedule_keeps_updates_per_env_step():
    for n_envs, train_freq, gradient_steps in [
        (1, 2, 1),
        (8, 2, 1),
        (3, 2, 1),
        (4, 1, 2),
        (2, 4, 1),
    ]:
        train = dataclasses.replace(
            TINY, n_envs=n_envs, train_freq=train_freq, gradient_steps=gradient_steps
        )
        vec_steps, updates = sb3_update_schedule(train)
        assert updates / (vec_steps * n_envs) == gradient_steps / train_freq
    assert sb3_update_schedule(dataclasses.replace(TINY, n_envs=1, train_freq=2)) == (2, 1)
    assert sb3_update_schedule(dataclasses.replace(TINY, n_envs=8, train_freq=2)) == (1, 4)


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_sac_trains_on_8_batched_worlds_from_the_cli(tmp_path, backend):
    from siege_mj.cli import main
    from siege_mj.envs.gym_env import SiegeEnv
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.evaluation.runner import evaluate

    steps = 400 if backend == "kinematic" else 240
    config = tmp_path / "c.toml"
    config.write_text(config_to_toml(dataclasses.replace(TINY, backend=backend), TASK))
    out = tmp_path / "run"
    argv = ["train", "sac", "--config", str(config), "--steps", str(steps), "--no-progress"]
    assert main([*argv, "--seed", str(SEED), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["num_timesteps"] == steps
    assert summary["sb3_schedule"] == {"n_envs": 8, "train_freq_vec_steps": 1, "gradient_steps": 4}
    assert "SB3 train_freq = 1" in (out / "config.toml").read_text()
    assert load_train_config(out / "config.toml")[0].n_envs == 8
    model = algorithms.get("sac").model_class().load(out / "final_model.zip", device="cpu")
    assert model.n_envs == 8 and (model.train_freq.frequency, model.gradient_steps) == (1, 4)
    assert model._n_updates == (steps - TINY.learning_starts) // 2  # 1 update per 2 env steps
    # SB3's episode statistics came through (VecMonitor's r/l), with the outcome in the CSV.
    rows = (out / f"monitor_{backend}_worlds.monitor.csv").read_text().splitlines()
    assert rows[1] == "r,l,t,outcome"
    assert all(row.split(",")[3] in ("captured", "collision", "too_far", "escaped", "timeout")
               for row in rows[2:])  # fmt: skip
    # the policy file loads without trust, acts like the zip and evaluates
    policy = resolve_policy(str(out / "final.policy.pt"), TASK)
    zipped = resolve_policy(str(out / "final_model.zip"), TASK, trust=True)
    obs = SiegeEnv("kinematic", task=TASK).reset(seed=0)[0]
    np.testing.assert_array_equal(policy.fn(obs), zipped.fn(obs))
    result = evaluate(policy, TASK, "kinematic", range(2), progress=False, policy_name="batched")
    assert len(result.per_episode) == 2


def test_curriculum_reaches_the_batched_worlds(tmp_path, monkeypatch):
    from siege_mj.training import aids

    monkeypatch.setattr(aids, "CURRICULUM_UPDATE_STEPS", 100)
    train = dataclasses.replace(
        TINY, n_envs=3, total_steps=330, curriculum_steps=200, eval_every_steps=10**6
    )
    seen: list[tuple[int, float]] = []
    original = train_module._callback_class

    def patched() -> type:
        cls = original()

        class Watching(cls):
            def _on_step(self) -> bool:
                result = super()._on_step()
                worlds = find_world_log(self.training_env).worlds
                seen.append((self.model.num_timesteps, worlds.config.capture.d_max_m))
                return result

        return Watching

    monkeypatch.setattr(train_module, "_callback_class", patched)
    run(tmp_path / "r", train)
    start, end = train.curriculum_start_d_max_m, TASK.capture.d_max_m
    by_step = dict(seen)  # 3 worlds: n = 3, 6, ..., 99, 102 passes 100
    assert by_step[99] == start
    assert by_step[102] == pytest.approx(end + (1 - 102 / 200) * (start - end)) == by_step[198]
    assert by_step[201] == end == by_step[330]  # the update that passes 200 sets the task's


# mid-episode before learning_starts (random actions); mid-episode in RL with the BC term on
@pytest.mark.parametrize("stop_at", [36, 172])
def test_resume_of_4_batched_worlds_mid_episode_is_bit_exact(tmp_path, monkeypatch, stop_at):
    train = dataclasses.replace(
        TINY,
        n_envs=4,
        total_steps=300,
        train_freq=8,  # a rollout of 2 vec steps: the stop waits for its end
        gradient_steps=4,
        demo_transitions=40,
        bc_weight=1.0,
        eval_every_steps=150,
    )
    reference = run(tmp_path / "reference", train)
    with monkeypatch.context() as patch:
        sigint_at_step(patch, stop_at)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "r", train)
    path, state = checkpoint_module.latest_valid_checkpoint(tmp_path / "r", quiet)
    assert state["num_timesteps"] == stop_at + 4 and path.name.startswith("step_")
    saved = checkpoint_module.load_run_state(path)["envs"]["worlds"]
    assert any(len(a) for a in saved["actions"])  # worlds were mid-episode
    resumed = run(tmp_path / "r", train, resume=True)
    assert_same_state(resumed, reference)
    csv = "monitor_kinematic_worlds.monitor.csv"

    def rows(folder: Path) -> list[list[str]]:  # without the wall-time column
        lines = (folder / csv).read_text().splitlines()[2:]
        return [[r.split(",")[i] for i in (0, 1, 3)] for r in lines]

    assert rows(tmp_path / "r") == rows(tmp_path / "reference") and rows(tmp_path / "r")


def test_resume_of_batched_mujoco_worlds_is_bit_exact(tmp_path, monkeypatch):
    train = dataclasses.replace(
        TINY, backend="mujoco", n_envs=4, total_steps=160, eval_every_steps=10**6
    )
    reference = run(tmp_path / "reference", train)
    with monkeypatch.context() as patch:
        sigint_at_step(patch, 116)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "r", train)
    assert_same_state(run(tmp_path / "r", train, resume=True), reference)


# mid-kinematic; at the kinematic phase's last step (checkpoint at the switch); mid-MuJoCo episode
# (train_freq 2 on 4 worlds: a rollout is one vec step, so the checkpoint is at the stop's step)
@pytest.mark.parametrize("stop_at", [56, 100, 116])
def test_resume_of_batched_worlds_across_the_kinematic_to_mujoco_switch(
    tmp_path, monkeypatch, stop_at
):
    train = dataclasses.replace(
        TINY,
        backend="mujoco",
        n_envs=4,
        total_steps=160,
        pretrain_kinematic_steps=100,
        eval_every_steps=10**6,
    )
    reference = run(tmp_path / "reference", train)
    with monkeypatch.context() as patch:
        sigint_at_step(patch, stop_at)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "r", train)
    state = checkpoint_module.latest_valid_checkpoint(tmp_path / "r", quiet)[1]
    assert (state["num_timesteps"], state["phase_index"]) == (stop_at, int(stop_at > 100))
    assert_same_state(run(tmp_path / "r", train, resume=True), reference)
    assert sorted(p.name for p in (tmp_path / "r").glob("monitor_*.csv")) == [
        "monitor_kinematic_worlds.monitor.csv",
        "monitor_mujoco_worlds.monitor.csv",
    ]
