"""The -v1 envs work with the libraries that would train them, as those libraries are: SuperSuit ->
SB3 PPO with VecMonitor, TorchRL's PettingZooWrapper with check_env_specs, Gymnasium's
RecordEpisodeStatistics (single and vector), PettingZoo's API, seed, max_cycles and render tests;
and the -v0 envs keep their behaviour."""

from __future__ import annotations

import functools
import types
import warnings

import gymnasium as gym
import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
)

import siege_mj
from siege_mj.envs import siege_v1
from siege_mj.task.observation import ego_observation_size, ego_observations

VARIANTS = [
    (observation, agent_observation)
    for observation in ("paper", "paper_bearing", "relative")
    for agent_observation in ("rolled", "ego")
]


@pytest.mark.parametrize(("observation", "agent_observation"), VARIANTS)
def test_pettingzoo_api_and_seed_tests_pass_for_every_observation(
    observation: str, agent_observation: str
) -> None:
    def make() -> siege_v1.SiegeParallelEnvV1:
        return siege_v1.parallel_env(
            backend="kinematic", observation=observation, agent_observation=agent_observation
        )

    parallel_api_test(make(), num_cycles=200)
    parallel_seed_test(make, num_cycles=100)


def test_pettingzoo_tests_on_mujoco_and_the_aec_form() -> None:
    parallel_api_test(siege_v1.parallel_env(agent_observation="ego"), num_cycles=60)
    api_test(siege_v1.env(backend="kinematic"), num_cycles=100)
    # The paper's start: a random one puts two pursuers close enough, in 9 of 300 starts (kinematic),
    # for random actions to collide them before the 4 steps the test expects.
    paper_start = types.SimpleNamespace(
        parallel_env=functools.partial(siege_v1.parallel_env, scenarios="paper"),
        env=functools.partial(siege_v1.env, scenarios="paper"),
    )
    max_cycles_test(paper_start)


def test_render_test_with_and_without_a_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        render_test(
            lambda render_mode=None: siege_v1.env(backend="kinematic", render_mode=render_mode)
        )
    assert any("needs a display" in str(w.message) for w in caught)


def test_v1_agents_follow_pettingzoo_naming_and_v0_keeps_its_own() -> None:
    assert siege_v1.parallel_env(backend="kinematic", n_pursuers=4).possible_agents == [
        "pursuer_0",
        "pursuer_1",
        "pursuer_2",
        "pursuer_3",
    ]
    assert siege_mj.parallel_env(backend="kinematic").possible_agents[0] == "pursuer0"


def flat_keys_and_shapes(info: dict) -> dict:
    shapes = {}
    for key, value in info.items():
        assert isinstance(value, bool | int | float | np.ndarray), (key, value)
        shapes[key] = np.shape(value)
    return shapes


def test_v1_infos_have_the_same_keys_and_shapes_at_reset_and_every_step() -> None:
    env = gym.make("siege_mj/SiegeKinematic-v1")
    _, info = env.reset(seed=3)
    reference = flat_keys_and_shapes(info)
    assert "episode" not in reference
    for _ in range(400):
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        assert flat_keys_and_shapes(info) == reference
        if terminated or truncated:
            break
    assert info["outcome"] >= 0 and info["siege_steps"] > 0
    assert info["is_success"] == (info["siege_capture_time_s"] >= 0)


def test_timeouts_carry_the_truncation_marker() -> None:
    env = siege_v1.parallel_env(backend="kinematic", max_cycles=5)
    env.reset(seed=1)
    standstill = {agent: np.array([-1.0, 0.0], np.float32) for agent in env.agents}
    for step in range(5):
        _, _, terminations, truncations, infos = env.step(standstill)
        assert infos["pursuer_0"]["TimeLimit.truncated"] == (step == 4)
    assert all(truncations.values()) and not any(terminations.values())
    assert infos["pursuer_0"]["outcome"] == siege_mj.task.worlds.OUTCOMES.index("timeout")


