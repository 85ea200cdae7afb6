"""The observation vectors: layout, sizes and the `relative` variant's invariance."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import siege_mj  # noqa: F401 - registers the ids
from siege_mj.config import ConfigError, TaskConfig
from siege_mj.envs.pettingzoo_env import SiegeParallelEnv
from siege_mj.task.observation import (
    observation_bounds,
    observation_layout,
    observation_size,
    observe,
)
from siege_mj.task.worlds import SiegeWorlds

TARGET = np.array([0.5, 0.4, 0.3])
PURSUERS = np.array([[1.2, 0.9, -2.0], [-0.3, 0.6, 1.0], [0.2, -0.5, 2.9]])
SPEEDS = np.array([0.1, -0.05, 0.2])


def _transformed(poses: np.ndarray, angle: float, shift: np.ndarray) -> np.ndarray:
    """Poses [x, y, yaw] (one or a stack) rotated by ``angle`` about the origin, then shifted."""
    poses = np.atleast_2d(poses)
    c, s = math.cos(angle), math.sin(angle)
    xy = poses[:, :2] @ np.array([[c, s], [-s, c]]) + shift
    return np.squeeze(np.c_[xy, poses[:, 2] + angle])


@pytest.mark.parametrize("kind", ["paper", "paper_bearing", "relative"])
@pytest.mark.parametrize("n", [3, 5])
def test_sizes_and_bounds_agree(kind, n):
    rng = np.random.default_rng(n)
    pursuers = np.c_[rng.uniform(-1, 1, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    obs = observe(kind, TARGET, pursuers, 0.1, np.zeros(n))
    low, high = observation_bounds(kind, n)
    assert obs.shape == low.shape == high.shape == (observation_size(kind, n),)
    assert np.all(low <= obs) and np.all(obs <= high)


@pytest.mark.parametrize("kind", ["paper", "paper_bearing", "relative"])
def test_layout_names_the_blocks_of_the_vector(kind):
    """Each named block of observation_layout holds what its name says."""
    obs = observe(kind, TARGET, PURSUERS, 0.1, SPEEDS)
    layout = observation_layout(kind, 3)
    bounds = [value for block in layout.values() for value in block]
    assert bounds[0] == 0 and bounds[-1] == obs.size
    assert bounds[1:-1:2] == bounds[2::2]  # contiguous: each block starts where the last stopped
    block = {name: obs[start:stop] for name, (start, stop) in layout.items()}
    distances = np.linalg.norm(PURSUERS[:, :2] - TARGET[:2], axis=1)
    np.testing.assert_allclose(block["distances"], distances, rtol=1e-6)
    np.testing.assert_allclose(block["speed_differences"], SPEEDS - 0.1, atol=1e-6)
    if kind == "relative":
        assert "yaws" not in block
    else:
        yaws = np.r_[PURSUERS[:, 2], TARGET[2]]
        np.testing.assert_allclose(block["yaws"], (yaws + np.pi) % (2 * np.pi) - np.pi, atol=1e-6)
    if kind != "paper":
        sin_cos = block["target_bearing"].reshape(3, 2)
        offset = TARGET[:2] - PURSUERS[:, :2]
        bearing = np.arctan2(offset[:, 1], offset[:, 0]) - PURSUERS[:, 2]
        np.testing.assert_allclose(sin_cos, np.c_[np.sin(bearing), np.cos(bearing)], atol=1e-6)


def test_relative_is_invariant_to_rotating_and_moving_the_scene():
    base = observe("relative", TARGET, PURSUERS, 0.1, SPEEDS)
    for angle, shift in [(1.0, np.array([2.0, -1.0])), (-2.7, np.array([-0.4, 3.0]))]:
        moved = observe(
            "relative",
            _transformed(TARGET, angle, shift),
            _transformed(PURSUERS, angle, shift),
            0.1,
            SPEEDS,
        )
        np.testing.assert_allclose(moved, base, atol=1e-5)
    # The paper's vector carries world yaws, so it is not invariant.
    paper = observe("paper_bearing", TARGET, PURSUERS, 0.1, SPEEDS)
    turned = observe(
        "paper_bearing",
        _transformed(TARGET, 1.0, np.zeros(2)),
        _transformed(PURSUERS, 1.0, np.zeros(2)),
        0.1,
        SPEEDS,
    )
    assert not np.allclose(turned, paper, atol=1e-3)


def test_relative_tells_the_side_that_unsigned_angles_do_not():
    # Mirror the scene in the target's heading line: blocks 1-4 are unchanged, the sides flip sign.
    target = np.array([0.0, 0.0, 0.0])
    pursuers = np.array([[1.0, 0.5, 2.0], [-0.5, 1.0, -1.0], [0.3, -0.8, 0.5]])
    mirrored = pursuers * np.array([1.0, -1.0, -1.0])
    a = observe("relative", target, pursuers, 0.0, np.zeros(3))
    b = observe("relative", target, mirrored, 0.0, np.zeros(3))
    core = observation_size("relative", 3) - 12
    np.testing.assert_allclose(a[:core], b[:core], atol=1e-6)
    sides_a, sides_b = a[-6:].reshape(3, 2), b[-6:].reshape(3, 2)
    np.testing.assert_allclose(sides_b[:, 0], -sides_a[:, 0], atol=1e-6)  # sin flips
    np.testing.assert_allclose(sides_b[:, 1], sides_a[:, 1], atol=1e-6)  # cos stays
    # The first pursuer stands ahead and to the left of the target: atan2(0.5, 1.0).
    np.testing.assert_allclose(sides_a[0], [math.sin(0.4636476), math.cos(0.4636476)], atol=1e-6)


def test_relative_observation_env_passes_the_checker():
    env = gym.make("siege_mj/SiegeKinematic-v0", observation="relative")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (observation_size("relative", 3),) == (24,)
    check_env(env.unwrapped)


def test_unknown_observation_is_named():
    # a config checks the name's form; the registry, which lives above it, checks the name
    with pytest.raises(ConfigError, match=r"task\.observation must be the name of a registered"):
        TaskConfig(observation="ego-centric")
    with pytest.raises(ConfigError, match=r"task\.observation must be one of .*got 'egocentric'"):
        SiegeWorlds(TaskConfig(observation="egocentric"), "kinematic")


def test_multiagent_env_refuses_observations_it_cannot_ego_order():
    with pytest.raises(ValueError, match="'relative'"):
        SiegeParallelEnv(backend="kinematic", observation="relative")
