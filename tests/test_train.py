"""Training runs: checkpoints are atomic and verified, --resume continues counters, TB scalars exist."""

from __future__ import annotations

import dataclasses
import json
import re
import signal
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from siege_mj import algorithms
from siege_mj.config import ConfigError, TaskConfig, TrainConfig, config_to_toml, load_train_config
from siege_mj.envs.gym_env import SiegeEnv
from siege_mj.evaluation.policies import resolve_policy
from siege_mj.training import checkpoints as checkpoint_module
from siege_mj.training import demonstrations
from siege_mj.training import run as train_module
from siege_mj.training.registry import is_team_algorithm
from siege_mj.training.run import TrainingRun

TINY = TrainConfig(
    algo="attn_sac",
    total_steps=400,
    backend="kinematic",
    learning_starts=50,
    batch_size=32,
    eval_every_steps=200,
    eval_episodes=2,
    checkpoint_every_steps=100,
)
TASK = TaskConfig(observation="paper_bearing")


def quiet(*_args):
    pass


def run(run_dir: Path, config: TrainConfig = TINY, resume: bool = False):
    return TrainingRun(config, TASK, run_dir, seed=3, progress=False, log=quiet).run(resume=resume)


def interrupt_at(monkeypatch, step: int) -> None:
    original = train_module._callback_class

    def patched():
        cls = original()

        class Interrupting(cls):
            def _on_step(self):
                if self.model.num_timesteps == step:
                    signal.raise_signal(signal.SIGINT)  # Ctrl-C: the run stops at a safe point
                return super()._on_step()

        return Interrupting

    monkeypatch.setattr(train_module, "_callback_class", patched)


# The algorithms trained on whole-team envs with SB3 policy files (the team algorithms, which
# have their own run class, are tested in tests/test_team_rl.py).
SINGLE_POLICY = [name for name in algorithms.names() if not is_team_algorithm(name)]


@pytest.mark.parametrize("algo", SINGLE_POLICY)
def test_uninterrupted_run_reaches_its_budget(tmp_path, algo):
    config = dataclasses.replace(TINY, algo=algo, total_steps=200)
    model = run(tmp_path / algo, config)
    assert model.num_timesteps == 200
    summary = json.loads((tmp_path / algo / "summary.json").read_text())
    assert summary["num_timesteps"] == 200 and (tmp_path / algo / "final_model.zip").exists()


@pytest.mark.parametrize("algo", SINGLE_POLICY)
def test_run_writes_policy_only_files_that_act_like_its_models(tmp_path, algo):
    """best.policy.pt / final.policy.pt load without trust and act exactly as the zips do."""
    config = dataclasses.replace(TINY, algo=algo, total_steps=200)
    run(tmp_path / algo, config)
    env = SiegeEnv("kinematic", task=TASK)
    observations = [env.reset(seed=seed)[0] for seed in range(4)]
    for name in ("best", "final"):
        policy_only = resolve_policy(str(tmp_path / algo / f"{name}.policy.pt"), TASK)
        zipped = resolve_policy(str(tmp_path / algo / f"{name}_model.zip"), TASK, trust=True)
        for obs in observations:
            np.testing.assert_array_equal(policy_only.fn(obs), zipped.fn(obs))


def test_interrupted_then_resumed_run_ends_like_an_uninterrupted_one(tmp_path, monkeypatch):
    reference = run(tmp_path / "straight")
    with monkeypatch.context() as patch:
        interrupt_at(patch, 250)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "broken")
    state = json.loads(
        sorted((tmp_path / "broken" / "checkpoints").glob("step_*"))[-1]
        .joinpath("state.json")
        .read_text()
    )
    assert state["num_timesteps"] == 250  # the interrupt wrote a checkpoint at the step it stopped
    resumed = run(tmp_path / "broken", resume=True)
    assert resumed.num_timesteps == reference.num_timesteps == TINY.total_steps
    history = json.loads((tmp_path / "broken" / "eval_history.json").read_text())
    assert [p["step"] for p in history] == [0, 200, 400]  # the schedule continued, not restarted
    from siege_mj.reporting.plots import load_run_curve

    # The monitor file was appended to on resume and still reads as one curve.
    monitor = (tmp_path / "broken" / "monitor_kinematic_0.monitor.csv").read_text()
    assert monitor.count("r,l,t") == 1
    curve = load_run_curve(tmp_path / "broken")
    assert curve["episode_reward"] and curve["steps"] == [0, 200, 400]


