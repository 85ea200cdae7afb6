"""Many worlds at once: world w of a batch is the single env, bit for bit (siege_mj/task/worlds.py,
siege_mj/envs/vector.py)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import siege_mj  # noqa: F401 (registers the ids)
from siege_mj.config import RandomizationConfig, TaskConfig
from siege_mj.envs.gym_env import SiegeEnv
from siege_mj.envs.vector import SiegeVecEnv, SiegeVectorEnv
from siege_mj.task import rules
from siege_mj.task.worlds import SiegeWorlds

# Short episodes, so that every world autoresets several times; a loose capture so some succeed.
SHORT = {"max_steps": 25}
RANDOMIZED = RandomizationConfig(enabled=True, position_noise_m=0.01, yaw_noise_rad=0.02)


def assert_same(a, b, where):
    """Deep equality of info values: arrays bit for bit (NaN equal), dicts key by key."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for key in a:
            assert_same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.dtype == object or b.dtype == object:  # seeds beyond int64 are Python ints
            assert a.shape == b.shape and a.tolist() == b.tolist(), where
        else:
            assert a.shape == b.shape and a.tobytes() == b.tobytes(), where
    else:
        assert type(a) is type(b) and (a == b or (a != a and b != b)), f"{where}: {a!r} != {b!r}"


def singles_play(task, backend, seeds, actions):
    """Each seed's single env fed its row of ``actions`` (steps, W, 2n), autoresetting like a
    SiegeEnv user does (reset() without a seed after an episode ends)."""
    records = []
    for world, seed in enumerate(seeds):
        env = SiegeEnv(backend, task=task)
        obs, _ = env.reset(seed=seed)
        rows = []
        for action in actions[:, world]:
            step = env.step(action)
            done = step[2] or step[3]
            rows.append((*step, env.reset()[0] if done else None))
        records.append((obs, rows))
    return records


@pytest.mark.parametrize(
    ("backend", "nthread", "randomized", "first_seed"),
    [
        ("kinematic", None, False, 11),
        ("mujoco", 1, False, 11),
        ("mujoco", 2, False, 11),
        ("mujoco", 2, True, 11),
        # seeds of any size (worlds.episode_seeds): beyond 64 bits, and across int64's end
        ("kinematic", None, True, 2**70),
        ("mujoco", 2, True, 2**70),
        ("mujoco", 1, True, 2**63 - 1),
    ],
)
def test_world_w_is_the_single_env_across_autoresets(backend, nthread, randomized, first_seed):
    task = TaskConfig(randomization=RANDOMIZED if randomized else RandomizationConfig(), **SHORT)
    seeds = [first_seed + w for w in range(3)]
    steps = 60 if backend == "mujoco" else 120
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, 3, 6)).astype(np.float32)
    env = SiegeVectorEnv(3, backend, task=task, nthread=nthread)
    first, _ = env.reset(seed=seeds[0])
    singles = singles_play(task, backend, seeds, actions)
    ended = 0
    for world, (obs, _) in enumerate(singles):
        assert first[world].tobytes() == obs.tobytes()
    for t, action in enumerate(actions):
        obs, reward, terminated, truncated, infos = env.step(action)
        for world, (_, rows) in enumerate(singles):
            s_obs, s_reward, s_term, s_trunc, s_info, s_next = rows[t]
            where = f"step {t}, world {world}"
            assert (reward[world], terminated[world], truncated[world]) == (
                s_reward,
                s_term,
                s_trunc,
            ), where
            if s_next is None:
                assert obs[world].tobytes() == s_obs.tobytes(), where
                assert_same(env.worlds.info(world), s_info, where)
            else:  # autoreset: the new episode's start, the ended one's end in the infos
                ended += 1
                assert obs[world].tobytes() == s_next.tobytes(), where
                assert infos["_final_obs"][world], where
                assert infos["final_obs"][world].tobytes() == s_obs.tobytes(), where
                final = infos["final_info"]
                assert final["outcome"][world] == s_info["outcome"], where
                for key, value in s_info["episode"].items():
                    got = final["episode"][key][world]
                    expected = np.nan if value is None else value
                    expected = np.asarray(expected, dtype=np.asarray(got).dtype)
                    assert_same(np.asarray(got), expected, f"{where} {key}")
    assert ended >= 3  # the comparison crossed autoresets


