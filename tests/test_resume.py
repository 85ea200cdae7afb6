"""Resume is bit-exact: a run interrupted in any phase (demonstrations, behaviour cloning, critic
warm-up, RL) and resumed ends with every parameter, optimizer state and replay-buffer entry equal
to the uninterrupted run's; logs, pruning and the run folder's rules around it."""

from __future__ import annotations

import dataclasses
import json
import shutil
import signal
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch

from siege_mj import algorithms
from siege_mj.config import ConfigError, TaskConfig, TrainConfig, config_to_toml
from siege_mj.training import checkpoints as checkpoint_module
from siege_mj.training import demonstrations
from siege_mj.training import run as train_module
from siege_mj.training.run import TrainingRun

# Tiny nets and a few hundred steps; demonstrations, pretraining and the BC term all on, random
# actions before learning_starts (the action space's generator) and TD3's action noise in play.
TINY = TrainConfig(
    algo="sac",
    total_steps=300,
    backend="kinematic",
    buffer_size=2_000,
    learning_starts=40,
    batch_size=16,
    net_arch=(16, 16),
    ent_coef="auto",
    demo_transitions=80,
    demo_action_noise_std=0.3,
    bc_pretrain_steps=20,
    critic_warmup_steps=10,
    bc_weight=1.0,
    eval_every_steps=150,
    eval_episodes=1,
    checkpoint_every_steps=100,
)
TASK = TaskConfig(observation="relative")
SEED = 5


def quiet(*_args: Any) -> None:
    pass


def config(algo: str, **changes: Any) -> TrainConfig:
    return dataclasses.replace(TINY, algo=algo, **changes)


def run(run_dir: Path, train: TrainConfig, resume: bool = False) -> Any:
    return TrainingRun(train, TASK, run_dir, seed=SEED, progress=False, log=quiet).run(resume)


def sigint_on_call(monkeypatch: Any, owner: Any, name: str, call: int) -> None:
    """Ctrl-C (a real SIGINT) during the ``call``-th call of ``owner.name``."""
    original = getattr(owner, name)
    calls = [0]

    def patched(*args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if calls[0] == call:
            signal.raise_signal(signal.SIGINT)
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, patched)


def sigint_at_step(monkeypatch: Any, step: int) -> None:
    """Ctrl-C in SB3's env step ``step`` of RL (from the callback, right after that step)."""
    original = train_module._callback_class

    def patched() -> type:
        cls = original()

        class Interrupting(cls):
            def _on_step(self) -> bool:
                if self.model.num_timesteps == step:
                    signal.raise_signal(signal.SIGINT)
                return super()._on_step()

        return Interrupting

    monkeypatch.setattr(train_module, "_callback_class", patched)


def interrupt(monkeypatch: Any, phase: str, algo: str) -> None:
    if phase == "demonstrations":
        from siege_mj.sim.dynamics import DifferentialDrive

        sigint_on_call(monkeypatch, DifferentialDrive, "commands_to_action", 30)
    elif phase == "bc":
        sigint_on_call(monkeypatch, demonstrations, "_actor_actions", 7)
    elif phase == "critic":
        sigint_on_call(monkeypatch, algorithms.get(algo).model_class(), "train", 4)
    elif phase == "rl_random":  # before learning_starts: SB3's random actions
        sigint_at_step(monkeypatch, 25)
    elif phase == "rl":  # mid-episode, an odd step: the stop waits for the rollout's end
        sigint_at_step(monkeypatch, 173)
    else:
        raise ValueError(phase)


def interrupted_then_resumed(tmp_path: Path, algo: str, phase: str, monkeypatch: Any) -> Any:
    folder = tmp_path / f"{algo}_{phase}"
    with monkeypatch.context() as patch:
        interrupt(patch, phase, algo)
        with pytest.raises(KeyboardInterrupt):
            run(folder, config(algo))
    return run(folder, config(algo), resume=True)


def optimizers(model: Any) -> dict[str, Any]:
    found = {"actor": model.actor.optimizer, "critic": model.critic.optimizer}
    if getattr(model, "ent_coef_optimizer", None) is not None:
        found["ent_coef"] = model.ent_coef_optimizer
    return found


