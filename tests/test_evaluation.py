"""Evaluation: Wilson interval, metrics, Eval JSON, `siege-mj eval`, determinism, policies."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import siege_mj
from siege_mj import cli
from siege_mj.config import TaskConfig
from siege_mj.evaluation import policies, statistics
from siege_mj.evaluation.policies import ActionPolicy, PolicyError, resolve_policy
from siege_mj.evaluation.runner import evaluate, run_episode
from siege_mj.evaluation.statistics import (
    PER_EPISODE_KEYS,
    SUMMARY_KEYS,
    summarize,
    wilson_interval,
)
from siege_mj.task.task import SiegeTask

SHORT = dataclasses.replace(TaskConfig(), max_steps=40)


class StandStill:
    """Pursuers never move: episodes end by the target escaping, too far or timeout."""

    def reset(self) -> None:
        pass

    def commands(self, state, observation):
        return np.zeros((len(state.pursuer_poses), 2))


class WobblyPursuit:
    """Steers at the target with a wobble that depends on the step count (reset per episode)."""

    def __init__(self) -> None:
        self.step = 0

    def reset(self) -> None:
        self.step = 0

    def commands(self, state, observation):
        self.step += 1
        offset = state.target_pose[:2] - state.pursuer_poses[:, :2]
        error = np.arctan2(offset[:, 1], offset[:, 0]) - state.pursuer_poses[:, 2]
        error = (error + np.pi) % (2 * np.pi) - np.pi
        wobble = 0.6 * np.sin(0.4 * self.step + np.arange(len(error)))
        return np.c_[np.full(len(error), 0.3), np.clip(2.0 * error + wobble, -1, 1)]


@pytest.fixture
def stand_still_registered(monkeypatch):
    monkeypatch.setitem(policies.POLICY_FACTORIES, "stand_still", lambda task: StandStill())


# -- Wilson interval -------------------------------------------------------------------------


def test_wilson_known_value():
    low, high = wilson_interval(8, 10)
    assert low == pytest.approx(0.4902, abs=5e-4)
    assert high == pytest.approx(0.9433, abs=5e-4)
    # 66/100, the paper's Traditional row: a textbook value.
    assert wilson_interval(66, 100) == pytest.approx((0.5627, 0.7454), abs=5e-4)


def test_wilson_edges_and_symmetry():
    z2 = 1.959963984540054**2
    assert wilson_interval(0, 10) == (0.0, pytest.approx(z2 / (10 + z2)))
    low, high = wilson_interval(10, 10)
    assert high == 1.0 and low == pytest.approx(10 / (10 + z2))
    for k in range(11):
        lo, hi = wilson_interval(k, 10)
        mirror_lo, mirror_hi = wilson_interval(10 - k, 10)
        assert 0.0 <= lo <= k / 10 <= hi <= 1.0
        assert lo == pytest.approx(1 - mirror_hi) and hi == pytest.approx(1 - mirror_lo)


@pytest.mark.parametrize(("successes", "n"), [(0, 0), (3, 2), (-1, 5)])
def test_wilson_rejects_bad_counts(successes, n):
    with pytest.raises(ValueError):
        wilson_interval(successes, n)


# -- metrics ---------------------------------------------------------------------------------


def _record(seed, outcome, capture=None, formation=None, path=1.0, steps=10):
    return {
        "seed": seed,
        "outcome": outcome,
        "success": outcome == "captured",
        "capture_time_s": capture,
        "formation_time_s": formation,
        "path_length_m": path,
        "steps": steps,
    }


def test_summarize_means_and_rates():
    records = [
        _record(0, "captured", capture=10.0, formation=4.0, path=3.0),
        _record(1, "captured", capture=20.0, formation=None, path=4.0),
        _record(2, "escaped", formation=8.0, path=2.0),
        _record(3, "collision", path=1.0),
        _record(4, "too_far", path=0.0),
        _record(5, "timeout", path=2.0),
        _record(6, "timeout", path=2.0),
        _record(7, "escaped", path=2.0),
    ]
    s = summarize(records)
    assert list(s) == list(SUMMARY_KEYS)
    assert s["episodes"] == 8
    assert s["success_rate"] == 0.25
    assert s["success_rate_ci95"] == list(wilson_interval(2, 8))
    assert s["capture_time_s"] == 15.0  # successes only
    assert s["formation_time_s"] == 6.0  # episodes where it formed
    assert s["path_length_m"] == 2.0
    assert (s["collision_rate"], s["too_far_rate"]) == (0.125, 0.125)
    assert (s["escape_rate"], s["timeout_rate"]) == (0.25, 0.25)


def test_summarize_times_without_data_are_none():
    s = summarize([_record(0, "escaped"), _record(1, "timeout")])
    assert s["capture_time_s"] is None and s["formation_time_s"] is None
    assert s["success_rate_ci95"][0] == 0.0


def test_episode_record_averages_pursuer_paths():
    metrics = {
        "seed": 3,
        "outcome": "captured",
        "success": True,
        "steps": 12,
        "duration_s": 1.2,
        "capture_time_s": 1.2,
        "formation_time_s": 0.5,
        "path_length_m": [1.0, 2.0, 6.0],
    }
    record = statistics.episode_record(metrics)
    assert list(record) == list(PER_EPISODE_KEYS)
    assert record["path_length_m"] == 3.0 and record["seed"] == 3 and record["steps"] == 12


# -- the Eval JSON ---------------------------------------------------------------------------


def test_eval_json_has_every_key_and_round_trips(tmp_path):
    task = dataclasses.replace(TaskConfig(), scenarios="paper")
    result = evaluate(StandStill(), task, "kinematic", [4, 5], progress=False, policy_name="still")
    payload = result.to_json()
    assert set(payload) == {*SUMMARY_KEYS, "per_episode", "config"}
    assert [set(r) for r in payload["per_episode"]] == [set(PER_EPISODE_KEYS)] * 2
    assert [r["seed"] for r in payload["per_episode"]] == [4, 5]
    assert all(r["outcome"] in ("escaped", "too_far", "timeout") for r in payload["per_episode"])
    config = payload["config"]
    for key in (
        "policy",
        "backend",
        "scenarios",
        "seeds",
        "observation",
        "reward",
        "evader_strategy",
    ):
        assert key in config
    assert config["policy"] == "still" and config["backend"] == "kinematic"
    assert config["seeds"] == {"first": 4, "count": 2}
    assert config["n_pursuers"] == 3 and config["physics"] == dataclasses.asdict(task.physics)
    assert config["siege_mj_version"] == siege_mj.__version__
    assert json.loads(json.dumps(payload)) == payload

    out = tmp_path / "sub" / "eval.json"
    result.write_json(out)
    assert json.loads(out.read_text()) == payload
    assert [p.name for p in out.parent.iterdir()] == ["eval.json"]  # no temporary left behind


def test_non_contiguous_seeds_are_listed():
    result = evaluate(StandStill(), SHORT, "kinematic", [7, 3], progress=False)
    assert result.config["seeds"] == {"first": 7, "count": 2, "list": [7, 3]}


# -- the command line ------------------------------------------------------------------------


def test_cli_eval_writes_json(tmp_path, capsys, stand_still_registered):
    out = tmp_path / "eval.json"
    argv = ["eval", "stand_still", "--episodes", "3", "--seed", "5", "--backend", "kinematic"]
    assert cli.main([*argv, "--json", str(out)]) == 0
    payload = json.loads(out.read_text())
    assert payload["episodes"] == 3
    assert [r["seed"] for r in payload["per_episode"]] == [5, 6, 7]
    assert (
        payload["config"]["scenarios"] == "random" and payload["config"]["backend"] == "kinematic"
    )
    text = capsys.readouterr().out
    assert "success" in text and "95% CI" in text and str(out) in text


def test_cli_eval_config_and_params(tmp_path, stand_still_registered):
    config = tmp_path / "task.toml"
    config.write_text('[task]\nscenarios = "paper"\nmax_steps = 7\nobservation = "paper_bearing"\n')
    params = tmp_path / "physics.toml"
    params.write_text("[physics]\nwheel_friction = 0.7\n")
    out = tmp_path / "eval.json"
    argv = [
        "eval",
        "stand_still",
        "--episodes",
        "1",
        "--backend",
        "kinematic",
        "--config",
        str(config),
    ]
    assert cli.main([*argv, "--params", str(params), "--json", str(out)]) == 0
    payload = json.loads(out.read_text())
    assert payload["config"]["scenarios"] == "paper"
    assert payload["config"]["observation"] == "paper_bearing"
    assert payload["config"]["physics"]["wheel_friction"] == 0.7
    assert payload["per_episode"][0]["steps"] == 7 and payload["timeout_rate"] == 1.0


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("siege-mj eval: error: ")
    assert "\n" not in err and "Traceback" not in err
    return err


def test_cli_unknown_policy(capsys):
    assert cli.main(["eval", "no_such_policy", "--episodes", "1", "--backend", "kinematic"]) == 2
    err = _one_line_error(capsys)
    assert "no_such_policy" in err and "traditional" in err


def test_cli_malformed_scenario_file(tmp_path, capsys, stand_still_registered):
    good = {
        "target": [0.5, 0.5, 0.0],
        "pursuers": [[0.9, 1.0, 0.0], [-0.1, 0.5, 0.0], [0.0, 0.0, 0.0]],
    }
    bad = {"target": [0.5, 0.5, 0.0], "pursuers": [[0.9, 1.0, 0.0], [-0.1, 0.5]]}
    path = tmp_path / "scenarios.json"
    path.write_text(json.dumps({"scenarios": [good, bad]}))
    argv = ["eval", "stand_still", "--episodes", "1", "--backend", "kinematic"]
    assert cli.main([*argv, "--scenarios", str(path)]) == 2
    assert "scenarios[1]" in _one_line_error(capsys)


def test_cli_bad_toml(tmp_path, capsys, stand_still_registered):
    path = tmp_path / "task.toml"
    path.write_text("[task]\nn_pursuers = \n")
    assert cli.main(["eval", "stand_still", "--backend", "kinematic", "--config", str(path)]) == 2
    assert str(path) in _one_line_error(capsys)
    path.write_text("[task]\nbogus_key = 1\n")
    assert cli.main(["eval", "stand_still", "--backend", "kinematic", "--config", str(path)]) == 2
    assert "bogus_key" in _one_line_error(capsys)


def test_cli_rejects_zero_episodes(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["eval", "traditional", "--episodes", "0"])
    assert exc.value.code == 2
    assert "--episodes" in capsys.readouterr().err


# -- running ---------------------------------------------------------------------------------


def test_same_seeds_give_identical_results():
    """Two runs with one (stateful) policy object agree, and so does the reversed seed order:
    neither the task nor the policy carries state from one episode into the next."""
    policy = WobblyPursuit()
    seeds = [0, 1, 2]
    first = evaluate(policy, SHORT, "mujoco", seeds, progress=False).per_episode
    second = evaluate(policy, SHORT, "mujoco", seeds, progress=False).per_episode
    reverse = evaluate(policy, SHORT, "mujoco", seeds[::-1], progress=False).per_episode
    assert first == second
    assert first == reverse[::-1]
    assert len({r["path_length_m"] for r in first}) == 3  # the seeds really differ


def test_action_policy_uses_the_env_action_map():
    task = SiegeTask(SHORT, "kinematic")
    still = run_episode(task, ActionPolicy(lambda obs: -np.ones(6)), 3)
    assert still == run_episode(task, StandStill(), 3)
    assert still["path_length_m"] == [0.0, 0.0, 0.0]
    seen = []
    policy = ActionPolicy(lambda obs: seen.append(obs.copy()) or np.tile([1.0, 0.0], 3))
    moved = run_episode(task, policy, 3)
    assert min(moved["path_length_m"]) > 0.0
    assert seen[0].shape == (16,) and np.array_equal(seen[0], task.reset(3)[0])


def test_run_episode_rejects_bad_command_shape():
    class Bad(StandStill):
        def commands(self, state, observation):
            return np.zeros(6)

    with pytest.raises(ValueError, match="shape"):
        run_episode(SiegeTask(SHORT, "kinematic"), Bad(), 0)


def test_resolve_policy_errors(tmp_path):
    with pytest.raises(PolicyError, match=r"'nope'.*traditional"):
        resolve_policy("nope", SHORT)
    with pytest.raises(PolicyError, match="not found"):
        resolve_policy(str(tmp_path / "missing.zip"), SHORT)
    not_zip = tmp_path / "model.zip"
    not_zip.write_text("hello")
    with pytest.raises(PolicyError, match="not a stable-baselines3"):
        resolve_policy(str(not_zip), SHORT)


def test_shipped_names_resolve_to_checkpoints(monkeypatch, tmp_path):
    target = tmp_path / "shipped.policy.pt"
    target.write_text("not a policy")
    monkeypatch.setitem(policies.SHIPPED_POLICIES, "demo_policy", target)
    assert "demo_policy" in policies.known_policy_names()
    with pytest.raises(PolicyError, match=r"shipped\.policy\.json: missing"):
        resolve_policy("demo_policy", SHORT)


def _tiny_model(algo: str, critic: str, task: TaskConfig):
    from siege_mj import algorithms
    from siege_mj.config import TrainConfig
    from siege_mj.training.run import make_vec_env

    train = TrainConfig(algo=algo, backend="kinematic", net_arch=(8,), critic=critic)
    return train, algorithms.get(algo).build(
        train, task, make_vec_env(train, task, 0, None), 0, None
    )


@pytest.mark.parametrize(
    ("algo", "critic"), [("attn_sac", "paper"), ("attn_sac", "entity"), ("sac", "-"), ("td3", "-")]
)
def test_policy_only_file_acts_like_the_model(tmp_path, algo, critic):
    """The shipped format (actor weights + JSON) rebuilds a policy that predicts exactly as the
    trained model does; a changed weights file is refused (checksum)."""
    pytest.importorskip("stable_baselines3")
    from siege_mj.algorithms.policy_file import save_policy_file

    task = dataclasses.replace(SHORT, observation="paper_bearing")
    train, model = _tiny_model(algo, "paper" if critic == "-" else critic, task)
    # Move the weights off their initialisation, so equal actions mean the weights were loaded.
    for parameter in model.policy.actor.parameters():
        parameter.data.normal_(0.0, 0.3)
    weights = tmp_path / f"{algo}.policy.pt"
    save_policy_file(model, train, task, weights, {"file": "none", "sha256": ""}, "test")
    metadata = json.loads((tmp_path / f"{algo}.policy.json").read_text())
    assert metadata["algorithm"] == algo and metadata["trained_on"]["n_pursuers"] == 3
    policy = policies.load_shipped_policy(weights, SHORT)
    assert policy.observation_kind == "paper_bearing"  # from the JSON, not the task's "paper"
    shape = (5, *model.observation_space.shape)
    observations = np.random.default_rng(0).uniform(-1, 1, shape).astype(np.float32)
    for obs in observations:
        expected = model.predict(obs, deterministic=True)[0]
        assert np.array_equal(policy.fn(obs), expected)
    weights.write_bytes(weights.read_bytes()[:-8] + bytes(8))
    with pytest.raises(PolicyError, match="checksum"):
        policies.load_shipped_policy(weights, SHORT)


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_sb3_checkpoint_round_trip(tmp_path, algo):
    sb3 = pytest.importorskip("stable_baselines3")
    from siege_mj.envs.gym_env import SiegeEnv

    env = SiegeEnv(backend="kinematic", task=SHORT)
    model = getattr(sb3, algo)(
        "MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu"
    )
    model.save(tmp_path / "model")  # SB3 appends .zip
    assert policies._sb3_algorithm_hint(tmp_path / "model.zip") == algo
    policy = resolve_policy(str(tmp_path / "model"), SHORT, trust=True)
    assert type(policy.model).__name__ == algo
    record = run_episode(SiegeTask(SHORT, "kinematic"), policy, 0)
    obs, _ = SiegeTask(SHORT, "kinematic").reset(0)
    expected = model.predict(obs, deterministic=True)[0]
    assert np.allclose(policy.fn(obs), expected)
    assert record["steps"] >= 1
    bearing = dataclasses.replace(SHORT, observation="paper_bearing")
    with pytest.raises(PolicyError, match="observes shape"):
        resolve_policy(str(tmp_path / "model.zip"), bearing, trust=True)


def test_traditional_captures_on_the_paper_scenario():
    pytest.importorskip("siege_mj.control.traditional")
    task = dataclasses.replace(TaskConfig(), scenarios="paper")
    result = evaluate("traditional", task, "kinematic", [0], progress=False)
    record = result.per_episode[0]
    assert record["outcome"] == "captured", record
    assert result.config["policy"] == "traditional"
    assert record["capture_time_s"] is not None and math.isfinite(record["capture_time_s"])
