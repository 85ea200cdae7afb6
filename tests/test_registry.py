"""The algorithm registry: an algorithm registered from outside the package (one module's worth of
code plus its config file) trains, evaluates, ships and benches with no other change."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from siege_mj import algorithms
from siege_mj.algorithms import sac
from siege_mj.cli import main
from siege_mj.config import TaskConfig, TrainConfig, load_train_config
from siege_mj.evaluation import policies
from siege_mj.evaluation.statistics import PER_EPISODE_KEYS, SUMMARY_KEYS
from siege_mj.reporting.bench import METRIC_KEYS, select_algorithms

TINY_NET = [16, 16]
CONFIG = """\
[train]
algo = "sac_small"
total_steps = 300
backend = "kinematic"
learning_starts = 50
batch_size = 32
eval_every_steps = 150
eval_episodes = 2
checkpoint_every_steps = 100

[task]
observation = "paper_bearing"
"""


def _options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    return {"net_arch": TINY_NET}  # the algorithm's own choice, whatever [train] says


@pytest.fixture
def sac_small(monkeypatch, tmp_path):
    """``sac_small`` registered in a copy of the registry (the real one is restored afterwards)."""
    from siege_mj.config import ALGORITHM_CONFIGS

    monkeypatch.setattr(algorithms, "_REGISTRY", dict(algorithms._REGISTRY))
    monkeypatch.setitem(ALGORITHM_CONFIGS, "sac_small", sac.Config)  # removed afterwards
    config = tmp_path / "sac_small.toml"
    config.write_text(CONFIG)
    algorithms.register(
        algorithms.Algorithm(
            name="sac_small",
            summary="plain SAC with a 16-16 MLP",
            config=sac.Config,  # SAC's settings
            model_class=algorithms.sb3_class("SAC"),
            policy_options=_options,
            policy_spec=sac.policy_spec,
            baseline_config=config,
        )
    )
    return config


def test_registry_lookup_and_errors():
    assert algorithms.names()[:3] == ("attn_sac", "sac", "td3")
    assert algorithms.get("td3").name == "td3"
    with pytest.raises(algorithms.UnknownAlgorithmError, match=r"'nope'.*attn_sac, sac, td3"):
        algorithms.get("nope")
    with pytest.raises(ValueError, match="already registered"):
        algorithms.register(algorithms.Algorithm("sac", "", *[lambda: None] * 4))


def test_a_registered_algorithm_trains_evaluates_ships_and_benches(
    sac_small, tmp_path, monkeypatch, capsys
):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    assert "sac_small: plain SAC with a 16-16 MLP" in " ".join(capsys.readouterr().out.split())

    # train: the default config is the registry's baseline_config
    run_dir = tmp_path / "run"
    assert main(["train", "sac_small", "--out", str(run_dir), "--no-progress"]) == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["algo"] == "sac_small" and summary["num_timesteps"] == 300
    assert [p["step"] for p in json.loads((run_dir / "eval_history.json").read_text())] == [
        0,
        150,
        300,
    ]
    capsys.readouterr()

    # eval of the training checkpoint: loaded with the class the run's config.toml names
    eval_json = tmp_path / "eval.json"
    checkpoint = run_dir / "best_model.zip"
    argv = ["eval", str(checkpoint), "--backend", "kinematic", "--episodes", "3"]
    argv.append("--trust-checkpoint")  # the test's own run folder
    assert main([*argv, "--no-progress", "--json", str(eval_json)]) == 0
    result = json.loads(eval_json.read_text())
    assert set(SUMMARY_KEYS) <= set(result) and len(result["per_episode"]) == 3
    assert [set(r) for r in result["per_episode"]] == [set(PER_EPISODE_KEYS)] * 3
    task = load_train_config(sac_small)[1]
    zip_policy = policies.resolve_policy(str(checkpoint), TaskConfig(), trust=True)
    assert zip_policy.model.policy_kwargs["net_arch"] == TINY_NET
    assert zip_policy.observation_kind == task.observation  # the run's, not the default task's

    # ship it policy-only and resolve it by name: the same actions as the zip
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "ship_checkpoint", Path(__file__).resolve().parents[1] / "scripts" / "ship_checkpoint.py"
    )
    ship = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ship)
    shipped = tmp_path / "shipped"
    monkeypatch.setenv("SIEGE_MJ_CHECKPOINTS", str(shipped))
    weights = ship.write_policy("sac_small", checkpoint, run_dir / "config.toml", "test")
    metadata = json.loads(weights.with_name("sac_small.policy.json").read_text())
    assert metadata["algorithm"] == "sac_small" and metadata["policy_options"] == {
        "net_arch": TINY_NET
    }
    monkeypatch.setattr(policies, "SHIPPED_POLICIES", {"sac_small": weights})
    by_name = policies.resolve_policy("sac_small", TaskConfig())
    observations = np.random.default_rng(1).uniform(-1, 1, (4, 22)).astype(np.float32)
    for obs in observations:
        assert np.array_equal(by_name.fn(obs), zip_policy.fn(obs))

    # bench: the registry puts sac_small in the default list (skipped while it ships nothing)...
    with monkeypatch.context() as patch:
        patch.setattr(policies, "SHIPPED_POLICIES", {})
        assert "sac_small" in select_algorithms(None)[1]
    # ... and the shipped name runs beside traditional on the same episodes
    out = tmp_path / "bench"
    bench = ["bench", "--algos", "traditional,sac_small", "--episodes", "2", "--seed", "4"]
    bench += ["--backend", "kinematic", "--no-video", "--no-progress", "--out", str(out)]
    assert main(bench) == 0
    results = json.loads((out / "results.json").read_text())
    assert list(results["algorithms"]) == ["traditional", "sac_small"]
    entry = results["algorithms"]["sac_small"]
    assert entry["source"]["kind"] == "shipped"
    assert entry["source"]["trained_on"]["observation"] == "paper_bearing"
    assert len(entry["per_episode"]) == 2 and [r["seed"] for r in entry["per_episode"]] == [4, 5]
    for key in METRIC_KEYS:
        assert key in entry["metrics"] and f"{key}_ci95" in entry["metrics"]
    assert "sac_small" in (out / "results.md").read_text()


def test_unregistered_algorithm_is_refused_by_training(tmp_path):
    from siege_mj.config import ConfigError
    from siege_mj.training.run import TrainingRun

    with pytest.raises(ConfigError, match="unknown algorithm 'sac_small'"):
        TrainingRun(TrainConfig(algo="sac_small"), TaskConfig(), tmp_path, seed=0)
    assert main(["train", "sac_small", "--out", str(tmp_path / "r")]) == 2
