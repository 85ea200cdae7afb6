"""Bench, demo, statistics and plots."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from siege_mj import algorithms as registry
from siege_mj.cli import main
from siege_mj.config import TaskConfig
from siege_mj.evaluation import policies, statistics
from siege_mj.reporting.bench import (
    METRIC_KEYS,
    algorithm_metrics,
    bootstrap_ci,
    run_bench,
    scenario_fingerprint,
    select_algorithms,
)
from siege_mj.reporting.demo import run_demo
from siege_mj.reporting.plots import (
    CurveError,
    load_curve_file,
    load_run_curve,
    load_training_curve,
    training_curve_figure,
)
from siege_mj.reporting.video import read_video


class StartRecorder:
    """Drives straight ahead and remembers the state of every episode's first step."""

    def __init__(self) -> None:
        self.starts: list[np.ndarray] = []
        self._first = True

    def reset(self) -> None:
        self._first = True

    def commands(self, state, observation):
        if self._first:
            self.starts.append(np.vstack([state.pursuer_poses, state.target_pose[None]]))
            self._first = False
        return np.tile([0.3, 0.0], (len(state.pursuer_poses), 1))


@pytest.fixture
def nothing_shipped(monkeypatch):
    monkeypatch.setattr(policies, "SHIPPED_POLICIES", {})
    monkeypatch.setattr(policies, "SHIPPED_AGENT_POLICIES", {})


@pytest.fixture
def recorders(monkeypatch):
    made: dict[str, StartRecorder] = {}

    def factory(name):
        def make(task):
            made[name] = StartRecorder()
            return made[name]

        return make

    for name in ("rec_a", "rec_b"):
        monkeypatch.setitem(policies.POLICY_FACTORIES, name, factory(name))
    return made


# -- statistics ------------------------------------------------------------------------------


def test_bootstrap_ci_is_deterministic_and_contains_the_mean():
    values = np.random.default_rng(3).exponential(5.0, size=40)
    first = bootstrap_ci(values, n_resamples=2000, seed=0)
    assert first == bootstrap_ci(list(values), n_resamples=2000, seed=0)
    assert first != bootstrap_ci(values, n_resamples=2000, seed=1)
    low, high = first
    assert low < values.mean() < high
    # Roughly the normal-theory width (1.96 standard errors each side) for 40 samples.
    se = values.std(ddof=1) / np.sqrt(len(values))
    assert 0.7 * 3.92 * se < high - low < 1.3 * 3.92 * se


def test_bootstrap_ci_edge_cases():
    assert bootstrap_ci([]) is None
    assert bootstrap_ci([None, None]) is None
    assert bootstrap_ci([2.5]) == (2.5, 2.5)
    assert bootstrap_ci([1.0, 1.0, 1.0]) == (1.0, 1.0)
    with pytest.raises(ValueError):
        bootstrap_ci([1.0, float("nan")])


def test_algorithm_metrics_intervals():
    records = [
        {
            "seed": 0,
            "outcome": "captured",
            "success": True,
            "capture_time_s": 4.0,
            "formation_time_s": 3.0,
            "path_length_m": 1.0,
            "steps": 40,
        },
        {
            "seed": 1,
            "outcome": "collision",
            "success": False,
            "capture_time_s": None,
            "formation_time_s": None,
            "path_length_m": 2.0,
            "steps": 10,
        },
        {
            "seed": 2,
            "outcome": "captured",
            "success": True,
            "capture_time_s": 6.0,
            "formation_time_s": 5.0,
            "path_length_m": 3.0,
            "steps": 60,
        },
    ]
    m = algorithm_metrics(records)
    for key in METRIC_KEYS:
        assert f"{key}_ci95" in m
    assert m["success_rate"] == pytest.approx(2 / 3)
    assert m["success_rate_ci95"] == list(statistics.wilson_interval(2, 3))
    assert m["collision_rate_ci95"] == list(statistics.wilson_interval(1, 3))
    assert m["capture_time_s"] == pytest.approx(5.0)
    assert 4.0 <= m["capture_time_s_ci95"][0] <= 5.0 <= m["capture_time_s_ci95"][1] <= 6.0
    assert m["outcomes"] == {
        "captured": 2,
        "collision": 1,
        "too_far": 0,
        "escaped": 0,
        "timeout": 0,
    }


# -- algorithm selection ---------------------------------------------------------------------


def test_default_algorithms_skip_unshipped(nothing_shipped):
    algorithms, skipped = select_algorithms(None)
    assert [a.name for a in algorithms] == ["traditional"]
    assert set(skipped) == set(registry.names())  # every registered algorithm
    assert all("no shipped checkpoint" in reason for reason in skipped.values())