def assert_same_state(a: Any, b: Any) -> None:
    """Every parameter and buffer (actor, critics, targets), optimizer state and replay entry."""
    assert a.num_timesteps == b.num_timesteps and a._n_updates == b._n_updates
    sa, sb = a.policy.state_dict(), b.policy.state_dict()
    assert sa.keys() == sb.keys()
    for key in sa:
        assert torch.equal(sa[key], sb[key]), key
    if hasattr(a, "log_ent_coef"):
        assert torch.equal(a.log_ent_coef, b.log_ent_coef)
    for name, opt_a in optimizers(a).items():
        state_a, state_b = opt_a.state_dict()["state"], optimizers(b)[name].state_dict()["state"]
        assert state_a.keys() == state_b.keys(), name
        for index in state_a:
            for key, value in state_a[index].items():
                assert torch.equal(value, state_b[index][key]), (name, index, key)
    ra, rb = a.replay_buffer, b.replay_buffer
    assert (ra.pos, ra.full) == (rb.pos, rb.full)
    for field in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        assert np.array_equal(getattr(ra, field), getattr(rb, field)), field


def monitor_rows(folder: Path) -> list[list[str]]:
    """The monitor CSV's episodes (reward, length, outcome), without the wall-time column."""
    lines = (folder / "monitor_kinematic_0.monitor.csv").read_text().splitlines()[2:]
    return [[row.split(",")[i] for i in (0, 1, 3)] for row in lines]


@pytest.fixture(scope="module")
def references(tmp_path_factory: Any) -> dict[str, tuple[Any, Path]]:
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("reference")
    return {algo: (run(root / algo, config(algo)), root / algo) for algo in ("sac", "td3")}


PHASES = ("demonstrations", "bc", "critic", "rl_random", "rl")


@pytest.mark.parametrize("phase", PHASES)
@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_resume_after_an_interrupt_in_any_phase_is_bit_exact(
    tmp_path, monkeypatch, references, algo, phase
):
    reference, reference_dir = references[algo]
    resumed = interrupted_then_resumed(tmp_path, algo, phase, monkeypatch)
    assert_same_state(resumed, reference)
    folder = tmp_path / f"{algo}_{phase}"
    # The logs hold one timeline: the reference's episodes and evaluations, nothing twice.
    assert monitor_rows(folder) == monitor_rows(reference_dir)
    history = json.loads((folder / "eval_history.json").read_text())
    assert [p["step"] for p in history] == [0, 150, 300]


def test_interrupt_writes_a_checkpoint_at_the_next_exact_point(tmp_path, monkeypatch):
    with monkeypatch.context() as patch:
        sigint_at_step(patch, 173)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "r", config("sac"))
    newest = checkpoint_module.latest_valid_checkpoint(tmp_path / "r", quiet)
    assert newest is not None and newest[0].name == "step_000000174"  # the rollout's end (2 steps)
    with monkeypatch.context() as patch:
        sigint_on_call(patch, demonstrations, "_actor_actions", 7)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "bc", config("sac"))
    names = [p.name for p in checkpoint_module.checkpoint_folders(tmp_path / "bc")]
    assert names == ["pre_1_demonstrations", "pre_2_000000007_000000000"]


@pytest.mark.skipif("attn_sac" not in algorithms.names(), reason="no attn_sac")
def test_attention_sac_resume_is_bit_exact(tmp_path, monkeypatch):
    train = config("attn_sac", net_arch=(16, 16), total_steps=200, eval_every_steps=1000)
    reference = run(tmp_path / "reference", train)
    with monkeypatch.context() as patch:
        sigint_at_step(patch, 121)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "r", train)
    assert_same_state(run(tmp_path / "r", train, resume=True), reference)