def test_corrupt_latest_checkpoint_falls_back_to_the_previous(tmp_path):
    run(tmp_path / "r")
    checkpoints = sorted((tmp_path / "r" / "checkpoints").glob("step_*"))
    assert len(checkpoints) == 2
    model_zip = checkpoints[-1] / "model.zip"
    model_zip.write_bytes(model_zip.read_bytes()[:100])  # truncated
    messages = []
    found = checkpoint_module.latest_valid_checkpoint(tmp_path / "r", messages.append)
    assert found is not None and found[0] == checkpoints[0]
    assert "truncated or corrupt" in messages[0] and str(checkpoints[-1].name) in messages[0]


def test_resume_without_checkpoint_and_fresh_start_over_a_run_are_errors(tmp_path):
    with pytest.raises(checkpoint_module.CheckpointError, match="no valid checkpoint"):
        run(tmp_path / "empty", resume=True)
    run(tmp_path / "r", dataclasses.replace(TINY, total_steps=100))
    with pytest.raises(ConfigError, match="--resume"):
        run(tmp_path / "r", dataclasses.replace(TINY, total_steps=100))
    with pytest.raises(ConfigError, match="differs"):  # a larger total alone would extend it
        run(tmp_path / "r", dataclasses.replace(TINY, total_steps=300, batch_size=64), resume=True)


