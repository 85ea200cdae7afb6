"""The Gymnasium environments: API conformance, determinism, reward bookkeeping, input errors."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import siege_mj  # noqa: F401 - registers the ids
from siege_mj.config import TaskConfig
from siege_mj.task.scenarios import ScenarioError, paper_scenario

IDS = ["siege_mj/Siege-v0", "siege_mj/SiegeKinematic-v0"]
V1_IDS = ["siege_mj/Siege-v1", "siege_mj/SiegeKinematic-v1"]


@pytest.mark.parametrize("env_id", [*IDS, *V1_IDS])
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", [*IDS, *V1_IDS])
def test_sb3_check_env(env_id):
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id).unwrapped  # (Gymnasium warns that a -v0 id has a newer version)
    with __import__("warnings").catch_warnings():
        __import__("warnings").simplefilter("error")  # any SB3 warning about the env fails the test
        sb3_env_checker.check_env(env, warn=True)


def test_both_ids_have_identical_spaces():
    a, b = (gym.make(i) for i in IDS)
    assert a.observation_space == b.observation_space and a.action_space == b.action_space
    assert a.observation_space.shape == (16,) and a.action_space.shape == (6,)


def test_live_mujoco_objects_are_exposed():
    env = gym.make("siege_mj/Siege-v0")
    env.reset(seed=0)
    model, data = env.unwrapped.model, env.unwrapped.data
    assert model.nu == 8 and data.qpos.shape == (model.nq,)
    with pytest.raises(AttributeError, match="kinematic"):
        _ = gym.make("siege_mj/SiegeKinematic-v0").unwrapped.model


def rollout(env_id: str, seed: int, steps: int = 60, **kwargs):
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(123)
    obs, info = env.reset(seed=seed)
    trace = [(obs, 0.0, json.dumps(info["scenario"]))]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(
            rng.uniform(-1, 1, env.action_space.shape)
        )
        trace.append((obs, reward, repr(sorted((k, repr(v)) for k, v in info.items()))))
        if terminated or truncated:
            break
    return trace


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_and_actions_are_bit_identical(env_id):
    first, second = rollout(env_id, seed=7), rollout(env_id, seed=7)
    assert len(first) == len(second)
    for (o1, r1, i1), (o2, r2, i2) in zip(first, second, strict=True):
        assert o1.tobytes() == o2.tobytes() and r1 == r2 and i1 == i2


def test_different_seeds_give_different_scenarios():
    starts = {json.dumps(gym.make(IDS[1]).reset(seed=s)[1]["scenario"]) for s in range(10)}
    assert len(starts) == 10


def test_same_seed_gives_same_scenario_in_both_backends():
    assert (
        gym.make(IDS[0]).reset(seed=3)[1]["scenario"]
        == gym.make(IDS[1]).reset(seed=3)[1]["scenario"]
    )


@pytest.mark.parametrize("kind", ["paper", "shaped", "traditional"])
@pytest.mark.parametrize("env_id", IDS)
def test_reward_is_the_weighted_sum_of_its_terms(env_id, kind):
    env = gym.make(env_id, reward={"kind": kind})
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(80):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 6))
        terms, weights = info["reward_terms"], info["reward_weights"]
        assert terms.keys() == weights.keys()
        assert reward == pytest.approx(sum(weights[k] * terms[k] for k in terms), abs=1e-12)
        # The individual/cooperative split adds up to the same reward.
        assert reward == pytest.approx(
            info["individual_rewards"].sum() + info["cooperative_reward"], abs=1e-9
        )
        if terminated or truncated:
            break


def test_episode_ends_with_outcome_and_metrics():
    env = gym.make(IDS[1], evader={"strategy": "static"})
    env.reset(seed=0)
    for _ in range(300):
        *_, terminated, truncated, info = env.step(-np.ones(6))  # pursuers stand still
        if terminated or truncated:
            break
    assert truncated and info["outcome"] == "timeout"
    episode = info["episode"]
    assert episode["success"] is False and episode["steps"] == 300
    assert len(episode["path_length_m"]) == 3 and max(episode["path_length_m"]) < 1e-9


def test_collision_terminates_with_penalty():
    env = gym.make(IDS[1], scenarios="paper", evader={"strategy": "static"})
    env.reset(seed=0)
    for _ in range(100):
        _, reward, terminated, _, info = env.step(
            np.tile([1.0, 0.0], 3)
        )  # full speed at the target
        if terminated:
            break
    assert info["outcome"] == "collision" and info["reward_terms"]["collision"] == 1.0
    assert reward < -9.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_names_the_entry(bad):
    env = gym.make(IDS[1])
    env.reset(seed=0)
    action = np.zeros(6)
    action[3] = bad
    with pytest.raises(ValueError, match=r"action\[3\] \(pursuer 1 ω\)"):
        env.step(action)


@pytest.mark.parametrize(
    "bad",
    [np.zeros(2), np.zeros(4), np.zeros((3, 2)), np.zeros((2, 3)), np.zeros((1, 6)), ["0"] * 6],
    ids=["one-pursuer", "too-short", "3x2", "2x3", "1x6", "strings"],
)
def test_actions_must_have_exactly_the_action_space_shape(bad):
    """Nothing is broadcast or flattened: a (2,) action would drive every pursuer alike."""
    env = gym.make(IDS[1])
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must (have shape \(6,\)|be numbers)"):
        env.step(bad)


def test_out_of_range_actions_are_clipped():
    clipped, unclipped = gym.make(IDS[1]), gym.make(IDS[1])
    clipped.reset(seed=0)
    unclipped.reset(seed=0)
    a, _, _, _, _ = clipped.step(np.full(6, 5.0))
    b, _, _, _, _ = unclipped.step(np.full(6, 1.0))
    assert a.tobytes() == b.tobytes()


def test_n_pursuers_generalizes_the_observation():
    env = gym.make(IDS[1], n_pursuers=5, observation="paper_bearing")
    obs, _ = env.reset(seed=0)
    # 5 distances + 10 pair distances + 10 pair angles + 5 speed diffs + 6 yaws + 10 bearing sin/cos
    assert obs.shape == (46,) and env.action_space.shape == (10,)
    check_env(env.unwrapped)


def test_paper_scenario_matches_figure_8():
    scenario = paper_scenario(TaskConfig())
    np.testing.assert_allclose(scenario.target[:2], [0.51, 0.48])
    np.testing.assert_allclose(scenario.pursuers[:, :2], [[0.91, 1.0], [-0.12, 0.52], [0.0, 0.0]])
    assert np.linalg.norm(scenario.endpoint - scenario.target[:2]) == pytest.approx(2.5)


def write_scenarios(tmp_path, scenarios):
    path = tmp_path / "starts.json"
    path.write_text(json.dumps({"scenarios": scenarios}))
    return str(path)


GOOD = {"target": [0.5, 0.5, 0.0], "pursuers": [[1.2, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]}


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (
            {"target": [0.5, 0.5, 0.0], "pursuers": GOOD["pursuers"][:2]},
            r"scenarios\[1\]\.pursuers: expected 3 pursuers, got 2",
        ),
        ({"pursuers": GOOD["pursuers"]}, r"scenarios\[1\]: missing field 'target'"),
        ({**GOOD, "target": [0.5, "x", 0.0]}, r"scenarios\[1\]\.target: non-numeric"),
        (
            {**GOOD, "pursuers": [[1.2, 0.5], *GOOD["pursuers"][1:]]},
            r"scenarios\[1\]\.pursuers\[0\]: expected a list of 3",
        ),
        (
            {**GOOD, "pursuers": [[0.6, 0.5, 0.0], *GOOD["pursuers"][1:]]},
            r"scenarios\[1\]: pursuers\[0\] and target start 0\.100 m apart",
        ),
        ({**GOOD, "target": [0.5, None, 0.0]}, r"scenarios\[1\]\.target: non-numeric"),
    ],
)
def test_malformed_scenario_files_name_index_and_field(tmp_path, bad, message):
    path = write_scenarios(tmp_path, [GOOD, bad])
    with pytest.raises(ScenarioError, match=message):
        gym.make(IDS[1], scenarios=path)


def test_scenario_file_is_played_by_seed(tmp_path):
    other = {**GOOD, "target": [0.6, 0.4, 1.0]}
    env = gym.make(IDS[1], scenarios=write_scenarios(tmp_path, [GOOD, other]))
    assert env.reset(seed=1)[1]["scenario"]["target"] == [0.6, 0.4, 1.0]
    assert env.reset(seed=2)[1]["scenario"]["target"] == [0.5, 0.5, 0.0]


def test_wide_scenarios_mix_random_and_surround_starts_deterministically():
    from siege_mj.task.scenarios import WIDE_PURSUER_RANGE_M, ScenarioSource, start_problems

    task = TaskConfig(scenarios="wide")
    source = ScenarioSource(task)
    surround = 0
    for seed in range(200):
        scenario = source.get(seed)
        np.testing.assert_array_equal(scenario.pursuers, source.get(seed).pursuers)
        assert not start_problems(scenario, task)
        ranges = np.linalg.norm(scenario.pursuers[:, :2] - scenario.target[:2], axis=1)
        # a "random" start keeps every pursuer within 0.3 m of its paper position
        paper_offsets = np.linalg.norm(
            scenario.pursuers[:, :2] - paper_scenario(task).pursuers[:, :2], axis=1
        )
        if np.any(paper_offsets > 0.3 + 1e-9):
            surround += 1
            assert np.all((ranges >= WIDE_PURSUER_RANGE_M[0]) & (ranges <= WIDE_PURSUER_RANGE_M[1]))
    assert 75 <= surround <= 125  # about half (a few surround starts look "random")
    env = gym.make(IDS[1], scenarios="wide")
    assert env.reset(seed=3)[1]["scenario"]["target"] == [float(v) for v in source.get(3).target]


def test_vehicle_option_builds_the_users_robot():
    env = gym.make("siege_mj/Siege-v0", vehicle={"wheel_radius_m": 0.035, "track_m": 0.1})
    task = env.unwrapped.task
    assert task.config.vehicle.wheel_radius_m == 0.035 and task.vehicle_spec.track_m == 0.1
    model = task.backend.model
    assert model.geom("pursuer1/right_wheel_contact").size[0] == pytest.approx(0.035)
    assert model.body("pursuer1/left_wheel").pos[1] == pytest.approx(0.05)
    env.reset(seed=0)
    env.step(np.zeros(6, dtype=np.float32))
    env.close()