def test_shipped_checkpoints_join_the_default(monkeypatch, tmp_path):
    fake = tmp_path / "sac.policy.pt"
    fake.write_bytes(b"not really a policy")
    monkeypatch.setattr(policies, "SHIPPED_POLICIES", {"sac": fake})
    monkeypatch.setattr(policies, "SHIPPED_AGENT_POLICIES", {})
    algorithms, skipped = select_algorithms(None)
    assert [a.name for a in algorithms] == ["traditional", "sac"]
    assert algorithms[1].source["kind"] == "shipped" and len(algorithms[1].source["sha256"]) == 64
    assert set(skipped) == set(registry.names()) - {"sac"}


def test_shipped_team_actors_of_registered_algorithms_join_the_default():
    """The shipped team_ppo (an .agent.pt) is in the default list; a clone that is no registered
    algorithm (team_bc) is not, and only algorithms with nothing shipped are skipped."""
    algorithms, skipped = select_algorithms(None)
    names = [a.name for a in algorithms]
    assert names[0] == "traditional" and "team_ppo" in names and "team_bc" not in names
    assert {*names, *skipped} >= set(registry.names())
    assert not set(names) & set(skipped)
    assert all(algo in policies.SHIPPED_POLICIES or algo in policies.SHIPPED_AGENT_POLICIES
               for algo in names[1:])  # fmt: skip


def test_named_unshipped_algorithm_is_an_error(nothing_shipped, tmp_path, capsys):
    rc = main(
        ["bench", "--algos", "traditional,attn_sac", "--episodes", "1", "--out", str(tmp_path)]
    )
    assert rc == 2
    assert "attn_sac has no shipped checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "results.json").exists()


def test_unknown_algorithm_is_an_error(tmp_path, capsys):
    rc = main(["bench", "--algos", "nope", "--episodes", "1", "--out", str(tmp_path)])
    assert rc == 2
    assert "unknown algorithm 'nope'" in capsys.readouterr().err


# -- the bench run ---------------------------------------------------------------------------


