"""team_ppo and team_sac: one shared per-agent policy trained on batched worlds of several team sizes
through the algorithm registry (``siege-mj train``, its shared-actor exports, ``eval`` at any n, a
sweep trial); PPO started from a clone and warmed up with the actor frozen; SAC with a centralized
attention critic that ignores absent pursuers and the pursuers' order, kept near its start."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch as th

from siege_mj.cli import main
from siege_mj.config import ConfigError, TaskConfig, TrainConfig, load_train_config
from siege_mj.envs.agents import MixedTeamVecEnv
from siege_mj.evaluation.shared import load_agent_actor, save_agent_actor
from siege_mj.policies.ego_set import SharedActor
from siege_mj.policies.team_sac import shared_actor
from siege_mj.task.observation import ego_observation_size
from siege_mj.training.team import TeamSACRun, TeamTrainingRun, ppo_actor

ROOT = Path(__file__).resolve().parents[1]
TINY_TRAIN = {
    "algo": "team_ppo",
    "backend": "kinematic",
    "total_steps": 1500,
    "n_envs": 2,
    "team_sizes": (3, 5),
    "n_steps": 32,
    "batch_size": 128,
    "ent_coef": 0.0,
    "net_arch": (64,),
    "eval_every_steps": 700,
    "eval_episodes": 3,
    "checkpoint_every_steps": 500,
}


def tiny(**changes) -> TrainConfig:
    return TrainConfig(**{**TINY_TRAIN, **changes})


def run(train: TrainConfig, out: Path, resume: bool = False):
    return TeamTrainingRun(
        train, TaskConfig(), out, seed=0, progress=False, log=lambda _: None
    ).run(resume)


def clip_actor(path: Path) -> Path:
    th.manual_seed(3)
    return save_agent_actor(path, SharedActor(squash="clip"), {"test": True}, "test")


def test_team_ppo_is_registered_with_its_run_class() -> None:
    from siege_mj.training.registry import run_class, training_run
    from siege_mj.training.run import TrainingRun

    for settings, expected in ((TINY_TRAIN, TeamTrainingRun), (SAC_TRAIN, TeamSACRun)):
        train = TrainConfig(**{**settings, "ent_coef": 0.01})
        assert type(training_run(train, TaskConfig(), Path("/nonexistent"), 0)) is expected
    assert run_class("sac") is TrainingRun
    train, _ = load_train_config(ROOT / "baselines" / "team_ppo.toml")
    assert train.algo == "team_ppo" and train.team_sizes == (3, 4, 5, 6)


def test_mixed_teams_pad_to_the_largest_and_padding_changes_no_action() -> None:
    env = MixedTeamVecEnv((3, 6), 2, seed=0)
    obs = env.reset()
    assert env.num_envs == 2 * 3 + 2 * 6 and obs.shape == (18, ego_observation_size(6))
    small = obs[:6, ego_observation_size(3) :]
    assert not small.any() and (obs[6:] != 0).any(axis=1).all()
    th.manual_seed(0)
    actor = SharedActor(squash="clip")
    padded = actor.predict(obs[:6])[0]
    unpadded = actor.predict(obs[:6, : ego_observation_size(3)])[0]
    np.testing.assert_array_equal(padded, unpadded)


def test_the_exported_actor_is_the_ppo_policys_deterministic_action(tmp_path: Path) -> None:
    model = run(tiny(), tmp_path / "run")
    obs = MixedTeamVecEnv((3, 5), 1, seed=4).reset()
    expected = model.predict(obs, deterministic=True)[0]
    np.testing.assert_allclose(ppo_actor(model.policy).predict(obs)[0], expected, atol=1e-6)
    for name in ("best", "final"):
        _, metadata = load_agent_actor(tmp_path / "run" / f"{name}.agent.pt")
        assert metadata["trained_on"]["team_sizes"] == [3, 5]
    final, _ = load_agent_actor(tmp_path / "run" / "final.agent.pt")
    np.testing.assert_allclose(final.predict(obs)[0], expected, atol=1e-6)
    history = json.loads((tmp_path / "run" / "eval_history.json").read_text())
    assert history[0]["step"] == 0
    assert set(history[-1]["team_sizes"]) == {"3", "5"}
    # every evaluated actor is kept, under its step
    kept = sorted((tmp_path / "run" / "eval_actors").glob("*.agent.pt"))
    assert [p.name for p in kept] == [f"step_{h['step']:09d}.agent.pt" for h in history]
    rates = [h["success_rate"] for h in history]
    at_best = kept[rates.index(max(rates))]  # the first evaluation at the best rate
    kept_best, best = th.load(at_best), th.load(tmp_path / "run" / "best.agent.pt")
    assert kept_best.keys() == best.keys()
    assert all(th.equal(kept_best[k], best[k]) for k in best)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["num_timesteps"] >= 1500 and summary["steps_per_s"] > 0


def test_init_policy_starts_the_actor_and_the_warm_up_keeps_it(tmp_path: Path) -> None:
    init = clip_actor(tmp_path / "init")
    train = tiny(init_policy=str(init), vf_warmup_steps=1500, eval_every_steps=10_000)
    model = run(train, tmp_path / "run")
    obs = MixedTeamVecEnv((3, 5), 1, seed=1).reset()
    start, _ = load_agent_actor(init)
    # the whole run was value warm-up: the actor is still the init policy, the value net moved
    np.testing.assert_allclose(ppo_actor(model.policy).predict(obs)[0], start.predict(obs)[0])
    fresh = TeamTrainingRun(train, TaskConfig(), tmp_path / "other", 0, False, print)
    built = fresh.build(fresh._make_env(0, 0))
    value = lambda m: m.policy.predict_values(th.as_tensor(obs)).detach().numpy()  # noqa: E731
    assert not np.allclose(value(model), value(built))


def test_an_init_policy_of_another_shape_is_refused_by_name(tmp_path: Path) -> None:
    th.manual_seed(0)
    tanh = save_agent_actor(tmp_path / "tanh", SharedActor(), {}, "test")
    with pytest.raises(ConfigError, match=r"init_policy.*squash='tanh'"):
        TeamTrainingRun(tiny(init_policy=str(tanh)), TaskConfig(), tmp_path / "r", 0)
    with pytest.raises(ConfigError, match=r"init_policy.*hidden = net_arch"):
        TeamTrainingRun(
            tiny(init_policy=str(clip_actor(tmp_path / "c")), net_arch=(32,)),
            TaskConfig(),
            tmp_path / "r",
            0,
        )
    with pytest.raises(ConfigError, match=r"init_policy.*none\.agent"):
        TeamTrainingRun(
            tiny(init_policy=str(tmp_path / "none.agent.pt")), TaskConfig(), tmp_path / "s", 0
        )
    assert not (tmp_path / "r").exists() and not (tmp_path / "s").exists()


def test_a_resumed_run_continues_from_its_checkpoint(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run(tiny(total_steps=700), out)
    first = json.loads((out / "eval_history.json").read_text())
    model = run(tiny(total_steps=1500), out, resume=True)
    assert model.num_timesteps >= 1500
    history = json.loads((out / "eval_history.json").read_text())
    assert history[: len(first)] == first and len(history) > len(first)
    state = json.loads(
        sorted((out / "checkpoints").iterdir())[-1].joinpath("state.json").read_text()
    )
    assert state["replay_buffer"] is False and "replay_buffer.pkl" not in state["sha256"]


def test_train_cli_then_eval_at_another_team_size(tmp_path: Path, capsys) -> None:
    config = tmp_path / "tiny.toml"
    body = "\n".join(
        f"{k} = {json.dumps(list(v) if isinstance(v, tuple) else v)}" for k, v in TINY_TRAIN.items()
    )
    config.write_text(f"[train]\n{body}\n")
    out = tmp_path / "run"
    train = ["train", "team_ppo", "--config", str(config), "--out", str(out), "--no-progress"]
    assert main(["--debug", *train]) == 0
    eval_config = tmp_path / "n4.toml"
    eval_config.write_text("[task]\nn_pursuers = 4\n")
    capsys.readouterr()
    assert main(["--debug", "eval", str(out / "best.agent.pt"), "--episodes", "2", "--backend",
                 "kinematic", "--config", str(eval_config), "--no-progress"]) == 0  # fmt: skip
    assert "success" in capsys.readouterr().out


def test_a_sweep_trial_evaluates_the_shared_actor(tmp_path: Path) -> None:
    from siege_mj.sweep.spec import load_sweep
    from siege_mj.sweep.trial import run_trial

    train = ", ".join(
        f"{k} = {json.dumps(list(v) if isinstance(v, tuple) else v)}"
        for k, v in TINY_TRAIN.items()
        if k != "algo"
    )
    sweep = tmp_path / "team.toml"
    sweep.write_text(
        '[sweep]\nname = "team"\nseeds = [0]\n[eval]\nepisodes = 2\nbackend = "kinematic"\n'
        f'[[row]]\nname = "team_ppo"\nalgo = "team_ppo"\nconfig = "{ROOT / "baselines" / "team_ppo.toml"}"\n'
        f'train = {{ {train}, init_policy = "", vf_warmup_steps = 0 }}\n'
    )
    spec = load_sweep(sweep)
    result = run_trial(spec.trials()[0], spec.eval, tmp_path / "runs", log=lambda _: None)
    assert result["model"] in ("best", "final")
    assert result["sets"]["test"]["summary"]["episodes"] == 2


def test_team_ppo_configs_are_checked(tmp_path: Path) -> None:
    # what the algorithm takes is its own config's fields, checked before a run folder is made
    with pytest.raises(ConfigError, match=r"train\.ent_coef: PPO takes a fixed number"):
        TeamTrainingRun(tiny(ent_coef="auto"), TaskConfig(), tmp_path / "r", 0)
    with pytest.raises(ConfigError, match=r"train\.demo_transitions: team_ppo does not take it"):
        tiny(demo_transitions=10)
    assert not (tmp_path / "r").exists()
    with pytest.raises(Exception, match="team_sizes"):
        tiny(team_sizes=(2,))
    fixed = dataclasses.replace(TaskConfig(), scenarios="paper")
    with pytest.raises(Exception, match="team_sizes"):
        TeamTrainingRun(tiny(), fixed, Path("/tmp/x"), 0)


SAC_TRAIN = {
    **{key: value for key, value in TINY_TRAIN.items() if key != "n_steps"},  # PPO's
    "algo": "team_sac",
    "total_steps": 300,
    "learning_starts": 50,
    "batch_size": 32,
    "buffer_size": 2000,
    "ent_coef": 0.01,
    "eval_every_steps": 150,
    "checkpoint_every_steps": 100,
}


def test_team_worlds_stack_their_pursuers_and_ignore_absent_ones() -> None:
    from siege_mj.envs.agents import TeamWorldVecEnv

    worlds, agents = TeamWorldVecEnv((3, 5), 2, seed=2), MixedTeamVecEnv((3, 5), 2, seed=2)
    obs, rows = worlds.reset(), agents.reset()
    stacked = obs.reshape(4, 5, -1)
    np.testing.assert_array_equal(stacked[0, :3], rows[:3])
    np.testing.assert_array_equal(stacked[3], rows[6 + 5 :])
    assert not stacked[:2, 3:].any()
    actions = np.random.default_rng(0).uniform(-1, 1, (4, 10)).astype(np.float32)
    other = actions.copy()
    other[:2, 6:] = 0.5  # the absent pursuers' actions of the two three-pursuer worlds
    per_agent = np.concatenate([actions[w].reshape(5, 2)[:n] for w, n in enumerate((3, 3, 5, 5))])
    first = worlds.step(actions)
    second = TeamWorldVecEnv((3, 5), 2, seed=2)
    second.reset()
    np.testing.assert_array_equal(second.step(other)[0], first[0])
    _, rewards, _, _ = agents.step(per_agent)
    np.testing.assert_allclose(first[1][0], rewards[:3].mean(), rtol=1e-6)


def test_the_central_critic_ignores_order_and_absent_pursuers() -> None:
    from siege_mj.envs.agents import TeamWorldVecEnv
    from siege_mj.policies.team_sac import TeamSACPolicy

    env = TeamWorldVecEnv((3, 5), 1, seed=0)
    th.manual_seed(0)
    policy = TeamSACPolicy(env.observation_space, env.action_space, lambda _: 1e-3)
    obs = th.as_tensor(env.reset())
    actions = th.rand(2, 10) * 2 - 1
    q = policy.critic(obs, actions)[0]
    order = th.tensor([2, 0, 1, 3, 4])
    swapped = obs.reshape(2, 5, -1)[:, order].reshape(2, -1)
    q_swapped = policy.critic(swapped, actions.reshape(2, 5, 2)[:, order].reshape(2, -1))[0]
    th.testing.assert_close(q_swapped[0], q[0], rtol=1e-5, atol=1e-5)
    absent = actions.clone()
    absent[0, 6:] = 0.9
    th.testing.assert_close(policy.critic(obs, absent)[0][0], q[0])
    assert not th.allclose(policy.critic(obs, -actions)[0][0], q[0])


def test_team_sac_starts_from_team_bc_and_its_prior_term_keeps_it_there(tmp_path: Path) -> None:
    from siege_mj.evaluation.policies import resolve_agent_actor

    bc = resolve_agent_actor("team_bc")
    obs = MixedTeamVecEnv((3, 5), 1, seed=1).reset()
    start = bc.predict(obs)[0]
    drift = {}
    for weight in (0.0, 1000.0):
        out = tmp_path / f"w{weight}"
        train = TrainConfig(**{**SAC_TRAIN, "init_policy": "team_bc", "bc_weight": weight})
        model = TeamSACRun(train, TaskConfig(), out, 0, False, lambda _: None).run(False)
        actor, metadata = load_agent_actor(out / "final.agent.pt")
        assert metadata["trained_on"]["algo"] == "team_sac" and actor.squash == "tanh"
        np.testing.assert_allclose(actor.predict(obs)[0], shared_actor(model.actor).predict(obs)[0])
        drift[weight] = float(np.abs(actor.predict(obs)[0] - start).mean())
        history = json.loads((out / "eval_history.json").read_text())
        assert history[0]["step"] == 0
    assert drift[1000.0] < drift[0.0]


def test_team_sacs_warm_up_trains_the_critic_and_keeps_the_actor(tmp_path: Path) -> None:
    from siege_mj.evaluation.policies import resolve_agent_actor

    obs = MixedTeamVecEnv((3, 5), 1, seed=1).reset()
    train = TrainConfig(
        **{**SAC_TRAIN, "init_policy": "team_bc", "bc_weight": 1.0, "vf_warmup_steps": 300}
    )
    run_ = TeamSACRun(train, TaskConfig(), tmp_path / "run", 0, False, lambda _: None)
    model = run_.run(False)
    # the whole run was the critic's warm-up (with the prior term installed): the actor is team_bc
    np.testing.assert_allclose(
        shared_actor(model.actor).predict(obs)[0], resolve_agent_actor("team_bc").predict(obs)[0]
    )
    fresh = TeamSACRun(train, TaskConfig(), tmp_path / "other", 0, False, lambda _: None)
    built = fresh.build(fresh._make_env(0, 0))
    moved = [
        not th.equal(a, b)
        for a, b in zip(model.critic.parameters(), built.critic.parameters(), strict=True)
    ]
    assert any(moved)


def test_a_team_sac_run_resumes_with_its_replay_buffer(tmp_path: Path) -> None:
    out = tmp_path / "run"
    TeamSACRun(TrainConfig(**{**SAC_TRAIN, "total_steps": 150}), TaskConfig(), out, 0, False,
               lambda _: None).run(False)  # fmt: skip
    model = TeamSACRun(TrainConfig(**SAC_TRAIN), TaskConfig(), out, 0, False, lambda _: None).run(
        True
    )
    assert model.num_timesteps == 300 and model.replay_buffer.size() >= 300 // 4
    with pytest.raises(ConfigError, match="bc_weight"):
        TeamSACRun(TrainConfig(**{**SAC_TRAIN, "bc_weight": 1.0}), TaskConfig(), out, 0)