def test_crash_after_a_checkpoint_leaves_logs_of_the_surviving_timeline(tmp_path, references):
    """kill -9 after step 200's checkpoint: the episodes and TensorBoard scalars written after it
    belong to an abandoned timeline and go on resume."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    reference, reference_dir = references["sac"]
    folder = tmp_path / "r"
    shutil.copytree(reference_dir, folder)
    shutil.rmtree(folder / "checkpoints" / "step_000000300")  # as if killed before writing it
    state = checkpoint_module.verify_checkpoint(folder / "checkpoints" / "step_000000200")
    csv_rows = len(monitor_rows(folder))
    assert state["monitor_rows"]["monitor_kinematic_0.monitor.csv"] < csv_rows
    resumed = run(folder, config("sac"), resume=True)
    assert_same_state(resumed, reference)
    assert monitor_rows(folder) == monitor_rows(reference_dir)

    def scalars(path: Path) -> dict[str, list[tuple[int, float]]]:
        accumulator = EventAccumulator(str(path / "tb" / "run_1"))
        accumulator.Reload()
        return {
            tag: [(e.step, e.value) for e in accumulator.Scalars(tag)]
            for tag in accumulator.Tags()["scalars"]
            if not tag.startswith("time/")  # wall-clock figures
        }

    got, expected = scalars(folder), scalars(reference_dir)
    assert got.keys() == expected.keys() and "eval/success_rate" in got
    for tag, points in got.items():
        steps = [step for step, _ in points]
        assert steps == sorted(set(steps)), tag  # no step twice, none going back
        assert points == expected[tag], tag


def test_pruning_keeps_the_newest_valid_checkpoints_not_an_empty_folder(tmp_path):
    train = config("sac", demo_transitions=0, bc_pretrain_steps=0, critic_warmup_steps=0)
    run(tmp_path / "r", dataclasses.replace(train, total_steps=200))
    root = tmp_path / "r" / "checkpoints"
    (root / "step_000000250").mkdir()  # empty, newer than the real ones
    (root / "step_000000150").mkdir()  # empty, between them
    messages: list[str] = []
    TrainingRun(train, TASK, tmp_path / "r", seed=SEED, progress=False, log=messages.append).run(
        resume=True
    )
    assert any("step_000000250" in m and "skipping" in m for m in messages)
    assert sorted(p.name for p in root.iterdir()) == [
        "step_000000150",  # unverifiable folders are left alone, never counted
        "step_000000200",
        "step_000000250",
        "step_000000300",
    ]


def test_checkpoint_every_flag(tmp_path):
    from siege_mj.cli import main

    path = tmp_path / "c.toml"
    path.write_text(config_to_toml(config("sac", demo_transitions=0, bc_pretrain_steps=0), TASK))
    out = tmp_path / "run"
    argv = ["train", "sac", "--config", str(path), "--steps", "120", "--no-progress"]
    assert main([*argv, "--checkpoint-every", "30", "--out", str(out)]) == 0
    names = [p.name for p in checkpoint_module.checkpoint_folders(out)]
    assert names == ["step_000000090", "step_000000120"]
    # --checkpoint-every may change on --resume (it does not change the result)
    assert main([*argv, "--checkpoint-every", "50", "--out", str(out), "--resume"]) == 0


def test_a_failed_start_leaves_the_folder_reusable(tmp_path, monkeypatch):
    folder = tmp_path / "r"
    train = config("sac", total_steps=100, demo_transitions=0, bc_pretrain_steps=0)

    def crash(*_args: Any, **_kwargs: Any) -> None:
        raise RuntimeError("crash before the first checkpoint")

    with monkeypatch.context() as patch:
        patch.setattr(TrainingRun, "_learn", crash)
        with pytest.raises(RuntimeError):
            run(folder, dataclasses.replace(train, batch_size=8))
    assert (folder / "config.toml").exists() and not checkpoint_module.checkpoint_folders(folder)
    assert run(folder, train).num_timesteps == 100  # another configuration, same folder
    # and --resume of a run interrupted before its first checkpoint starts it from the beginning
    with monkeypatch.context() as patch:
        from siege_mj.sim.dynamics import DifferentialDrive

        sigint_on_call(patch, DifferentialDrive, "commands_to_action", 5)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "demo", config("sac", total_steps=100))
    assert run(tmp_path / "demo", config("sac", total_steps=100), resume=True).num_timesteps == 100


def test_a_larger_total_extends_a_finished_run(tmp_path, references):
    train = config("sac", total_steps=200, eval_every_steps=1000)
    run(tmp_path / "r", train)
    with pytest.raises(ConfigError, match="below"):
        run(tmp_path / "r", dataclasses.replace(train, total_steps=150), resume=True)
    extended = run(tmp_path / "r", dataclasses.replace(train, total_steps=300), resume=True)
    assert extended.num_timesteps == 300
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["num_timesteps"] == 300
    assert "total_steps = 300" in (tmp_path / "r" / "config.toml").read_text()


@pytest.mark.parametrize("content", ["{}", "[]", '{"num_timesteps": 3}', "not json"])
def test_a_broken_state_json_is_a_checkpoint_error_naming_the_file(tmp_path, content):
    train = config("sac", total_steps=100, demo_transitions=0, bc_pretrain_steps=0)
    run(tmp_path / "r", train)
    for folder in checkpoint_module.checkpoint_folders(tmp_path / "r"):
        (folder / "state.json").write_text(content)
    with pytest.raises(checkpoint_module.CheckpointError, match=r"state\.json") as error:
        run(tmp_path / "r", train, resume=True)
    assert "KeyError" not in str(error.value)


# mid-kinematic; at the kinematic phase's last step (checkpoint at the switch); mid-MuJoCo episode
@pytest.mark.parametrize("stop_at", [57, 99, 117])
def test_resume_across_the_kinematic_to_mujoco_switch_is_bit_exact(tmp_path, monkeypatch, stop_at):
    train = config(
        "sac",
        backend="mujoco",
        total_steps=140,
        pretrain_kinematic_steps=100,
        eval_every_steps=1000,
        demo_transitions=0,
        bc_pretrain_steps=0,
        critic_warmup_steps=0,
        bc_weight=0.0,
    )
    reference = run(tmp_path / "reference", train)
    with monkeypatch.context() as patch:
        sigint_at_step(patch, stop_at)
        with pytest.raises(KeyboardInterrupt):
            run(tmp_path / "r", train)
    state = checkpoint_module.latest_valid_checkpoint(tmp_path / "r", quiet)[1]
    assert (state["num_timesteps"], state["phase_index"]) == (stop_at + 1, int(stop_at > 100))
    assert_same_state(run(tmp_path / "r", train, resume=True), reference)


@pytest.mark.slow
def test_sigterm_to_a_training_process_checkpoints_and_resume_is_bit_exact(tmp_path):
    """The real thing: ``siege-mj train`` in its own process gets SIGTERM, exits 130 with a
    checkpoint, and ``--resume`` ends where an uninterrupted run of the same seed ends."""
    import os
    import subprocess
    import sys
    import time

    train = config("sac", total_steps=700, eval_every_steps=10**6)
    path = tmp_path / "c.toml"
    path.write_text(config_to_toml(train, TASK))
    out = tmp_path / "run"
    argv = [sys.executable, "-m", "siege_mj.cli", "train", "sac", "--config", str(path)]
    argv += ["--seed", str(SEED), "--out", str(out), "--no-progress"]
    env = {**os.environ, "MUJOCO_GL": "egl"}
    process = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 120
    while not (out / "checkpoints" / "step_000000200").exists():
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    output = process.communicate(timeout=120)[0].decode()
    assert process.returncode == 130, output
    assert "SIGTERM" in output and "interrupted at step" in output
    found = checkpoint_module.latest_valid_checkpoint(out, quiet)
    assert found is not None and 200 <= found[1]["num_timesteps"] < 700
    resumed = subprocess.run([*argv, "--resume"], env=env, capture_output=True, timeout=300)
    assert resumed.returncode == 0, resumed.stdout.decode() + resumed.stderr.decode()
    reference = run(tmp_path / "reference", train)
    model = algorithms.get("sac").model_class().load(out / "final_model.zip", device="cpu")
    model.load_replay_buffer(
        checkpoint_module.latest_valid_checkpoint(out, quiet)[0] / "replay_buffer.pkl"
    )
    assert_same_state(model, reference)
