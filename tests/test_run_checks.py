"""`bench --runs` never aggregates quietly wrong (issue 26): every result.json is checked, grid
points are grouped by their exact values, a copied trial, runs evaluated on other episodes and a
half-written sweep are each named."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from siege_mj.cli import main
from siege_mj.reporting.runs import RunsError, aggregate_runs, load_runs, unfinished_note
from siege_mj.sweep.tune import PLANNED_FILE


def write_result(
    folder: Path,
    row: str = "sac",
    seed: int = 0,
    overrides: dict | None = None,
    success: float = 0.9,
    episodes: int = 100,
    name: str | None = None,
) -> Path:
    """A trial's result.json as siege_mj/sweep/trial.py writes it (the keys the aggregate reads)."""
    run = folder / "runs" / (name or f"{row}_seed{seed}")
    run.mkdir(parents=True)
    result = {
        "format": 1,
        "trial": {"trial_id": run.name, "row": row, "algo": "sac", "seed": seed,
                  "overrides": overrides or {}},
        "model": "best",
        "training": {"num_timesteps": 100, "wall_s": 1.0},
        "eval": {"episodes": episodes, "first_seed": 0, "backend": "kinematic"},
        "sets": {
            "test": {
                "scenarios": "random",
                "summary": {"episodes": episodes, "success_rate": success,
                            "collision_rate": 1 - success, "capture_time_s": 8.0},
            }
        },
    }  # fmt: skip
    path = run / "result.json"
    path.write_text(json.dumps(result))
    return path


def edit(path: Path, change) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


@pytest.mark.parametrize(
    ("key", "values", "names"),
    [
        ("train.learning_rate", (0.001, 0.0010001),
         ["sac[learning_rate=0.001]", "sac[learning_rate=0.0010001]"]),
        # the report: both were shown as gamma=1
        ("train.gamma", (0.9995, 0.9999), ["sac[gamma=0.9995]", "sac[gamma=0.9999]"]),
    ],
)  # fmt: skip
def test_grid_points_that_print_alike_stay_apart(tmp_path, key, values, names):
    for k, value in enumerate(values):
        for seed in (0, 1):
            edit(
                write_result(
                    tmp_path, seed=seed, overrides={key: value}, name=f"sac_{k}_seed{seed}"
                ),
                lambda d, value=value: d["trial"].update(train={key.split(".")[1]: value}),
            )
    groups, _ = load_runs(tmp_path)
    assert sorted(groups) == sorted(names)
    assert all(len(runs) == 2 for runs in groups.values())
    printed: list[str] = []
    aggregate_runs(tmp_path, log=printed.append, reps=50)
    table = [
        line for line in printed[0].splitlines() if line.startswith("| sac") and " vs " not in line
    ]
    rows = [line.split("|")[1].strip() for line in table]
    assert sorted(rows) == sorted(names)  # the console table prints the groups apart too


def test_overrides_whose_last_parts_clash_are_named_in_full(tmp_path):
    write_result(tmp_path, overrides={"train.n": 1}, name="a")
    write_result(tmp_path, overrides={"task.n": 1}, name="b")
    groups, _ = load_runs(tmp_path)
    assert sorted(groups) == ["sac[task.n=1]", "sac[train.n=1]"]


