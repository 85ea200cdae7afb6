"""What the training libraries expect of the ``-v1`` envs (issue 30): make_vec's infos and both
autoreset modes are exactly those of Gymnasium's own ``SyncVectorEnv`` over the single env,
unknown keywords are TypeErrors, render modes and the episode limit are declared, SB3 learns on
``SiegeVecEnv`` with a success rate, and a fresh process can make the envs by id."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import siege_mj

ID = "siege_mj/SiegeKinematic-v1"
SHORT = {"max_steps": 12, "max_episode_steps": 12}  # episodes end often: autoresets get tested


def assert_same(ours: Any, theirs: Any, where: str = "infos") -> None:
    """Equal keys, values and dtypes, recursively (NaN equals NaN)."""
    if isinstance(theirs, dict):
        assert isinstance(ours, dict), where
        assert sorted(ours) == sorted(theirs), f"{where}: {sorted(set(ours) ^ set(theirs))}"
        for key in theirs:
            assert_same(ours[key], theirs[key], f"{where}[{key!r}]")
        return
    ours, theirs = np.asarray(ours), np.asarray(theirs)
    assert ours.shape == theirs.shape, f"{where}: shape {ours.shape} != {theirs.shape}"
    if theirs.dtype == object:
        assert ours.dtype == object, where
        for a, b in zip(ours.ravel(), theirs.ravel(), strict=True):
            assert (a is None) == (b is None), where
            if b is not None:
                np.testing.assert_array_equal(a, b, err_msg=where)
        return
    assert ours.dtype == theirs.dtype, f"{where}: dtype {ours.dtype} != {theirs.dtype}"
    np.testing.assert_array_equal(ours, theirs, err_msg=where)


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP])
def test_make_vec_is_gymnasiums_sync_vector_env_over_the_single_env(mode: AutoresetMode) -> None:
    worlds = 3
    ours = gym.make_vec(ID, num_envs=worlds, autoreset_mode=mode, **SHORT)
    theirs = SyncVectorEnv(
        [lambda: gym.make(ID, **SHORT) for _ in range(worlds)], autoreset_mode=mode
    )
    assert ours.metadata["autoreset_mode"] == mode == ours.unwrapped.autoreset_mode
    observation, info = ours.reset(seed=7)
    expected, expected_info = theirs.reset(seed=7)
    np.testing.assert_array_equal(observation, expected)
    assert_same(info, expected_info, "reset infos")
    rng = np.random.default_rng(0)
    ended = 0
    for t in range(40):
        actions = rng.uniform(-1, 1, size=(worlds, 6)).astype(np.float32)
        got, want = ours.step(actions), theirs.step(actions)
        for name, a, b in zip(
            ("obs", "reward", "terminated", "truncated"), got, want, strict=False
        ):
            np.testing.assert_array_equal(a, b, err_msg=f"step {t}: {name}")
        assert_same(got[4], want[4], f"step {t} infos")
        ended += int(np.sum(got[2] | got[3]))
    assert ended >= 6  # several autoresets were compared


def test_next_step_autoreset_needs_the_flat_infos() -> None:
    with pytest.raises(ValueError, match="NEXT_STEP needs the flat infos"):
        gym.make_vec("siege_mj/SiegeKinematic-v0", num_envs=2, autoreset_mode="NextStep")
    with pytest.raises(ValueError, match="autoreset_mode must be one of"):
        gym.make_vec(ID, num_envs=2, autoreset_mode="Disabled")


def test_gymnasium_vector_wrappers_take_the_next_step_mode() -> None:
    from gymnasium.wrappers.vector import FlattenObservation, NormalizeObservation

    envs = NormalizeObservation(
        FlattenObservation(gym.make_vec(ID, num_envs=2, autoreset_mode=AutoresetMode.NEXT_STEP))
    )
    envs.reset(seed=0)
    for _ in range(3):
        envs.step(envs.action_space.sample())


def test_unknown_keyword_is_a_type_error_naming_it() -> None:
    with pytest.raises(TypeError, match="unexpected keyword argument") as caught:
        gym.make(ID, frameskip=4)
    assert "frameskip" in str(caught.value)
    with pytest.raises(TypeError, match="frameskip"):
        gym.make_vec(ID, num_envs=2, frameskip=4)


def test_render_modes_and_the_episode_limit_are_declared() -> None:
    env = gym.make(ID)
    assert env.spec is not None and env.spec.max_episode_steps == 300
    assert set(env.metadata["render_modes"]) == {"rgb_array", "human"}
    envs = gym.make_vec(ID, num_envs=2, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].ndim == 3 and frames[0].shape[2] == 3
    assert not np.array_equal(frames[0], frames[1])  # each world's own poses
    envs.close()
    with pytest.raises(ValueError, match="render_mode"):
        gym.make_vec(ID, num_envs=2, render_mode="human")


def test_human_mode_without_a_display_warns_once(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make(ID, render_mode="human")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="needs a display"):
        assert env.render() is None
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert env.render() is None  # once


def test_a_fresh_process_makes_the_env_by_module_prefixed_id() -> None:
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'siege_mj' not in sys.modules\n"
        f"env = gym.make('siege_mj:{ID}')\n"
        "env.reset(seed=0)\n"
        "print(type(env.unwrapped).__name__)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    )
    assert out.stdout.strip() == "SiegeEnv"


def test_sb3_learns_on_siege_vec_env_with_vec_monitor_and_a_success_rate() -> None:
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import VecMonitor

    from siege_mj.config import TaskConfig
    from siege_mj.envs.vector import SiegeVecEnv

    task = TaskConfig(max_steps=10)
    for env in (SiegeVecEnv(2, "kinematic", task), VecMonitor(SiegeVecEnv(2, "kinematic", task))):
        model = SAC("MlpPolicy", env, learning_starts=10, batch_size=16, verbose=0, seed=0)
        model.learn(60, log_interval=1)  # logs after each episode: no KeyError 'r'
        assert len(model.ep_success_buffer) >= 2  # is_success read at every episode end
    env = VecMonitor(SiegeVecEnv(2, "kinematic", task), info_keywords=("is_success",))
    env.reset()
    infos: list[dict[str, Any]] = []
    for _ in range(10):
        _, _, dones, infos = env.step(np.zeros((2, 6), dtype=np.float32))
    assert dones.all() and all("is_success" in i and "episode" in i for i in infos)
    assert all(set(i["episode"]) >= {"r", "l", "t", "is_success"} for i in infos)


def test_dm_control_wrappers_find_what_they_read() -> None:
    from dm_control.suite.wrappers import action_noise, pixels

    rewards = []
    for _ in range(2):  # the noise comes from env.task.random, seeded with the env
        env = action_noise.Wrapper(siege_mj.dm_env(backend="kinematic", seed=3), scale=0.2)
        env.reset()
        rewards.append([env.step(np.zeros(6)).reward for _ in range(5)])
    assert rewards[0] == rewards[1]
    quiet = siege_mj.dm_env(backend="kinematic", seed=3)
    quiet.reset()
    assert [quiet.step(np.zeros(6)).reward for _ in range(5)] != rewards[0]
    env = pixels.Wrapper(
        siege_mj.dm_env(backend="mujoco", seed=0),
        render_kwargs={"height": 48, "width": 64, "camera_id": "top"},
    )
    assert env.reset().observation["pixels"].shape == (48, 64, 3)


def test_shuffled_pursuers_take_every_start_slot_seeded_by_the_episode() -> None:
    from siege_mj.config import TaskConfig
    from siege_mj.task.scenarios import ScenarioSource

    plain = ScenarioSource(TaskConfig(scenarios="random"))
    shuffled = ScenarioSource(TaskConfig(scenarios="random", shuffle_pursuers=True))
    slots = []
    for seed in range(90):
        a, b = plain.get(seed), shuffled.get(seed)
        # the same slots and target, in another order; the same order again for the same seed
        np.testing.assert_array_equal(np.sort(a.pursuers, axis=0), np.sort(b.pursuers, axis=0))
        np.testing.assert_array_equal(a.target, b.target)
        np.testing.assert_array_equal(b.pursuers, shuffled.get(seed).pursuers)
        slots.append(int(np.flatnonzero((a.pursuers == b.pursuers[0]).all(axis=1))[0]))
    assert min(np.bincount(slots, minlength=3)) >= 15  # pursuer 0 starts in each slot
    env = gym.make(ID, shuffle_pursuers=True)
    _, info = env.reset(seed=4)
    assert info["episode_seed"] == 4


def test_torchrl_builds_the_env_by_id_and_wraps_make_vec() -> None:
    import warnings

    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv, GymWrapper
    from torchrl.envs.utils import check_env_specs

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TorchRL's notes on versions and info specs
        env = GymEnv(ID)  # passes frameskip first, then retries without it on the TypeError
        check_env_specs(env)
        assert env.rollout(5)["next", "reward"].shape == (5, 1)
        vec = GymWrapper(gym.make_vec(ID, num_envs=3))  # TorchRL takes the same-step mode
        check_env_specs(vec)
        assert vec.rollout(4, break_when_any_done=False)["next", "done"].shape == (3, 4, 1)


def test_torchrl_registers_the_infos_through_numpy_infos() -> None:
    import warnings

    pytest.importorskip("torchrl")
    from torchrl.envs import GymWrapper

    from siege_mj.envs.infos import NumpyInfos

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = GymWrapper(NumpyInfos(gym.make(ID))).auto_register_info_dict()
        data = env.rollout(4)
    steps = data.shape[0]  # TorchRL's random actions may end the episode early
    assert steps >= 1 and data["next", "distances_m"].shape == (steps, 3)
    assert data["next", "time_s"].flatten().tolist() == pytest.approx(
        [0.1 * (k + 1) for k in range(steps)]
    )


def test_sb3_learns_on_make_vec_env_with_a_success_rate() -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env(ID, n_envs=2, seed=0, env_kwargs=SHORT)  # Monitor around each gym.make
    model = PPO("MlpPolicy", env, n_steps=24, batch_size=24, n_epochs=1, device="cpu", seed=0)
    model.learn(144)  # three rollouts of 2 x 24 steps
    assert model.num_timesteps == 144
    assert len(model.ep_success_buffer) == len(model.ep_info_buffer) >= 6
    assert all(info["l"] <= SHORT["max_steps"] for info in model.ep_info_buffer)
    assert np.isfinite(model.logger.name_to_value["train/value_loss"])


def test_gymnasium_vector_wrappers_count_the_envs_own_episode_lengths() -> None:
    from gymnasium.wrappers.vector import (
        DtypeObservation,
        FlattenObservation,
        NormalizeObservation,
        RecordEpisodeStatistics,
        TransformObservation,
    )

    base = gym.make_vec(ID, num_envs=2, autoreset_mode=AutoresetMode.NEXT_STEP, **SHORT)
    envs = RecordEpisodeStatistics(
        TransformObservation(
            DtypeObservation(NormalizeObservation(FlattenObservation(base)), np.float64),
            lambda obs: np.clip(obs, -5.0, 5.0),
            base.observation_space,
        )
    )
    observation, _ = envs.reset(seed=0)
    assert observation.dtype == np.float64
    lengths, steps = [], []
    for _ in range(40):
        observation, _, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert np.all(np.abs(observation) <= 5.0)
        if "episode" in info:
            ended = info["_episode"]
            lengths += info["episode"]["l"][ended].tolist()
            steps += info["siege_steps"][ended].tolist()  # next-step mode: the ending step's info
            assert np.array_equal(ended, terminated | truncated)
    assert len(lengths) >= 4 and lengths == steps


def test_torchrl_ppo_trains_on_gym_env_by_id() -> None:
    import warnings

    pytest.importorskip("torchrl")
    import torch
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torchrl.collectors import Collector
    from torchrl.envs import GymEnv
    from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
    from torchrl.objectives import ClipPPOLoss

    torch.manual_seed(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = GymEnv(ID, **SHORT)
    n_obs, spec = env.observation_spec["observation"].shape[-1], env.action_spec
    actor = ProbabilisticActor(
        TensorDictModule(
            torch.nn.Sequential(
                MLP(n_obs, 2 * spec.shape[-1], num_cells=[32]), NormalParamExtractor()
            ),
            ["observation"],
            ["loc", "scale"],
        ),
        in_keys=["loc", "scale"],
        spec=spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": spec.space.low, "high": spec.space.high},
        return_log_prob=True,
    )
    loss = ClipPPOLoss(actor, ValueOperator(MLP(n_obs, 1, num_cells=[32]), ["observation"]))
    optimizer = torch.optim.Adam(loss.parameters(), lr=3e-4)
    frames, ended = 0, 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        collector = Collector(env, actor, frames_per_batch=40, total_frames=120)
        for batch in collector:
            terms = loss(batch)
            total = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
            optimizer.zero_grad()
            total.backward()
            optimizer.step()
            assert torch.isfinite(total)
            frames += batch.numel()
            ended += int(batch["next", "done"].sum())
        collector.shutdown()
    assert frames == 120 and ended >= 120 // SHORT["max_steps"]