def test_seeds_of_any_size_are_numpys_seed_sequence_of_the_whole_int():
    """A seed is never cut to 64 bits: 2**70 plays default_rng(2**70)'s start, not seed 0's
    (2**70 mod 2**64); the info reports it whole; seeds below 2**64 are what they always were."""
    from siege_mj.task.scenarios import random_scenario

    task = TaskConfig()
    worlds = SiegeWorlds(task, "kinematic", 3)
    seeds = [2**70, 2**63 - 1, 2**64 - 1]
    worlds.reset([0, 1, 2], seeds)
    for world, seed in enumerate(seeds):
        expected = random_scenario(task, np.random.default_rng(seed))
        assert worlds.scenario[world].pursuers.tobytes() == expected.pursuers.tobytes()
        assert worlds.reset_info(world)["seed"] == seed
    assert worlds.scenario[0].pursuers.tobytes() != (
        random_scenario(task, np.random.default_rng(0)).pursuers.tobytes()
    )
    # a list that np.asarray would turn into float64 keeps every seed exact
    worlds.reset([0, 1], [2**63 - 1, 2**63])
    assert list(worlds.seeds[:2]) == [2**63 - 1, 2**63]


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3", None])
def test_a_bad_seed_names_the_seed(bad):
    worlds = SiegeWorlds(TaskConfig(), "kinematic", 1)
    with pytest.raises(ValueError, match="seed"):
        worlds.reset([0], [bad])
    env = SiegeEnv("kinematic")
    if bad is not None:
        with pytest.raises(ValueError, match=r"reset\(seed=\.\.\.\)"):
            env.reset(seed=bad)


def test_make_vec_builds_the_batched_env_with_same_step_autoreset():
    env = gym.make_vec("siege_mj/SiegeKinematic-v0", num_envs=4, n_pursuers=4)
    assert isinstance(env, SiegeVectorEnv) and env.num_envs == 4
    assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    obs, info = env.reset(seed=3)
    assert obs.shape == (4, env.single_observation_space.shape[0]) and obs.dtype == np.float32
    assert info["episode_seed"].tolist() == [3, 4, 5, 6]
    assert env.single_action_space.shape == (8,)
    assert env.observation_space.contains(obs)


def test_inactive_worlds_are_not_simulated():
    worlds = SiegeWorlds(TaskConfig(), "mujoco", 3, nthread=1)
    worlds.reset([0, 1, 2], [0, 1, 2])
    poses = worlds.poses.copy()
    commands = np.full((3, 3, 2), 0.3)
    worlds.step(commands, active=np.array([True, False, True]))
    assert worlds.poses[1].tobytes() == poses[1].tobytes() and worlds.steps.tolist() == [1, 0, 1]
    assert not np.array_equal(worlds.poses[0], poses[0])


def test_a_diverged_world_ends_as_diverged_and_the_others_finish():
    task = TaskConfig(max_steps=30)
    worlds = SiegeWorlds(task, "mujoco", 3, nthread=2)
    worlds.reset([0, 1, 2], [5, 6, 7])
    worlds.backend._qvel[1, :] = 1e12  # a blown-up world: MuJoCo flags bad qvel/qacc
    commands = np.full((3, 3, 2), 0.2)
    worlds.step(commands)
    assert worlds.outcome(1) == "diverged" and worlds.truncated[1] and not worlds.terminated[1]
    assert worlds.rewards[1] == 0.0 and "MuJoCo warning" in worlds.info(1)["divergence"]
    assert worlds.outcome(0) is None and worlds.outcome(2) is None
    while not (worlds.ended[0] and worlds.ended[2]):
        active = ~worlds.ended
        worlds.step(commands, active=active)
    assert {worlds.outcome(0), worlds.outcome(2)} <= set(rules.OUTCOME_CODES[1:6])
    # Nothing is reset silently: the world stays diverged until it is reset, then plays again.
    with pytest.raises(RuntimeError, match=r"world\(s\) \[1\]"):
        worlds.step(commands, active=np.array([False, True, False]))
    worlds.reset([1], [6])
    worlds.step(commands, active=np.array([False, True, False]))
    assert worlds.outcome(1) is None and worlds.steps[1] == 1