def test_record_episode_statistics_single_and_vector() -> None:
    from gymnasium.wrappers import RecordEpisodeStatistics
    from gymnasium.wrappers.vector import RecordEpisodeStatistics as VectorRecordEpisodeStatistics

    env = RecordEpisodeStatistics(gym.make("siege_mj/SiegeKinematic-v1"))
    env.reset(seed=0)
    total = 0.0
    for _ in range(400):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        total += reward
        if terminated or truncated:
            break
    assert info["episode"]["r"] == pytest.approx(total)
    assert info["episode"]["l"] == info["siege_steps"]

    vector = VectorRecordEpisodeStatistics(gym.make_vec("siege_mj/SiegeKinematic-v1", num_envs=4))
    vector.reset(seed=0)
    for _ in range(400):
        *_, infos = vector.step(vector.action_space.sample())
        if "episode" in infos:
            break
    ended = infos["_episode"]
    assert ended.any()
    np.testing.assert_array_equal(
        infos["episode"]["l"][ended], infos["final_info"]["siege_steps"][ended]
    )
    assert "episode" not in infos["final_info"]


def test_v0_keeps_its_rich_infos() -> None:
    env = gym.make("siege_mj/SiegeKinematic-v0")
    _, info = env.reset(seed=0)
    assert "scenario" in info
    for _ in range(400):
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    assert info["episode"]["outcome"] == info["outcome"]


def test_supersuit_to_sb3_ppo_learns_with_vecmonitor() -> None:
    import supersuit as ss
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    env = siege_v1.parallel_env(backend="kinematic", agent_observation="ego", max_cycles=40)
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    vec = VecMonitor(ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="stable_baselines3"))
    # No seed: SuperSuit's ConcatVecEnv has no seed() for SB3 to call.
    model = PPO("MlpPolicy", vec, n_steps=64, batch_size=64, n_epochs=1, device="cpu")
    model.learn(512)
    assert model.num_timesteps >= 512
    assert model.ep_info_buffer and {"r", "l", "t"} <= set(model.ep_info_buffer[0])


@pytest.mark.parametrize("agent_observation", ["rolled", "ego"])
def test_torchrl_pettingzoo_wrapper_passes_check_env_specs(agent_observation: str) -> None:
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    env = PettingZooWrapper(
        siege_v1.parallel_env(backend="kinematic", agent_observation=agent_observation),
        use_mask=False,
    )
    assert env.group_map == {"pursuer": ["pursuer_0", "pursuer_1", "pursuer_2"]}
    check_env_specs(env)
    # random actions can end an episode within 5 steps (a collision): roll on through the reset
    rollout = env.rollout(5, break_when_any_done=False)
    assert rollout["pursuer", "observation"].shape[:2] == (5, 3)


def moved(pose: np.ndarray, angle: float = 1.1, shift: tuple = (2.0, -3.0)) -> np.ndarray:
    """``pose`` after turning the world by ``angle`` about the origin and shifting it."""
    c, s = np.cos(angle), np.sin(angle)
    x, y = pose[:2]
    return np.array([c * x - s * y + shift[0], s * x + c * y + shift[1], pose[2] + angle])


def test_ego_observation_ignores_labels_and_the_world_frame() -> None:
    rng = np.random.default_rng(0)
    for n in (3, 4, 6):
        target = np.array([0.3, -0.2, 0.7])
        pursuers = np.column_stack(
            [rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-np.pi, np.pi, n)]
        )
        speeds = rng.uniform(0, 0.5, n)
        base = ego_observations(target, pursuers, 0.2, speeds)
        assert base.shape == (n, ego_observation_size(n))
        # relabelling the pursuers permutes the rows, nothing else
        order = rng.permutation(n)
        np.testing.assert_allclose(
            ego_observations(target, pursuers[order], 0.2, speeds[order]), base[order], atol=1e-5
        )
        # moving and turning the whole scene changes nothing
        np.testing.assert_allclose(
            ego_observations(moved(target), np.array([moved(p) for p in pursuers]), 0.2, speeds),
            base,
            atol=1e-4,
        )


def test_torchrl_gym_wrapper_passes_check_env_specs() -> None:
    from torchrl.envs.libs.gym import GymWrapper
    from torchrl.envs.utils import check_env_specs

    check_env_specs(GymWrapper(gym.make("siege_mj/SiegeKinematic-v1")))
