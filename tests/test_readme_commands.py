"""Every command of the README's table runs, as a user types it, with its smallest flags.

The table is read from README.md: a command added there without a smoke run here fails
:func:`test_every_readme_command_has_a_smoke_run`. Each smoke run is ``siege-mj`` as
typed, over every registered algorithm where the command takes one (``train`` and ``eval`` of
each, ``perf --quick`` times each), so that a new algorithm, option or backend that breaks a
command cannot land. ``eval`` and ``perf`` run the installed CLI in a subprocess, as typed (``perf``
sets torch's threads); the others call its ``main`` in this process (``--debug``: an error raises
with its traceback), which spares an interpreter and torch start-up each.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from siege_mj import algorithms
from siege_mj.cli import main
from siege_mj.config import config_to_toml, load_train_config
from siege_mj.evaluation.policies import SHIPPED_AGENT_POLICIES, SHIPPED_POLICIES
from siege_mj.task import suite
from siege_mj.training.registry import is_team_algorithm

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SIEGE_MJ = (sys.executable, "-m", "siege_mj.cli")
BIG_SEED = "1180591620717411303424"  # 2**70: seeds of any size are reduced, not refused


def readme_commands() -> set[str]:
    """The commands of the README's table: ``NAME`` or ``NAME --flag`` where one command has
    several rows (``bench``, ``bench --runs`` and ``bench --suite``)."""
    found = set()
    for line in README.read_text().splitlines():
        match = re.match(r"\| `siege-mj (\w+)((?: --\w[\w-]*)?)", line)
        if match:
            flag = match.group(2) if match.group(2) in (" --runs", " --suite") else ""
            found.add(match.group(1) + flag)
    return found


def siege_mj(*argv: str, cwd: Path, timeout_s: float = 600) -> subprocess.CompletedProcess:
    """Run ``siege-mj ARGV`` in ``cwd``; assert exit 0 and no traceback."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(
        [*SIEGE_MJ, *argv], cwd=cwd, capture_output=True, text=True, timeout=timeout_s, env=env,
        check=False,
    )  # fmt: skip
    assert done.returncode == 0, f"siege-mj {' '.join(argv)}: exit {done.returncode}\n{done.stderr}"
    assert "Traceback" not in done.stderr, done.stderr
    return done


def siege_mj_here(*argv: str, cwd: Path, monkeypatch, capsys) -> str:
    """Run ``siege-mj ARGV`` through the CLI's ``main`` in this process, in ``cwd``; assert exit 0
    and return what it printed."""
    monkeypatch.chdir(cwd)
    capsys.readouterr()
    assert main(["--debug", *argv]) == 0, f"siege-mj {' '.join(argv)}"
    return capsys.readouterr().out


# The smoke run of each README command: a test here, or one elsewhere that already runs the command
# through the CLI (the sweep's kill-and-resume test runs ``sweep`` and ``bench --runs``).
HERE = Path(__file__).name
SWEEP_TEST = "test_sweep.py::test_tiny_sweep_resumes_after_sigkill_to_the_same_aggregate"
SMOKE = {
    "replay": f"{HERE}::test_excite_replay_calibrate",
    "excite": f"{HERE}::test_excite_replay_calibrate",
    "calibrate": f"{HERE}::test_excite_replay_calibrate",
    "eval": f"{HERE}::test_train_then_eval_every_algorithm",
    "train": f"{HERE}::test_train_then_eval_every_algorithm",
    "gap": f"{HERE}::test_gap_and_render",
    "render": f"{HERE}::test_gap_and_render",
    "bench": f"{HERE}::test_bench_and_demo",
    "demo": f"{HERE}::test_bench_and_demo",
    "perf": f"{HERE}::test_perf_quick",
    "tasks": "test_suite.py::test_tasks_lists_every_named_task_with_its_gym_id",
    "sweep": SWEEP_TEST,
    "bench --runs": SWEEP_TEST,
    "bench --suite": f"{HERE}::test_bench_suite",
    "view": "test_view.py::test_cli_view_stops_cleanly_on_sigint",
    "import": "test_importers.py::test_mrclam_cli_round_trip_and_one_line_errors",
    "predict": "test_predict.py::test_predict_cli_json",
}


