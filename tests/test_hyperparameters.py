"""Algorithms own their [train] settings, and the off-policy aids are hooks of the shared loop.

Each algorithm module declares a frozen ``Config`` (siege_mj/algorithms/hyperparameters.py holds
the shared groups); TrainConfig still reads, builds and copies like the flat [train] table, and a
config.toml of the one-table days (tests/data/one_table/, written before the change) still loads.
"""

from __future__ import annotations

import dataclasses
import pickle
import re
import tomllib
from pathlib import Path

import pytest

from siege_mj import algorithms
from siege_mj.algorithms.hyperparameters import Demonstrations
from siege_mj.config import (
    ALGORITHM_CONFIGS,
    AlgorithmConfig,
    ConfigError,
    TaskConfig,
    TrainConfig,
    config_to_toml,
    load_train_config,
    read_toml,
)
from siege_mj.training import aids as aids_module

ONE_TABLE = sorted((Path(__file__).parent / "data" / "one_table").glob("*_config.toml"))


def test_every_algorithm_declares_its_own_config() -> None:
    for name in algorithms.names():
        config = algorithms.get(name).config
        assert issubclass(config, AlgorithmConfig) and ALGORITHM_CONFIGS[name] is config
        assert type(TrainConfig(algo=name).hp) is config
        fields = {f.name for f in dataclasses.fields(config)}
        for cls in config.__mro__:  # every bound names a field of the class that declares it
            assert set(vars(cls).get("BOUNDS", {})) <= fields
    # what an algorithm does not compose, it does not have
    assert not hasattr(TrainConfig(algo="td3").hp, "ent_coef")
    assert not hasattr(TrainConfig(algo="team_ppo").hp, "buffer_size")
    assert not hasattr(TrainConfig(algo="mappo").hp, "safety_keep_distance_m")


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"algo": "sac", "n_steps": 128}, r"train\.n_steps: sac does not take it"),
        ({"algo": "team_ppo", "buffer_size": 10}, r"train\.buffer_size: team_ppo does not"),
        ({"algo": "td3", "ent_coef": 0.1}, r"train\.ent_coef: td3 does not take it"),
        ({"algo": "team_sac", "demo_transitions": 5}, r"train\.demo_transitions: team_sac"),
        ({"algo": "sac", "no_such_key": 1}, r"train\.no_such_key: sac does not take it"),
        ({"algo": "sac", "gamma": 2.0}, r"train\.gamma must be in \(0, 1\]"),
        ({"algo": "td3", "policy_delay": 0}, r"train\.policy_delay must be in \[1, "),
        ({"algo": "nope"}, r"train\.algo: unknown algorithm 'nope'.*attn_sac"),
    ],
)
def test_a_setting_the_algorithm_does_not_take_is_refused(settings, message) -> None:
    with pytest.raises(ConfigError, match=message):
        TrainConfig(**settings)


