"""The per-agent safety layer (siege_mj/policies/safety.py): its speed limit, its place in the
shared actor's file and in team_ppo's training env, and that with it pursuers driving at full speed
do not collide with each other."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from siege_mj.config import ConfigError, TaskConfig, TrainConfig, check_train_task
from siege_mj.evaluation.policies import SHIPPED_AGENT_POLICIES
from siege_mj.evaluation.shared import load_agent_actor, save_agent_actor
from siege_mj.policies.ego_set import SharedActor
from siege_mj.policies.safety import SafetyLayer
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.task.observation import ego_observations_of
from siege_mj.task.task import SiegeTask

# two control steps: each of two pursuers closing on each other may take half the gap per step
LAYER = SafetyLayer(keep_distance_m=0.24, horizon_s=0.2, max_speed_mps=0.5)
# the shipped team_ppo's layer, as its actor file carries it (one control step)
SHIPPED = load_agent_actor(SHIPPED_AGENT_POLICIES["team_ppo"])[0].safety
TURN_SLACK_M = 1e-3  # a step's turning bends its chord; 0.3 mm measured here


def ego(*mates: tuple[float, float]) -> np.ndarray:
    """One ego observation with teammates at (x, y) in the agent's frame (other features 1)."""
    blocks = [[x, y, 1, 0, 1, 0, 1, 0] for x, y in mates]
    return np.array([[1.0] * 7 + [v for b in blocks for v in b]], np.float32)


def speed(action: np.ndarray) -> float:
    return float(vehicle_dynamics().actions_to_commands(action.reshape(-1))[0, 0])


def test_the_limit_keeps_the_step_outside_the_keep_distance() -> None:
    full = np.array([[1.0, 0.3]], np.float32)
    # head-on at 0.29 m, 0.05 m beyond the keep distance: at most 0.05 m / 0.2 s
    limited = LAYER.limit(ego((0.29, 0.0)), full)
    assert speed(limited) == pytest.approx(0.05 / 0.2) and limited[0, 1] == pytest.approx(0.3)
    assert speed(LAYER.limit(ego((0.27, 0.0)), full)) == pytest.approx(0.03 / 0.2)
    # at 45°, only the closing part of the speed counts: v · x / r <= 0.05 / 0.2
    r = 0.29
    oblique = LAYER.limit(ego((r / 2**0.5, r / 2**0.5)), full)
    assert speed(oblique) == pytest.approx(0.05 / 0.2 * 2**0.5)
    # within the keep distance and facing the teammate: stand, but turn
    inside = LAYER.limit(ego((0.2, 0.1)), full)
    assert speed(inside) == 0.0 and inside[0, 1] == pytest.approx(0.3)
    # behind, beside or far: no limit; an all-zero block is padding
    for mates in [((-0.25, 0.0),), ((0.0, 0.25),), ((3.0, 0.0),), ((0.0, 0.0),)]:
        np.testing.assert_array_equal(LAYER.limit(ego(*mates), full), full)
    # the closest constraint wins, and a slower action is left as it is
    assert speed(LAYER.limit(ego((3.0, 0.0), (0.27, 0.0)), full)) == pytest.approx(0.15)
    slow = np.array([[-0.9, 0.0]], np.float32)
    np.testing.assert_array_equal(LAYER.limit(ego((0.29, 0.0)), slow), slow)


def closest_approach(layer: SafetyLayer | None, movers: int, seeds: int = 40) -> float:
    """The closest two of six pursuers came: ``movers`` of them at full speed with random turns,
    the others standing, over ``seeds`` random starts of up to 60 steps (kinematic twin)."""
    task = SiegeTask(TaskConfig(n_pursuers=6, scenarios="random"), "kinematic")
    rng = np.random.default_rng(0)
    closest = np.inf
    for seed in range(seeds):
        task.reset(seed)
        for _ in range(60):
            actions = np.c_[np.ones(6), rng.uniform(-1, 1, 6)].astype(np.float32)
            actions[movers:] = (-1.0, 0.0)  # speed value -1: stand still
            if layer is not None:
                actions = layer.limit(ego_observations_of(task.state()), actions)
            result = task.step(
                vehicle_dynamics().actions_to_commands(actions.reshape(-1), n_pursuers=6)
            )
            xy = task.state().pursuer_poses[:, :2]
            pair = np.linalg.norm(xy[:, None] - xy[None], axis=-1)[np.triu_indices(6, 1)]
            closest = min(closest, pair.min())
            if result.terminated or result.truncated:
                break
    return float(closest)