def string_constants(test: str) -> set[str]:
    """The string literals in the body of ``file.py::test_name`` (its CLI arguments)."""
    file, name = test.split("::")
    tree = ast.parse((Path(__file__).parent / file).read_text())
    (function,) = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == name]
    return {
        n.value
        for n in ast.walk(function)
        if isinstance(n, ast.Constant) and isinstance(n.value, str)
    }


def test_every_readme_command_has_a_smoke_run():
    commands = readme_commands()
    assert len(commands) >= 12, commands  # the table was read
    missing = sorted(commands - set(SMOKE))
    assert not missing, f"README commands without a smoke run in {HERE}: {missing}"
    for command, test in SMOKE.items():
        # the test passes the command's words to the CLI
        assert set(command.split()) <= string_constants(test), f"{test} does not run {command}"


@pytest.mark.slow
def test_excite_replay_calibrate(tmp_path, monkeypatch, capsys):
    here = {"cwd": tmp_path, "monkeypatch": monkeypatch, "capsys": capsys}
    siege_mj_here(
        "excite", "--params", "wheel_friction", "--duration-s", "6", "--out", "cmds.csv", **here
    )
    siege_mj_here("replay", "cmds.csv", "--backend", "mujoco", "--out", "traj.csv", **here)
    siege_mj_here(
        "calibrate", "traj.csv", "--params", "wheel_friction", "--accept-poor-fit",
        "--out", "fitted.toml", **here,
    )  # fmt: skip
    assert "wheel_friction" in (tmp_path / "fitted.toml").read_text()


def tiny_config(algo: str, folder: Path) -> Path:
    """``algo``'s baseline config cut to a few hundred kinematic steps, written as TOML."""
    train, task = load_train_config(algorithms.get(algo).baseline_config)
    small = {
        "backend": "kinematic",
        "n_envs": 1,
        "eval_episodes": 2,
        "net_arch": tuple(32 for _ in train.net_arch),
    }
    if is_team_algorithm(algo):
        small |= {"total_steps": 200, "team_sizes": (3,), "vf_warmup_steps": 0}
        from siege_mj.algorithms.hyperparameters import PPO

        ppo = isinstance(train.hp, PPO)
        small |= {"n_steps": 32, "batch_size": 32} if ppo else {}
        small |= {"learning_starts": 50, "buffer_size": 1000} if not ppo else {}
        small |= {"eval_every_steps": 100, "checkpoint_every_steps": 100}
    else:
        small |= {
            "total_steps": 200, "learning_starts": 50, "batch_size": 32, "buffer_size": 1000,
            "demo_transitions": 0, "bc_pretrain_steps": 0, "critic_warmup_steps": 0,
            "bc_weight": 0.0, "eval_every_steps": 100, "checkpoint_every_steps": 100,
        }  # fmt: skip
    # an initial team actor fixes the width: keep the baseline's
    if getattr(train.hp, "init_policy", ""):
        small.pop("net_arch")
    path = folder / f"{algo}.toml"
    path.write_text(config_to_toml(dataclasses.replace(train, **small), task))
    return path


@pytest.mark.slow
@pytest.mark.parametrize("algo", algorithms.names())
def test_train_then_eval_every_algorithm(tmp_path, algo, monkeypatch, capsys):
    config = tiny_config(algo, tmp_path)
    here = {"cwd": tmp_path, "monkeypatch": monkeypatch, "capsys": capsys}
    siege_mj_here("train", algo, "--config", str(config), "--out", "run", **here)
    suffix = "agent.pt" if is_team_algorithm(algo) else "policy.pt"
    policy = tmp_path / "run" / f"final.{suffix}"
    assert policy.is_file()
    out = siege_mj_here(
        "eval", str(policy), "--episodes", "2", "--backend", "kinematic", "--json", "e.json", **here
    )
    assert "success" in out
    assert len(json.loads((tmp_path / "e.json").read_text())["per_episode"]) == 2


