"""mappo: team_ppo's shared actor with a centralized critic on the true state. The agent envs show
the actor the measured state and the critic the true one; the actor never reads the true half, the
value function never reads the measured one; a run trains, resumes and exports an actor that
``eval`` loads like team_ppo's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch as th

from siege_mj.algorithms.mappo import policy_spec
from siege_mj.cli import main
from siege_mj.config import TaskConfig
from siege_mj.envs.agents import MixedTeamVecEnv, SiegeAgentVecEnv
from siege_mj.evaluation.shared import load_agent_actor
from siege_mj.task import suite
from siege_mj.task.observation import ego_observation_size, ego_observations_of
from siege_mj.training.registry import run_class
from siege_mj.training.team import MAPPORun, ppo_actor

NOISY = suite.get("NoisySensing").task
TINY = {
    "algo": "mappo",
    "backend": "kinematic",
    "total_steps": 1200,
    "n_envs": 2,
    "team_sizes": [3],
    "n_steps": 32,
    "batch_size": 96,
    "net_arch": [64],
    "ent_coef": 0.0,
    "eval_every_steps": 600,
    "eval_episodes": 2,
    "checkpoint_every_steps": 600,
}


def test_the_critic_sees_the_true_state_and_the_actor_the_measured_one() -> None:
    env = SiegeAgentVecEnv(2, "kinematic", NOISY, seed=5, privileged=True)
    obs = env.reset()
    size = ego_observation_size(3)
    assert obs.shape == (6, 2 * size) and env.observation_space.shape == (2 * size,)
    for world in range(2):
        rows = obs[3 * world : 3 * world + 3]
        measured = ego_observations_of(env.worlds.state(world))
        true = ego_observations_of(env.worlds.state(world, measured=False))
        np.testing.assert_array_equal(rows[:, :size], measured)
        np.testing.assert_array_equal(rows[:, size:], true)
        assert not np.allclose(measured, true)  # 60 mm of noise
    # without pose noise the halves are equal; teams of several sizes pad each half on its own
    mixed = MixedTeamVecEnv((3, 4), 1, "kinematic", TaskConfig(), seed=1, privileged=True)
    rows = mixed.reset()
    wide = ego_observation_size(4)
    assert rows.shape == (7, 2 * wide)
    np.testing.assert_array_equal(rows[:, :wide], rows[:, wide:])
    assert not rows[:3, size:wide].any() and not rows[:3, wide + size :].any()


def test_the_actor_ignores_the_true_half_and_the_value_the_measured_one() -> None:
    import gymnasium as gym

    size = ego_observation_size(3)
    space = gym.spaces.Box(-np.inf, np.inf, (2 * size,), np.float32)
    policy_class, kwargs = policy_spec({"hidden": 64, "log_std_init": -1.2})
    policy = policy_class(space, gym.spaces.Box(-1, 1, (2,), np.float32), lambda _: 1e-4, **kwargs)
    obs = th.as_tensor(SiegeAgentVecEnv(1, "kinematic", NOISY, seed=2, privileged=True).reset())
    other_true, other_measured = obs.clone(), obs.clone()
    other_true[:, size:] = obs[[1, 2, 0], size:]
    other_measured[:, :size] = obs[[1, 2, 0], :size]
    act = lambda o: policy.get_distribution(o).distribution.mean  # noqa: E731
    assert th.equal(act(obs), act(other_true)) and not th.equal(act(obs), act(other_measured))
    value = policy.predict_values
    assert th.equal(value(obs), value(other_measured)) and not th.equal(
        value(obs), value(other_true)
    )


def test_a_mappo_run_trains_resumes_and_exports_an_actor_eval_loads(tmp_path: Path, capsys) -> None:
    assert run_class("mappo") is MAPPORun
    config = tmp_path / "tiny.toml"
    config.write_text("[train]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in TINY.items()))
    out = tmp_path / "run"
    train = ["train", "mappo", "--config", str(config), "--task", "NoisySensing", "--out", str(out),
             "--no-progress"]  # fmt: skip
    assert main(["--debug", *train]) == 0
    longer = tmp_path / "longer.toml"
    longer.write_text(config.read_text().replace("total_steps = 1200", "total_steps = 1800"))
    assert main(["--debug", *train[:3], str(longer), *train[4:], "--resume"]) == 0
    history = json.loads((out / "eval_history.json").read_text())
    assert [h["step"] for h in history][:2] == [0, 600] and history[-1]["step"] >= 1800
    actor, metadata = load_agent_actor(out / "final.agent.pt")
    assert metadata["trained_on"]["algo"] == "mappo"
    # the exported actor is the policy's deterministic action on the measured half
    from stable_baselines3 import PPO

    model = PPO.load(out / "final_model.zip")
    obs = SiegeAgentVecEnv(1, "kinematic", NOISY, seed=7, privileged=True).reset()
    size = ego_observation_size(3)
    expected = model.predict(obs, deterministic=True)[0]
    np.testing.assert_allclose(actor.predict(obs[:, :size])[0], expected, atol=1e-6)
    np.testing.assert_allclose(
        ppo_actor(model.policy).predict(obs[:, :size])[0], expected, atol=1e-6
    )
    capsys.readouterr()
    assert main(["eval", str(out / "final.agent.pt"), "--task", "NoisySensing", "--episodes", "2",
                 "--backend", "kinematic", "--no-progress"]) == 0  # fmt: skip
    assert "success" in capsys.readouterr().out