def test_the_shipped_layer_holds_one_mover_off_at_its_keep_distance() -> None:
    """What the README says of the shipped layer: a pursuer driving at teammates that stand never
    ends a step within keep_distance_m of them."""
    assert SHIPPED is not None and SHIPPED.horizon_s == pytest.approx(0.1)
    collision = TaskConfig().collision_distance_m
    assert closest_approach(SHIPPED, movers=1) >= SHIPPED.keep_distance_m - TURN_SLACK_M
    assert closest_approach(None, movers=1) < collision  # without it, the same drive collides


def test_the_shipped_layer_lets_two_movers_close_to_keep_less_one_step() -> None:
    """With a one-step horizon each of two pursuers driving at each other may take the whole gap
    beyond keep_distance_m, so together they can end a step at keep less one step at full speed
    (0.24 - 0.05 = 0.19 m), inside the collision distance: the layer holds off one mover, not two
    (docs/decisions.md; the two-step layer below holds off both)."""
    step_m = SHIPPED.max_speed_mps * TaskConfig().control_dt_s
    closest = closest_approach(SHIPPED, movers=6)
    assert closest >= SHIPPED.keep_distance_m - step_m - TURN_SLACK_M
    assert closest < TaskConfig().collision_distance_m  # the README must not promise more
    assert closest_approach(None, movers=6) < closest


def test_a_two_step_layer_holds_pursuers_at_full_speed_apart() -> None:
    cfg = TaskConfig(n_pursuers=6, scenarios="random")
    assert cfg.collision_distance_m < closest_approach(LAYER, movers=6)
    task = SiegeTask(cfg, "kinematic")
    # the same drive without the layer does collide
    task.reset(0)
    outcomes = set()
    for _ in range(60):
        result = task.step(
            vehicle_dynamics().actions_to_commands(np.ones(12, np.float32), n_pursuers=6)
        )
        if result.terminated or result.truncated:
            outcomes.add(result.info["episode"]["outcome"])
            break
    assert outcomes


def test_the_actor_file_carries_its_layer(tmp_path: Path) -> None:
    actor = SharedActor(squash="clip", safety=LAYER.options())
    path = save_agent_actor(tmp_path / "a", actor, {"test": True}, "test")
    loaded, metadata = load_agent_actor(path)
    assert metadata["actor"]["safety"]["keep_distance_m"] == 0.24 and loaded.safety == LAYER
    obs = ego((0.25, 0.0))
    raw = SharedActor(squash="clip")
    raw.load_state_dict(loaded.state_dict())
    np.testing.assert_array_equal(loaded.predict(obs)[0], LAYER.limit(obs, raw.predict(obs)[0]))


def test_safety_settings_are_checked() -> None:
    # the algorithm's config says whether its run trains a layer: team_ppo's does, team_sac's and
    # mappo's not
    TrainConfig(algo="team_ppo", ent_coef=0.0, safety_keep_distance_m=0.24)
    for algo, ent_coef in (("team_sac", "auto"), ("mappo", 0.0)):
        with pytest.raises(ConfigError, match=f"train.safety_keep_distance_m: {algo} does not"):
            TrainConfig(algo=algo, ent_coef=ent_coef, safety_keep_distance_m=0.24)
    with pytest.raises(ConfigError, match=r"must exceed task\.collision_distance_m"):
        check_train_task(
            TrainConfig(algo="team_ppo", ent_coef=0.0, safety_keep_distance_m=0.2), TaskConfig()
        )
    with pytest.raises(ConfigError, match="safety_horizon_s"):
        TrainConfig(algo="team_ppo", ent_coef=0.0, safety_horizon_s=0.0)
    with pytest.raises(ValueError, match="keep_distance_m"):
        SafetyLayer(keep_distance_m=float("nan"), horizon_s=0.1, max_speed_mps=0.5)


def test_team_ppo_learns_in_an_env_that_applies_the_layer() -> None:
    from siege_mj.envs.agents import MixedTeamVecEnv
    from siege_mj.training.team import SafetyVecEnv, safety_layer

    train = TrainConfig(
        algo="team_ppo", ent_coef=0.0, safety_keep_distance_m=0.24, safety_horizon_s=0.2
    )
    assert safety_layer(train, TaskConfig()) == LAYER
    wrapped = SafetyVecEnv(MixedTeamVecEnv((3, 6), 2, seed=1), LAYER)
    plain = MixedTeamVecEnv((3, 6), 2, seed=1)
    obs, plain_obs = wrapped.reset(), plain.reset()
    rng = np.random.default_rng(0)
    limited = 0
    for _ in range(30):
        actions = np.c_[np.ones(len(obs)), rng.uniform(-1, 1, len(obs))].astype(np.float32)
        safe = LAYER.limit(plain_obs, actions)
        limited += int((safe != actions).any())
        wrapped.step_async(actions)
        plain.step_async(safe)
        obs, plain_obs = wrapped.step_wait()[0], plain.step_wait()[0]
        np.testing.assert_array_equal(obs, plain_obs)
    assert limited  # the layer did act on these steps
