"""Task components: an evader, a reward, an observation or a start distribution is one module and
one registry entry (siege_mj/task/evaders, rewards, observations, scenarios), picked by name from a
task config, with its own kernel and parameters."""

from __future__ import annotations

import importlib
import math
import sys

import gymnasium as gym
import numpy as np
import pytest

from siege_mj.config import ConfigError
from siege_mj.task import evaders
from siege_mj.task.evaders import gap

CIRCLING = '''
"""An evader that drives a circle: cruise speed at the yaw-rate limit."""
import numba

from siege_mj.task.evaders import Evader, register


@numba.njit
def command(params, target, pursuers, endpoint, active, command, evading):
    for w in range(target.shape[0]):
        if active[w]:
            evading[w] = False
            command[w, 0], command[w, 1] = params[0], params[1]


register(Evader("circling", "a circle", command, ("cruise_speed_mps", "max_yaw_rate_radps")))
'''


@pytest.fixture
def circling(tmp_path, monkeypatch):
    (tmp_path / "circling_evader.py").write_text(CIRCLING)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("circling_evader")
    yield "circling"
    evaders.unregister("circling")
    sys.modules.pop("circling_evader")


def test_an_evader_is_one_module_and_a_registry_entry(circling):
    assert circling in evaders.names()
    env = gym.make(
        "siege_mj/SiegeKinematic-v1",
        evader={"strategy": circling, "cruise_speed_mps": 0.1, "max_yaw_rate_radps": 0.5},
    )
    env.reset(seed=0)
    task = env.unwrapped.task
    start = task.state().target_pose.copy()
    for _ in range(20):  # 2 s, the pursuers standing still
        *_, terminated, truncated, info = env.step(-np.ones(6))
        assert not (terminated or truncated) and not info["target_evading"]
    end = task.state().target_pose
    # 0.1 m/s at 0.5 rad/s for 2 s: 1 rad round a circle of radius 0.2 m, a chord of 0.192 m
    turned = math.remainder(end[2] - start[2], 2 * math.pi)
    assert turned == pytest.approx(1.0, abs=0.05)
    chord = 2 * 0.2 * math.sin(0.5)
    assert math.dist(end[:2], start[:2]) == pytest.approx(chord, abs=0.01)


def test_an_unknown_evader_names_the_key_and_the_registered_ones():
    with pytest.raises(ConfigError, match=r"evader\.strategy must be one of .*'paper'.*got 'run'"):
        gym.make("siege_mj/SiegeKinematic-v1", evader={"strategy": "run"})


def test_an_evader_reads_only_evader_config_fields_and_names_are_unique():
    with pytest.raises(ValueError, match=r"'top_speed'.*not an EvaderConfig field"):
        evaders.Evader("fast", "", gap.command, ("top_speed",))
    with pytest.raises(ValueError, match="'paper' is already registered"):
        evaders.register(evaders.Evader("paper", "", gap.command))


def test_the_gap_evader_heads_for_the_widest_gap_between_its_pursuers():
    # pursuers east, north and west of the target: the widest gap is the south
    pursuers = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    assert gap.widest_gap_heading(0.0, 0.0, pursuers) == pytest.approx(-math.pi / 2)
    # one pursuer: straight away from it
    assert abs(gap.widest_gap_heading(0.0, 0.0, pursuers[:1])) == pytest.approx(math.pi)
    evader = evaders.get("gap")
    params = evader.params(evader_config := _config(detection_radius_m=1.5))
    assert params.tolist() == [getattr(evader_config, f) for f in gap.FIELDS]
    target = np.array([[0.0, 0.0, -math.pi / 2]])
    command, evading = np.zeros((1, 2)), np.zeros(1, bool)
    endpoint, active = np.array([[0.0, 5.0]]), np.ones(1, bool)
    evader.kernel(params, target, pursuers[None], endpoint, active, command, evading)
    assert evading[0] and command[0].tolist() == [evader_config.evade_speed_mps, 0.0]
    # nobody within the radius: toward the endpoint, east, a quarter turn left at the yaw limit
    far, east = pursuers[None] * 10, np.array([[5.0, 0.0]])
    evader.kernel(params, target, far, east, active, command, evading)
    assert not evading[0] and command[0, 1] == evader_config.max_yaw_rate_radps
    assert command[0, 0] == pytest.approx(0.0, abs=1e-12)  # no speed while facing away


def _config(**fields):
    from siege_mj.config import EvaderConfig

    return EvaderConfig(strategy="gap", **fields)