def test_eval_takes_seeds_of_any_size_and_the_shipped_team_policy(tmp_path):
    siege_mj("eval", "traditional", "--episodes", "2", "--seed", BIG_SEED, cwd=tmp_path)
    siege_mj("eval", "team_ppo", "--episodes", "2", "--backend", "kinematic", cwd=tmp_path)


def test_gap_and_render(tmp_path, monkeypatch, capsys):
    here = {"cwd": tmp_path, "monkeypatch": monkeypatch, "capsys": capsys}
    siege_mj_here(
        "gap", "traditional", "--episodes", "2", "--frictions", "0.5", "--latencies", "0",
        "--out", "gap", **here,
    )  # fmt: skip
    siege_mj_here("render", "traditional,team_ppo", "--max-frames", "3", "--out", "v.mp4", **here)
    assert (tmp_path / "v.mp4").stat().st_size > 0


@pytest.mark.slow
def test_bench_and_demo(tmp_path, monkeypatch, capsys):
    here = {"cwd": tmp_path, "monkeypatch": monkeypatch, "capsys": capsys}
    siege_mj_here("bench", "--episodes", "2", "--no-video", "--out", "bench", **here)
    results = json.loads((tmp_path / "bench" / "results.json").read_text())
    assert "team_ppo" in results["algorithms"]  # the shipped team actor is in the default list
    # the demo shows the shipped team policy beside the others, and at n = 6 beside
    # traditional_team; nothing shipped is reported missing
    out = siege_mj_here("demo", "--out", "demo", "--episodes", "1", "--max-frames", "3", **here)
    metrics = json.loads((tmp_path / "demo" / "metrics.json").read_text())
    assert {"traditional", "attn_sac", "team_ppo"} <= set(metrics["paper_scenario"])
    team = metrics["team_scenario"]["episodes"]
    assert list(team) == ["team_ppo", "traditional_team"]
    assert team["team_ppo"]["outcome"] == "captured"
    assert list(metrics["team_random_scenarios"]["algorithms"]) == list(team)
    shipped = {*SHIPPED_POLICIES, *SHIPPED_AGENT_POLICIES}
    assert not set(metrics["skipped"]) & shipped
    notes = [line for line in out.splitlines() if line.startswith("note:")]
    assert not any(re.search(rf"\b{name}\b", note) for note in notes for name in shipped), notes
    assert (tmp_path / "demo" / "team_n6.mp4").stat().st_size > 0


@pytest.mark.slow
def test_perf_quick(tmp_path):
    siege_mj(
        "perf", "--quick", "--repeats", "1", "--no-progress", "--json", "perf.json", cwd=tmp_path
    )
    rows = {row["what"] for row in json.loads((tmp_path / "perf.json").read_text())["rows"]}
    assert {f"training {name}" for name in algorithms.names()} <= rows
    from siege_mj.sim.warp_backend import warp_available

    if warp_available():  # the [warp] extra: its part runs too
        assert any(row.startswith("MuJoCo Warp") and "2 worlds" in row for row in rows)


def test_bench_suite(tmp_path, monkeypatch, capsys):
    here = {"cwd": tmp_path, "monkeypatch": monkeypatch, "capsys": capsys}
    siege_mj_here(
        "bench", "--suite", "hard", "--episodes", "2", "--backend", "kinematic", "--out", "sc",
        "--no-progress", **here,
    )  # fmt: skip
    card = json.loads((tmp_path / "sc" / "scorecard.json").read_text())
    assert list(card["tasks"]) == suite.names("hard")
    assert "planner" in card["policies"] and card["leaderboard"][0]["tasks"] >= 1
    assert (tmp_path / "sc" / "index.html").stat().st_size > 0