def test_a_trial_copied_under_another_name_is_refused(tmp_path):
    write_result(tmp_path, seed=0)
    write_result(tmp_path, seed=1)
    shutil.copytree(tmp_path / "runs" / "sac_seed1", tmp_path / "runs" / "sac_seed1_copy")
    with pytest.raises(RunsError, match=r"sac_seed1_copy.*sac_seed1.*same trial.*seed 1"):
        load_runs(tmp_path)


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda d: d["trial"].update(algo="td3"), "algo: 'td3' against 'sac'"),
        (lambda d: d["trial"].update(train={"gamma": 0.9}), "train: {'gamma': 0.9} against None"),
        (lambda d: d["trial"].update(task={"n_pursuers": 4}), "task: {'n_pursuers': 4}"),
    ],
)
def test_runs_of_a_group_that_trained_differently_are_not_pooled(tmp_path, change, named):
    """Two sweeps' folders whose rows share a name, copied together: same row, other seeds, but
    another algorithm or configuration is not a second run of the same thing."""
    write_result(tmp_path, seed=0)
    edit(write_result(tmp_path, seed=1), change)
    with pytest.raises(RunsError, match="trained differently") as error:
        load_runs(tmp_path)
    assert named in str(error.value) and "sac_seed1" in str(error.value)


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda d: d["eval"].update(episodes=1), "episodes: 1 against 100"),
        (lambda d: d["eval"].update(first_seed=1000), "first_seed: 1000 against 0"),
        (lambda d: d["sets"].update(heldout=d["sets"]["test"]), "sets.heldout: {"),
        (lambda d: d["eval"].update(backend="mujoco"), "backend: 'mujoco' against 'kinematic'"),
        (lambda d: d["sets"]["test"].update(scenarios="wide"), "sets.test.scenarios"),
        (lambda d: d["sets"]["test"]["summary"].update(episodes=7), "sets.test.episodes"),
    ],
)
def test_runs_evaluated_on_other_episodes_are_not_pooled(tmp_path, change, named):
    write_result(tmp_path, seed=0)
    edit(write_result(tmp_path, seed=1), change)
    with pytest.raises(RunsError, match="other episodes") as error:
        load_runs(tmp_path)
    assert named in str(error.value) and "sac_seed1" in str(error.value)


def test_a_half_written_sweep_names_its_unfinished_trials(tmp_path, capsys):
    planned = ["sac_seed0", "sac_seed1", "td3_seed0", "td3_seed1"]
    (tmp_path / PLANNED_FILE).write_text(json.dumps({"trials": planned}))
    write_result(tmp_path, seed=0)
    write_result(tmp_path, row="td3", seed=0)
    (tmp_path / "runs" / "sac_seed1").mkdir()  # begun, killed before its result
    payload = aggregate_runs(tmp_path, log=print, reps=50)
    assert payload["unfinished"] == ["sac_seed1", "td3_seed1"]
    note = unfinished_note(payload)
    assert note is not None and "sac_seed1, td3_seed1" in note and "2 finished" in note
    assert note in capsys.readouterr().out


def test_a_search_names_its_missing_samples(tmp_path):
    (tmp_path / PLANNED_FILE).write_text(json.dumps({"samples": 5}))
    write_result(tmp_path, seed=0)
    assert load_runs(tmp_path)[1] == ["4 samples not started"]


@pytest.mark.parametrize(
    ("change", "key"),
    [
        (lambda d: d["trial"].pop("seed"), "trial.seed"),
        (lambda d: d.pop("training"), "training.num_timesteps"),
        (lambda d: d.pop("eval"), "eval.episodes"),
        (lambda d: d["sets"]["test"]["summary"].pop("success_rate"), "success_rate"),
        (lambda d: d.pop("model"), "model"),
        (lambda d: d["sets"]["test"]["summary"].update(success_rate=5.0), "a rate in [0, 1]"),
        (lambda d: d["trial"].update(seed="0"), "trial.seed' = '0'"),
        (lambda d: d.update(sets={}), "at least one episode set"),
        (lambda d: d["training"].update(wall_s=float("nan")), "training.wall_s"),
    ],
)
def test_a_malformed_result_is_named_by_file_and_key(tmp_path, capsys, change, key):
    write_result(tmp_path, seed=0)
    edit(write_result(tmp_path, seed=1), change)
    assert main(["bench", "--runs", str(tmp_path), "--out", str(tmp_path / "report")]) == 2
    err = capsys.readouterr().err
    assert "sac_seed1" in err and key in err and "Traceback" not in err
    assert not (tmp_path / "report").exists()