def test_bench_writes_every_metric_and_identical_episodes(tmp_path, nothing_shipped, recorders):
    out = tmp_path / "bench"
    task = TaskConfig(scenarios="random")
    results = run_bench(
        out,
        algos=["traditional", "rec_a", "rec_b"],
        episodes=3,
        seed=5,
        task_config=task,
        backend="kinematic",
        video=True,
        video_tile=(160, 120),
        progress=False,
        log=lambda *_: None,
    )
    data = json.loads((out / "results.json").read_text())
    assert data == json.loads(json.dumps(results))
    assert list(data["algorithms"]) == ["traditional", "rec_a", "rec_b"]
    for name, entry in data["algorithms"].items():
        metrics = entry["metrics"]
        for key in METRIC_KEYS:
            assert key in metrics, (name, key)
            assert f"{key}_ci95" in metrics, (name, key)
        assert [r["seed"] for r in entry["per_episode"]] == [5, 6, 7]
    # The identical episodes: both recorders saw exactly the same starts (3 evaluated episodes,
    # then the video's replay of the first one).
    starts_a, starts_b = recorders["rec_a"].starts, recorders["rec_b"].starts
    assert len(starts_a) == len(starts_b) == 4
    for a, b in zip(starts_a, starts_b, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(starts_a[3], starts_a[0])
    assert not np.array_equal(starts_a[0], starts_a[1])
    assert data["scenarios_sha256"] == scenario_fingerprint(task, [5, 6, 7])
    # Provenance.
    assert data["command"].startswith(
        "siege-mj bench --algos traditional,rec_a,rec_b --episodes 3 --seed 5"
    )
    assert data["backend"] == "kinematic"
    for key in ("observation", "reward", "evader_strategy", "physics", "task"):
        assert key in data["config"]
    assert data["siege_mj_version"]
    assert set(data["skipped"]) == set()  # named explicitly: nothing skipped
    # Markdown: our table and the paper's.
    md = (out / "results.md").read_text()
    assert "| traditional | 3 |" in md and "| rec_b | 3 |" in md
    assert "Table 2" in md and "Traditional: `traditional`" in md and "92%" in md
    # HTML: self-contained (no network) and every referenced file exists.
    page = (out / "index.html").read_text()
    assert "http://" not in page and "https://" not in page
    refs = re.findall(r'(?:src|poster|href)="([^"]+)"', page)
    assert {"episode.mp4", "episode.png", "bench.png", "results.json"} <= set(refs)
    for ref in refs:
        assert (out / ref).is_file(), ref
    assert read_video(out / "episode.mp4")[0].shape[1:] == (120, 3 * 160 + 4, 3)


def test_bench_cli_default_skips_with_a_note(tmp_path, nothing_shipped, capsys):
    rc = main(
        [
            "bench",
            "--episodes",
            "2",
            "--backend",
            "kinematic",
            "--no-video",
            "--no-progress",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out
    assert "note: skipping attn_sac" in out
    data = json.loads((tmp_path / "results.json").read_text())
    assert list(data["algorithms"]) == ["traditional"]
    assert set(data["skipped"]) == set(registry.names())
    assert "attn_sac" in (tmp_path / "index.html").read_text()
    assert "--no-video" in data["command"]


# -- demo ------------------------------------------------------------------------------------


def test_demo_small_run(tmp_path, nothing_shipped):
    lines: list[str] = []
    payload = run_demo(
        tmp_path / "demo", episodes=1, max_frames=5, progress=False, log=lines.append
    )
    out = tmp_path / "demo"
    for name in (
        "index.html",
        "demo.mp4",
        "demo.png",
        "metrics.json",
        "trajectories.png",
        "distances_angles.png",
    ):
        assert (out / name).is_file(), name
    video, _ = read_video(out / "demo.mp4")
    assert video.shape == (5 + 15, 360, 480, 3)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["paper_scenario"]["traditional"]["outcome"] == "captured"
    assert metrics["random_scenarios"]["algorithms"]["traditional"]["metrics"]["episodes"] == 1
    assert metrics["backend"] == "mujoco" and payload["wall_s"] > 0
    assert any("traditional alone" in line for line in lines)
    assert any(line.startswith("demo wall time") for line in lines)
    page = (out / "index.html").read_text()
    assert "traditional alone" in page and "https://" not in page
    # traditional_team plays the six-pursuer clip even with nothing shipped
    assert list(metrics["team_scenario"]["episodes"]) == ["traditional_team"]
    assert (out / "team_n6.mp4").is_file() and (out / "team_n6.png").is_file()
    n6 = metrics["team_random_scenarios"]
    assert n6["n_pursuers"] == 6 and list(n6["algorithms"]) == ["traditional_team"]
    assert "6 pursuers" in page and 'class="note"' not in page


# -- training curves -------------------------------------------------------------------------


def test_training_curve_from_run_files(tmp_path):
    (tmp_path / "eval_history.json").write_text(
        json.dumps([{"step": 20000, "success_rate": 0.1}, {"step": 40000, "success_rate": 0.4}])
    )
    (tmp_path / "monitor_0.monitor.csv").write_text(
        '#{"t_start": 0}\nr,l,t,outcome\n-5.0,100,1.0,too_far\n-3.0,50,3.0,collision\n'
    )
    (tmp_path / "monitor_1.monitor.csv").write_text(
        '#{"t_start": 0}\nr,l,t,outcome\n-4.0,80,2.0,timeout\n'
    )
    curve = load_run_curve(tmp_path)
    assert curve["steps"] == [20000, 40000] and curve["success_rate"] == [0.1, 0.4]
    assert curve["episode_reward_steps"] == [100, 180, 230]  # merged by end time
    assert curve["episode_reward"] == [-5.0, -4.0, -3.0]
    fig = training_curve_figure({"sac": curve})
    reward_ax, success_ax = fig.axes
    np.testing.assert_allclose(reward_ax.lines[0].get_ydata(), [-5.0, -4.5, -4.0])  # trailing mean
    np.testing.assert_allclose(success_ax.lines[0].get_ydata(), [10, 40])
    (tmp_path / "sac_curve.json").write_text(json.dumps(curve))
    assert load_curve_file(tmp_path / "sac_curve.json") == curve


def test_training_curve_errors(tmp_path):
    (tmp_path / "bad.csv").write_text("r,l,t\nx,1,2\n")
    with pytest.raises(CurveError, match="row 2"):
        load_training_curve(None, [tmp_path / "bad.csv"])
    (tmp_path / "c.json").write_text(json.dumps({"steps": [1, 2], "success_rate": [0.5]}))
    with pytest.raises(CurveError, match="steps has 2 values"):
        load_curve_file(tmp_path / "c.json")
    with pytest.raises(CurveError, match="not a training run folder"):
        load_run_curve(tmp_path)


@pytest.mark.parametrize(
    "option",
    [["--episodes", "1000"], ["--seed", "5"], ["--scenarios", "wide"], ["--backend", "kinematic"],
     ["--randomize"], ["--gap"], ["--suite", "classic"], ["--task", "Random3"]],
)  # fmt: skip
def test_runs_refuses_evaluation_options_it_would_ignore(tmp_path, capsys, option):
    """bench --runs aggregates what the sweep's trials evaluated: `--episodes 1000` there would
    change nothing while the command said it had."""
    assert main(["bench", "--runs", str(tmp_path), *option]) == 2
    err = capsys.readouterr().err
    assert f"leave out {option[0]}" in err and "[eval]" in err
    assert not (tmp_path / "report").exists()
