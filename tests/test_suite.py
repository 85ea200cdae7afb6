"""The suite's named tasks: listed by ``siege-mj tasks``, registered as gym ids, and the same
episodes through every way of building them (gym.make, make_vec, PettingZoo, the runner behind
``siege-mj eval --task``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import siege_mj
from siege_mj.cli import main
from siege_mj.config import ConfigError, TaskConfig
from siege_mj.envs import siege_v1
from siege_mj.evaluation.policies import POLICY_FACTORIES, ActionPolicy
from siege_mj.evaluation.runner import evaluate
from siege_mj.task import suite
from siege_mj.task.worlds import OUTCOMES

SEEDS = range(2)


def test_tasks_lists_every_named_task_with_its_gym_id(capsys):
    assert main(["tasks", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [row["name"] for row in rows] == suite.names()
    assert len(rows) >= 10 and {row["tier"] for row in rows} == set(suite.TIERS)
    for row in rows:
        assert set(row) >= {"name", "tier", "n_pursuers", "gym_id", "description"}
        assert row["gym_id"] in gym.registry and row["gym_id"] == f"siege_mj/{row['name']}-v1"
        assert row["n_pursuers"] == suite.get(row["name"]).task.n_pursuers
    assert main(["tasks", "--tier", "physics"]) == 0
    table = capsys.readouterr().out
    assert "LowFriction" in table and "Random4" not in table


def fixed_actions(n: int, size: int):
    """A deterministic map of the observation to an action in [-1, 1]^(2n): the same episode
    wherever it is played."""
    weights = np.random.default_rng(n).normal(size=(2 * n, size)) / np.sqrt(size)
    return lambda obs: np.tanh(weights @ np.asarray(obs, np.float64)).astype(np.float32)


def through_gym(named: suite.NamedTask, backend: str, act) -> list[tuple[str, int]]:
    env = gym.make(named.gym_id, backend=backend)
    episodes = []
    for seed in SEEDS:
        obs, _ = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = env.step(act(obs))
            if terminated or truncated:
                episodes.append((OUTCOMES[info["outcome"]], int(info["siege_steps"])))
                break
    return episodes


def through_make_vec(named: suite.NamedTask, backend: str, act) -> list[tuple[str, int]]:
    envs = gym.make_vec(named.gym_id, num_envs=len(SEEDS), backend=backend)
    obs, _ = envs.reset(seed=list(SEEDS))
    ended: dict[int, tuple[str, int]] = {}
    while len(ended) < len(SEEDS):
        obs, _, terminated, truncated, info = envs.step(np.stack([act(o) for o in obs]))
        final = info.get("final_info", {})  # the worlds reset in the same step
        for w in np.flatnonzero(terminated | truncated):
            ended.setdefault(int(w), (OUTCOMES[final["outcome"][w]], int(final["siege_steps"][w])))
    return [ended[w] for w in range(len(SEEDS))]


def through_pettingzoo(named: suite.NamedTask, backend: str, act) -> list[tuple[str, int]]:
    env = siege_v1.parallel_env(task=named.name, backend=backend)
    episodes = []
    for seed in SEEDS:
        env.reset(seed=seed)
        while env.agents:
            action = act(env.state()).reshape(-1, 2)
            _, _, terms, truncs, infos = env.step(
                {agent: action[i] for i, agent in enumerate(env.agents)}
            )
            info = infos[env.possible_agents[0]]
            if any(terms.values()) or any(truncs.values()):
                episodes.append((OUTCOMES[info["outcome"]], int(info["siege_steps"])))
    return episodes


@pytest.mark.parametrize("name", suite.names())
def test_every_task_plays_the_same_episodes_every_way_it_is_built(name):
    named = suite.get(name)
    backend = "kinematic" if "kinematic" in named.backends else "mujoco"
    size = gym.make(named.gym_id, backend=backend).observation_space.shape[0]
    act = fixed_actions(named.n_pursuers, size)
    result = evaluate(ActionPolicy(act), named.task, backend, SEEDS, progress=False)
    expected = [(e["outcome"], e["steps"]) for e in result.per_episode]
    assert through_gym(named, backend, act) == expected
    assert through_make_vec(named, backend, act) == expected
    assert through_pettingzoo(named, backend, act) == expected


def test_eval_task_is_the_named_tasks_episodes(tmp_path, capsys):
    out = tmp_path / "e.json"
    argv = ["eval", "traditional", "--task", "Random4", "--episodes", "2", "--backend", "kinematic"]
    assert main([*argv, "--json", str(out), "--no-progress"]) == 0
    episodes = json.loads(out.read_text())["per_episode"]
    reference = evaluate("traditional", suite.get("Random4").task, "kinematic", SEEDS, False)
    assert episodes == json.loads(json.dumps(reference.per_episode))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--task", "Nope"], "unknown task 'Nope' (known: Paper, Random3"),
        (["--task", "Random3", "--scenarios", "paper"], "leave out --scenarios"),
        (["--task", "Random3", "--params", "p.toml"], "leave out --params"),
        (
            ["--task", "LowFriction", "--backend", "kinematic"],
            "runs on the mujoco or mujoco_warp backend only",
        ),
    ],
)
def test_task_option_errors_name_the_option(extra, message, capsys):
    assert main(["eval", "traditional", "--episodes", "1", *extra]) == 2
    assert message in capsys.readouterr().err


def test_adapters_take_a_task_name_and_refuse_what_is_not_one():
    assert siege_mj.dm_env(task="Latency").config.physics.actuation_latency_s == 0.1
    assert gym.make("siege_mj/Siege-v1", task="Random5").unwrapped.config.n_pursuers == 5
    with pytest.raises(ConfigError, match="for the start layout: scenarios='paper'"):
        gym.make("siege_mj/Siege-v1", task="paper")
    with pytest.raises(ConfigError, match="runs on the mujoco or mujoco_warp backend only"):
        gym.make("siege_mj/HeavyPayload-v1", backend="kinematic")
    with pytest.raises(TypeError, match="task options go in as keywords"):
        gym.make("siege_mj/Siege-v1", task=3)
    assert isinstance(suite.task_config(None, "mujoco"), TaskConfig)


def test_bench_on_a_named_task_records_it_and_skips_what_cannot_play_it(tmp_path, capsys):
    out = tmp_path / "bench"
    argv = ["bench", "--task", "Random4", "--episodes", "1", "--backend", "kinematic"]
    assert main([*argv, "--no-video", "--no-progress", "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert "--task Random4" in results["command"] and "--scenarios" not in results["command"]
    assert {"traditional", "team_ppo"} <= set(results["algorithms"])
    assert "trained with 3 pursuers; the task has 4" in results["skipped"]["attn_sac"]


def test_train_on_a_named_task_keeps_the_learners_reward_and_observation(tmp_path, monkeypatch):
    from test_readme_commands import tiny_config

    from siege_mj.config import load_train_config

    config = tiny_config("sac", tmp_path)
    _, configured = load_train_config(config)
    monkeypatch.chdir(tmp_path)
    argv = ["train", "sac", "--config", str(config), "--task", "Random4", "--out", "run"]
    assert main([*argv, "--no-progress"]) == 0
    _, trained = load_train_config(tmp_path / "run" / "config.toml")
    assert trained.n_pursuers == 4 and trained.scenarios == "random"
    assert (trained.reward, trained.observation) == (configured.reward, configured.observation)
    assert main(["train", "sac", "--task", "LowFriction", "--config", str(config)]) == 2


EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "encircle_policy.py"


def test_your_own_policy_as_module_function_through_eval_and_bench(tmp_path, capsys, monkeypatch):
    """The README's worked example: a file's function, and a module's, called with the task."""
    reference = f"{EXAMPLE}:make_policy"
    argv = ["--task", "Random4", "--episodes", "2", "--backend", "kinematic", "--no-progress"]
    assert main(["eval", reference, *argv, "--json", str(tmp_path / "e.json")]) == 0
    episodes = json.loads((tmp_path / "e.json").read_text())["per_episode"]
    assert len(episodes) == 2 and episodes[0]["steps"] > 1
    bench = tmp_path / "bench"
    assert main(["bench", "--algos", f"traditional,{reference}", *argv, "--no-video",
                 "--out", str(bench)]) == 0  # fmt: skip
    assert reference in json.loads((bench / "results.json").read_text())["algorithms"]
    (tmp_path / "mine.py").write_text(
        "import numpy as np\n"
        "def centralized(task):\n"
        "    return lambda obs: np.zeros(2 * task.n_pursuers, np.float32)\n"
        "def agents(task):\n"
        "    from siege_mj.evaluation.policies import AgentPolicy\n"
        "    return AgentPolicy.from_function(lambda ego: np.zeros((len(ego), 2)))\n"
        "def broken(task):\n"
        "    return 3\n"
        "def buggy(task):\n"
        "    return lambda obs: 1 / 0\n"
    )
    (tmp_path / "still.py").write_text(  # a dataclass: the file is imported as a module
        "import dataclasses\nimport numpy as np\n@dataclasses.dataclass\nclass Still:\n"
        "    n: int\n    def reset(self): pass\n"
        "    def commands(self, state, obs): return np.zeros((self.n, 2))\n"
        "def make(task): return Still(task.n_pursuers)\n"
    )
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    for name in ("mine:centralized", "mine:agents", "still.py:make"):
        assert main(["eval", name, *argv]) == 0
        assert capsys.readouterr().out.startswith(f"{name}: 2 episode(s)")
    for name, message in (
        ("mine:broken", "mine:broken: broken(task) returned a int"),
        ("mine:buggy", "mine:buggy: the policy raised ZeroDivisionError: division by zero"),
        ("mine:nothing", "mine has no function 'nothing'"),
        ("nowhere:fn", "importing nowhere failed: ModuleNotFoundError"),
        ("gone.py:fn", "gone.py:fn: no file gone.py"),
    ):
        assert main(["eval", name, *argv]) == 2
        assert message in capsys.readouterr().err