def test_a_file_names_itself_and_the_key(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('[train]\nalgo = "team_ppo"\nent_coef = 0.0\nlearning_starts = 17\n')
    with pytest.raises(ConfigError, match=rf"{path}: \[train\]: .*learning_starts: team_ppo"):
        load_train_config(path)
    # the error lists the algorithm's own keys
    with pytest.raises(ConfigError, match=r"its keys: .*clip_range.*n_steps"):
        load_train_config(path)


def test_it_reads_builds_and_copies_like_the_flat_table() -> None:
    train = TrainConfig(algo="sac", buffer_size=10, total_steps=7)
    assert train.buffer_size == train.hp.buffer_size == 10 and train.total_steps == 7
    assert dataclasses.replace(train, batch_size=64).hp.batch_size == 64
    with pytest.raises(AttributeError, match="sac takes no \\[train\\] setting 'n_steps'"):
        _ = train.n_steps
    # a new algorithm keeps what it also takes and drops the rest only at its defaults
    td3 = dataclasses.replace(train, algo="td3")
    assert type(td3.hp) is algorithms.get("td3").config and td3.buffer_size == 10
    with pytest.raises(ConfigError, match="ent_coef: td3 does not take it"):
        dataclasses.replace(TrainConfig(algo="sac", ent_coef=0.5), algo="td3")
    assert pickle.loads(pickle.dumps(train)) == train
    # the TOML stays one flat [train] table, read back to the same config
    text = config_to_toml(train, TaskConfig())
    assert "[train.hp]" not in text and "buffer_size = 10" in text
    assert TrainConfig.from_table(tomllib.loads(text)["train"]) == train


@pytest.mark.parametrize("path", ONE_TABLE, ids=lambda p: p.stem)
def test_a_config_of_the_one_table_days_loads(path: Path, tmp_path: Path) -> None:
    old = read_toml(path)["train"]
    assert len(old) == 43  # every field of the one table
    train, _ = load_train_config(path)
    own = train.flat()
    for key, value in old.items():  # its algorithm's settings are kept as they were
        if key in own:
            assert own[key] == (tuple(value) if isinstance(value, list) else value), key
    assert set(own) < set(old)  # the others, all at some algorithm's default, are dropped
    # what was dropped is refused once it differs from every algorithm's default
    key = next(k for k in sorted(set(old) - set(own)) if type(old[k]) in (int, float))
    bad = tmp_path / path.name
    bad.write_text(re.sub(rf"^{key} = .*$", f"{key} = 12345", path.read_text(), flags=re.M))
    with pytest.raises(ConfigError, match=rf"train\.{key}: {train.algo} does not take it"):
        load_train_config(bad)


def test_every_setting_of_the_one_table_has_a_home() -> None:
    old = read_toml(ONE_TABLE[0])["train"]
    homes = set(TrainConfig.run_fields()) | {
        field.name for config in ALGORITHM_CONFIGS.values() for field in dataclasses.fields(config)
    }
    assert set(old) <= homes


def test_the_aids_are_on_where_the_settings_turn_them_on() -> None:
    def names(**settings):
        run = type("Run", (), {"train": TrainConfig(**settings), "seed": 0})()
        return [aid.name for aid in aids_module.active_aids(run)]

    assert names(algo="team_ppo") == [] and names(algo="team_sac") == []
    assert names(algo="sac") == []
    assert names(algo="sac", demo_transitions=10, bc_pretrain_steps=5, bc_weight=1.0) == [
        "demonstrations",
        "pretraining",
        "bc_regularizer",
    ]
    assert names(algo="td3", curriculum_steps=10, pretrain_kinematic_steps=5, bc_weight=1.0) == [
        "kinematic_pretraining",
        "curriculum",
    ]  # the BC term needs demonstrations


def test_an_aid_is_one_class_whose_hooks_the_loop_calls(tmp_path: Path, monkeypatch) -> None:
    from siege_mj.training.registry import training_run

    calls: dict[str, list] = {"phases": [], "task_at": [], "on_step": [], "before_rl": []}

    class Recorder(aids_module.Aid):
        name = "recorder"

        @staticmethod
        def wanted(hp: Demonstrations) -> bool:
            return True

        def phases(self, phases):
            calls["phases"].append(list(phases))
            return phases

        def task_at(self, task, step):
            calls["task_at"].append(step)
            return task

        def on_step(self, callback, n):
            calls["on_step"].append(n)

        def before_rl(self, model, phase):
            calls["before_rl"].append(phase)
            return phase

    monkeypatch.setattr(aids_module, "AIDS", (*aids_module.AIDS, Recorder))
    train = TrainConfig(
        algo="sac", backend="kinematic", total_steps=120, learning_starts=50, batch_size=16,
        buffer_size=500, net_arch=(8,), eval_every_steps=1000, eval_episodes=1,
        checkpoint_every_steps=1000,
    )  # fmt: skip
    run = training_run(train, TaskConfig(), tmp_path / "r", 0, False, lambda _: None)
    run.run(False)
    assert calls["before_rl"] == ["start"]
    assert calls["on_step"] == list(range(1, 121))
    assert calls["task_at"][0] == 0 and calls["phases"][0] == [("kinematic", 120)]
    # a team run has no aids: its algorithm's config composes none
    assert aids_module.active_aids(type("Run", (), {"train": TrainConfig(algo="team_ppo")})()) == []