def test_tensorboard_has_episode_reward_and_eval_success(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run(tmp_path / "r", dataclasses.replace(TINY, total_steps=400, eval_every_steps=100))
    event_dir = next((tmp_path / "r" / "tb").iterdir())
    accumulator = EventAccumulator(str(event_dir))
    accumulator.Reload()
    tags = set(accumulator.Tags()["scalars"])
    assert "eval/success_rate" in tags
    assert "rollout/ep_rew_mean" in tags


def test_config_toml_round_trip_and_unknown_key(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(config_to_toml(TINY, TASK))
    assert load_train_config(path) == (TINY, TASK)
    path.write_text("[train]\nalgo = 'sac'\nlearnig_rate = 1e-3\n")
    with pytest.raises(ConfigError, match="'learnig_rate'"):
        load_train_config(path)


BASELINES = Path(__file__).resolve().parents[1] / "baselines"


@pytest.mark.parametrize(
    "path",
    [p for p in sorted(BASELINES.glob("*.toml")) if p.name != "regression_floors.toml"]
    + sorted(BASELINES.glob("ablation/*.toml")),
    ids=lambda p: str(p.relative_to(BASELINES)),
)
def test_committed_configs_load(path):
    train, task = load_train_config(path)
    assert train.algo in algorithms.names()
    assert task.observation in ("paper", "paper_bearing", "relative")
    # The final configurations, and the chain steps named after them, use noisy demonstrations;
    # the team algorithms start from a clone instead.
    team = is_team_algorithm(train.algo)
    noisy = path.parent == BASELINES or re.match(r"((sac|td3)_)?1[123]_", path.stem) is not None
    assert (getattr(train.hp, "demo_action_noise_std", 0.0) > 0) == (noisy and not team)
    assert not team or train.init_policy


@pytest.mark.slow
def test_kinematic_pretraining_then_mujoco(tmp_path):
    messages = []
    config = dataclasses.replace(
        TINY, backend="mujoco", total_steps=200, pretrain_kinematic_steps=100, eval_every_steps=1000
    )
    model = TrainingRun(
        config, TASK, tmp_path / "r", seed=0, progress=False, log=messages.append
    ).run(resume=False)
    assert model.num_timesteps == 200
    assert any(
        "switching the training env to the mujoco backend" in m and "step 100" in m
        for m in messages
    )
    assert (tmp_path / "r" / "monitor_kinematic_0.monitor.csv").exists()
    assert (tmp_path / "r" / "monitor_mujoco_0.monitor.csv").exists()


@pytest.mark.slow
def test_curriculum_shrinks_the_capture_tolerance_to_the_task(tmp_path):
    config = dataclasses.replace(
        TINY,
        total_steps=1100,  # past the one update (every CURRICULUM_UPDATE_STEPS) that ends it
        curriculum_steps=1000,
        eval_every_steps=10**6,
        checkpoint_every_steps=10**6,
    )
    run_ = TrainingRun(config, TASK, tmp_path / "r", seed=0, progress=False, log=quiet)
    assert run_.task_at(0).capture.d_max_m == pytest.approx(0.5)
    assert run_.task_at(500).capture.angle_tol_deg == pytest.approx(20.0)
    assert run_.task_at(1000) == TASK
    model = run_.run(resume=False)
    assert [env.unwrapped.task.config.capture for env in model.get_env().envs] == [TASK.capture]


def test_behaviour_cloning_fits_the_demonstrated_actions(tmp_path):
    config = dataclasses.replace(
        TINY,
        total_steps=100,
        demo_transitions=600,
        bc_pretrain_steps=300,
        critic_warmup_steps=20,
        eval_every_steps=1000,
    )
    messages = []
    TrainingRun(config, TASK, tmp_path / "r", seed=0, progress=False, log=messages.append).run(
        resume=False
    )
    state = json.loads(
        sorted((tmp_path / "r" / "checkpoints").glob("step_*"))[-1]
        .joinpath("state.json")
        .read_text()
    )
    pretraining = state["demonstrations"]["pretraining"]
    assert pretraining["bc_loss_last"] < 0.5 * pretraining["bc_loss_first"]
    assert pretraining["critic_warmup_steps"] == 20


def test_demonstration_noise_changes_the_actions_not_the_episode_seeds():
    def demo_actions(noise_std: float) -> np.ndarray:
        config = dataclasses.replace(TINY, algo="sac", demo_action_noise_std=noise_std)
        model = train_module.build_model(
            config, TASK, train_module.make_vec_env(config, TASK, 0, None), 0, None
        )
        demonstrations.add_demonstrations(model, config, TASK, 60, seed=0)
        return model.replay_buffer._get_samples(np.arange(60))

    clean, noisy = demo_actions(0.0), demo_actions(0.3)
    # the first observation is the same start; the actions differ by about the noise
    np.testing.assert_allclose(clean.observations[0].numpy(), noisy.observations[0].numpy())
    difference = (noisy.actions - clean.actions)[0].numpy()
    assert 0.05 < np.std(difference) < 0.5
    assert float(noisy.actions.abs().max()) <= 1.0


def test_bc_regularizer_pulls_rl_updates_toward_the_demonstrations():
    import torch as th
    from stable_baselines3.common.logger import configure

    config = dataclasses.replace(TINY, algo="sac", learning_starts=0)
    model = train_module.build_model(
        config, TASK, train_module.make_vec_env(config, TASK, 0, None), 0, None
    )
    demonstrations.add_demonstrations(model, config, TASK, 400, seed=0)
    model.set_logger(configure(None, []))

    def demo_mse() -> float:
        demo = model.replay_buffer._get_samples(np.arange(400))
        with th.no_grad():
            return float(
                th.mean(
                    (demonstrations._actor_actions(model, demo.observations) - demo.actions) ** 2
                )
            )

    before = demo_mse()
    demonstrations.install_bc_regularizer(model, 400, weight=50.0, seed=0)
    model.train(gradient_steps=150, batch_size=32)
    assert demo_mse() < 0.5 * before