def test_render_and_gap_take_a_task(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    video = ["render", "traditional", "--task", "Random5", "--backend", "kinematic"]
    assert main([*video, "--max-frames", "3", "--out", "v.mp4"]) == 0
    assert (tmp_path / "v.mp4").stat().st_size > 0
    gap = ["gap", "traditional", "--task", "Random4", "--episodes", "1", "--no-progress"]
    assert main([*gap, "--frictions", "0.5", "--latencies", "0", "--out", "gap"]) == 0
    assert (tmp_path / "gap" / "gap.json").is_file()
    assert main([*gap, "--scenarios", "paper", "--out", "gap2"]) == 2  # the task fixes its starts


def test_every_hard_task_has_a_witness_that_shows_it_feasible_and_headroom():
    """benchmarks/hard_tier.py (results/suite/) measures the witness at 95-98 % and
    traditional_team at 0-2 % on the 100 test seeds; on the first 50, kinematic, each with room."""
    hard = suite.names("hard")
    assert len(hard) >= 4
    for name in hard:
        named = suite.get(name)
        assert named.witness in POLICY_FACTORIES, name  # scripted: not a learned checkpoint
        seeds = named.test_seeds[:50]
        witness = evaluate(named.witness, named.task, "kinematic", seeds, progress=False)
        assert witness.summary["success_rate"] >= 0.85, name
        scripted = evaluate("traditional_team", named.task, "kinematic", seeds, progress=False)
        assert scripted.summary["success_rate"] <= 0.3, name


def test_a_hard_task_and_only_a_hard_one_names_a_witness():
    with pytest.raises(ValueError, match="only a hard one, has a witness"):
        suite.NamedTask("X", "hard", "no witness", suite.TaskConfig())
    with pytest.raises(ValueError, match="only a hard one, has a witness"):
        suite.NamedTask("X", "classic", "a witness", suite.TaskConfig(), witness="planner")


def test_the_planner_reads_the_true_poses_the_others_the_measured_ones():
    named = suite.get("NoisySensing")
    true = evaluate("planner", named.task, "kinematic", range(3), progress=False)
    clean = dataclasses.replace(named.task, randomization=suite.TaskConfig().randomization)
    same = evaluate("traditional_team", clean, "kinematic", range(3), progress=False)
    # the noise changes nothing the planner reads: traditional_team's episodes without noise
    assert true.per_episode == same.per_episode


def test_the_scorecards_statistics():
    from siege_mj.evaluation.aggregate import interquartile_mean
    from siege_mj.reporting.scorecard import aggregate, probability_of_improvement

    perfect = aggregate([[True] * 5, [True] * 3])
    assert perfect["mean"] == perfect["iqm"] == 1.0 and perfect["mean_ci95"] == [1.0, 1.0]
    episodes = [[True, False, False, False], [True, True, False, False], [True] * 4, [False] * 4]
    rates = [0.25, 0.5, 1.0, 0.0]
    summary = aggregate(episodes)
    assert summary["tasks"] == 4 and summary["mean"] == pytest.approx(np.mean(rates))
    assert summary["iqm"] == interquartile_mean(np.array(rates))
    assert summary["mean_ci95"][0] < summary["mean"] < summary["mean_ci95"][1]
    assert aggregate(episodes) == summary  # seeded
    # per task 1/2 + (x - y)/2: a sure capture against a sure failure is 1, equal rates 1/2
    assert probability_of_improvement([1.0, 0.5], [0.0, 0.5]) == 0.75


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--task", "Random3"], "leave out --task"),
        (["--seed", "3"], "leave out --seed"),
        (["--randomize"], "leave out --randomize"),
    ],
)
def test_bench_suite_refuses_what_would_change_its_tasks(extra, message, capsys):
    assert main(["bench", "--suite", "hard", "--out", "/nonexistent/x", *extra]) == 2
    assert message in capsys.readouterr().err