def test_a_config_file_naming_an_unknown_evader_is_refused_by_name(tmp_path, capsys):
    from siege_mj.cli import main

    config = tmp_path / "task.toml"
    config.write_text('[task.evader]\nstrategy = "run"\n')
    assert main(["eval", "traditional", "--config", str(config), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert f"{config}: [task] evader.strategy must be one of" in err and "'gap'" in err
    train = tmp_path / "train.toml"
    train.write_text('[train]\nalgo = "sac"\n[task.evader]\nstrategy = "run"\n')
    out = tmp_path / "run"
    assert main(["train", "sac", "--config", str(train), "--out", str(out)]) == 2
    assert "evader.strategy must be one of" in capsys.readouterr().err
    assert not out.exists()  # refused before the run folder is made


CLOSING = '''
"""A reward for closing in: minus the closest pursuer's distance, shared by the team."""
import numba

from siege_mj.task.rewards import Reward, register
from siege_mj.task.rewards.events import cooperative_events, event_params, finish


@numba.njit
def step(params, geometry, events, involved, terminal, active, potential, reward, terms, weights,
         individual, cooperative):
    dist = geometry[0]
    for w in range(dist.shape[0]):
        if active[w]:
            coop = cooperative_events(params, events, w)
            closest = dist[w].min()
            individual[w, :] = 0.0
            terms[w, 0], weights[w, 0] = closest, params[4]
            finish(params, events, involved, w, 1, coop + params[4] * closest, reward, terms,
                   weights, individual, cooperative)


register(Reward("closing", "the closest distance", ("closest",),
                lambda task: [*event_params(task), -2.0], step))
'''

DISTANCES = '''
"""An observation of the pursuers' distances to the target only."""
import numba

from siege_mj.task.observations import Observation, register


@numba.njit
def kernel(params, target, pursuers, target_speed, pursuer_speeds, geometry, worlds, low, high, out):
    for w in worlds:
        for i in range(pursuers.shape[1]):
            out[w, i] = min(geometry[0][w, i] * params[0], high[i])


register(Observation("distances_cm", "distances in cm", lambda n: {"distances_cm": (n,)},
                     lambda n: ([0.0] * n, [1000.0] * n), kernel, lambda task: [100.0]))
'''

LINE = '''
"""Starts with the pursuers on a line south of the target."""
import numpy as np

from siege_mj.task.scenarios import Scenario, StartDistribution, default_endpoint, register


def draw(task, rng):
    x = rng.uniform(-0.2, 0.2)
    pursuers = np.array([[x + 0.5 * i, -0.8, np.pi / 2] for i in range(task.n_pursuers)])
    target = np.array([x, 0.0, np.pi / 2])
    endpoint = default_endpoint(target[:2], pursuers[:, :2], task.evader.endpoint_distance_m)
    return Scenario(target=target, pursuers=pursuers, endpoint=endpoint)


register(StartDistribution("line", "pursuers on a line", draw))
'''


def _plugin(tmp_path, monkeypatch, name, source, registry):
    (tmp_path / f"{name}_plugin.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module(f"{name}_plugin")
    yield name
    registry.unregister(name)
    sys.modules.pop(f"{name}_plugin")


@pytest.fixture
def closing(tmp_path, monkeypatch):
    from siege_mj.task import rewards

    yield from _plugin(tmp_path, monkeypatch, "closing", CLOSING, rewards)


@pytest.fixture
def distances_cm(tmp_path, monkeypatch):
    from siege_mj.task import observations

    yield from _plugin(tmp_path, monkeypatch, "distances_cm", DISTANCES, observations)


@pytest.fixture
def line(tmp_path, monkeypatch):
    from siege_mj.task import scenarios

    yield from _plugin(tmp_path, monkeypatch, "line", LINE, scenarios)


def test_a_reward_is_one_module_and_a_registry_entry(closing):
    from pettingzoo.test import parallel_api_test

    from siege_mj.envs.pettingzoo_env import SiegeParallelEnv

    env = gym.make("siege_mj/SiegeKinematic-v1", reward={"kind": closing, "capture_reward": 7.0})
    env.reset(seed=3)
    _, reward, *_, info = env.step(np.zeros(6))
    closest = min(info["distances_m"])
    assert info["reward_terms"].tolist() == [closest, 0.0, 0.0, 0.0]
    named = env.unwrapped.task.worlds.info(0)
    assert named["reward_terms"] == {"closest": closest, "capture": 0.0, "collision": 0.0,
                                     "too_far": 0.0}  # fmt: skip
    assert named["reward_weights"] == {"closest": -2.0, "capture": 7.0, "collision": -10.0,
                                       "too_far": -10.0}  # fmt: skip
    assert reward == pytest.approx(-2.0 * closest)
    # the multi-agent split: nothing individual, the reward as every pursuer's cooperative term
    parallel = SiegeParallelEnv(backend="kinematic", reward={"kind": closing})
    parallel_api_test(parallel, num_cycles=20)
    parallel.reset(seed=3)
    _, rewards, *_ = parallel.step({agent: np.zeros(2) for agent in parallel.agents})
    assert list(rewards.values()) == [pytest.approx(-2.0 * closest)] * 3
    # and the trained-on check of a policy file knows it
    from siege_mj.algorithms.policy_file import TrainedOn

    TrainedOn(observation="paper", n_pursuers=3, reward=closing)


def test_an_observation_is_one_module_and_a_registry_entry(distances_cm):
    env = gym.make("siege_mj/SiegeKinematic-v1", observation=distances_cm)
    assert env.observation_space.shape == (3,)
    obs, info = env.reset(seed=1)
    np.testing.assert_allclose(obs, np.asarray(info["distances_m"]) * 100.0, rtol=1e-6)
    obs, *_, info = env.step(np.zeros(6))
    np.testing.assert_allclose(obs, np.asarray(info["distances_m"]) * 100.0, rtol=1e-6)
    # batched worlds use the same kernel
    vec = gym.make_vec("siege_mj/SiegeKinematic-v1", num_envs=2, observation=distances_cm)
    batch, _ = vec.reset(seed=[1, 2])
    np.testing.assert_array_equal(batch[0], env.reset(seed=1)[0])
    assert batch.shape == (2, 3)


def test_a_start_distribution_is_one_module_and_a_registry_entry(line):
    env = gym.make("siege_mj/SiegeKinematic-v1", scenarios=line)
    env.reset(seed=4)
    start = env.unwrapped.task.scenario.to_json()
    assert [p[1] for p in start["pursuers"]] == [-0.8] * 3 and start["target"][1] == 0.0
    again = gym.make("siege_mj/SiegeKinematic-v1", scenarios=line)
    again.reset(seed=4)
    assert again.unwrapped.task.scenario.to_json() == start  # seeded: the same start for all


@pytest.mark.parametrize(
    ("option", "key"),
    [({"reward": {"kind": "dense"}}, r"reward\.kind must be one of .*'shaped'.*got 'dense'"),
     ({"observation": "full"}, r"task\.observation must be one of .*'relative'.*got 'full'"),
     ({"scenarios": "grid"}, r"task\.scenarios must be one of .*'wide'.* or a JSON scenario file, "
      r"got 'grid'")],
)  # fmt: skip
def test_an_unknown_component_names_the_key_and_the_registered_ones(option, key):
    with pytest.raises((ConfigError, ValueError), match=key):
        gym.make("siege_mj/SiegeKinematic-v1", **option)


def test_a_config_file_naming_an_unknown_reward_is_refused_by_name(tmp_path, capsys):
    from siege_mj.cli import main

    config = tmp_path / "task.toml"
    config.write_text('[task.reward]\nkind = "dense"\n')
    assert main(["eval", "traditional", "--config", str(config), "--episodes", "1"]) == 2
    assert f"{config}: [task] reward.kind must be one of" in capsys.readouterr().err


def test_the_choice_lists_live_in_the_registries_only():
    import siege_mj.config as config
    from siege_mj.task import observations, rewards, rules, scenarios

    for name in ("REWARD_KINDS", "OBSERVATIONS", "EVADER_STRATEGIES"):
        assert not hasattr(config, name)
    for name in ("REWARD_CODES", "OBSERVATION_CODES", "REWARD_TERMS"):
        assert not hasattr(rules, name)
    assert not hasattr(scenarios, "BUILTIN_SCENARIOS")
    assert rewards.names() == ("paper", "shaped", "traditional")
    assert observations.names() == ("paper", "paper_bearing", "relative")
    assert scenarios.names() == ("paper", "random", "wide")


def test_set_config_changes_parameters_but_not_the_reward_or_observation_kind():
    from siege_mj.config import RewardConfig, TaskConfig
    from siege_mj.task.worlds import SiegeWorlds

    worlds = SiegeWorlds(TaskConfig(), "kinematic", 2)
    worlds.set_config(TaskConfig(reward=RewardConfig(capture_reward=3.0)))
    assert worlds.reward_params[0] == 3.0  # the capture weight, the first event slot
    with pytest.raises(ValueError, match=r"cannot change reward\.kind \('paper' to 'shaped'\)"):
        worlds.set_config(TaskConfig(reward=RewardConfig(kind="shaped")))
    with pytest.raises(ValueError, match=r"cannot change observation \('paper' to 'relative'\)"):
        worlds.set_config(TaskConfig(observation="relative"))
