"""Task components: an evader is one module and one registry entry (siege_mj/task/evaders), picked
by name from a task config, with its own kernel and parameters."""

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