@pytest.mark.parametrize("info_format", ["flat", "rich"])
def test_sb3_vec_env_matches_the_single_env_and_carries_terminal_observations(info_format):
    from stable_baselines3.common.vec_env import VecEnv

    from siege_mj.task.worlds import OUTCOMES

    task = TaskConfig(**SHORT)
    vec = SiegeVecEnv(2, "kinematic", task=task, seed=20, info_format=info_format)
    assert isinstance(vec, VecEnv) and vec.num_envs == 2
    obs = vec.reset()
    actions = np.random.default_rng(1).uniform(-1, 1, (60, 2, 6)).astype(np.float32)
    singles = singles_play(task, "kinematic", [20, 21], actions)
    assert obs[1].tobytes() == singles[1][0].tobytes()
    for t, action in enumerate(actions):
        obs, reward, done, infos = vec.step(action)
        for world, (_, rows) in enumerate(singles):
            s_obs, s_reward, s_term, s_trunc, s_info, s_next = rows[t]
            assert reward[world] == np.float32(s_reward) and done[world] == (s_term or s_trunc)
            info = infos[world]
            if done[world]:
                assert info["terminal_observation"].tobytes() == s_obs.tobytes()
                assert info["TimeLimit.truncated"] == s_trunc
                if info_format == "rich":
                    assert info["outcome"] == s_info["outcome"]
                else:  # the -v1 keys, SB3's success flag, and no "episode" (VecMonitor's)
                    assert info["outcome"] == OUTCOMES.index(s_info["outcome"])
                    assert info["is_success"] == (s_info["outcome"] == "captured")
                    assert "episode" not in info
                assert obs[world].tobytes() == s_next.tobytes()
            else:
                assert obs[world].tobytes() == s_obs.tobytes()
                if info_format == "rich":
                    assert info == {}
                else:
                    assert info["outcome"] == -1 and info["time_s"] == s_info["time_s"]


def test_bad_actions_name_the_world():
    env = SiegeVectorEnv(2, "kinematic")
    env.reset(seed=0)
    actions = np.zeros((2, 6))
    actions[1, 3] = np.nan
    with pytest.raises(ValueError, match=r"world 1, pursuer 1 ω"):
        env.step(actions)
    with pytest.raises(ValueError, match=r"shape \(W, 6\)"):
        env.step(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="one row per world"):
        env.step(np.zeros((3, 6)))


def test_batched_evaluation_replays_the_loop_with_randomized_physics():
    """World w plays its seeds in another order than one env does; the randomized physics (mass
    included) must not carry over from one episode to the next."""
    from siege_mj.evaluation.runner import evaluate

    randomization = RandomizationConfig(enabled=True, vehicle_mass_kg=(0.4, 0.8))
    task = TaskConfig(randomization=randomization, max_steps=40)
    loop = evaluate("traditional", task, "mujoco", range(7), False, n_worlds=1)
    batched = evaluate("traditional", task, "mujoco", range(7), False, n_worlds=3, nthread=2)
    assert batched.per_episode == loop.per_episode


def test_gymnasium_vector_episode_statistics_count_the_worlds_episodes():
    from gymnasium.wrappers.vector import RecordEpisodeStatistics

    env = RecordEpisodeStatistics(SiegeVectorEnv(4, "kinematic", max_steps=15))
    env.reset(seed=0)
    actions = np.random.default_rng(2).uniform(-1, 1, (40, 4, 6))
    seen = 0
    for action in actions:
        _, _, terminated, truncated, infos = env.step(action)
        ended = terminated | truncated
        if ended.any():
            assert infos["_episode"].tolist() == ended.tolist()
            lengths = infos["episode"]["l"][ended]
            assert lengths.tolist() == infos["final_info"]["episode"]["steps"][ended].tolist()
            seen += int(ended.sum())
    assert seen >= 4
