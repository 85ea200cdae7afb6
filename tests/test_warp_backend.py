"""backend = "mujoco_warp" on Warp's CPU device, against the C backend (issue 29 item 3).

MuJoCo Warp's CPU device takes a few ms a physics step even replaying a captured graph, so these
tests keep to a few hundred steps each; the longer comparison is benchmarks/warp_agreement.py
(results/physics/warp_agreement.txt).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from siege_mj.config import PhysicsParams, TaskConfig
from siege_mj.sim.warp_backend import warp_available

needs_warp = pytest.mark.skipif(
    not warp_available(), reason="mujoco_warp is not installed (the [warp] extra)"
)

SHORT = TaskConfig(max_steps=3)


@pytest.fixture(scope="module")
def compiled_kernels():
    """Warp's kernels compiled once for all test workers (its on-disk cache, under a lock)."""
    from filelock import FileLock

    from siege_mj.sim.warp_backend import warm_up

    cache = os.path.expanduser("~/.cache")
    os.makedirs(cache, exist_ok=True)
    with FileLock(os.path.join(cache, "siege-mj-warp-warm-up.lock")):
        warm_up("cpu")


@needs_warp
def test_the_physics_checks_agree_with_the_c_backend_world_by_world(compiled_kernels):
    from siege_mj.sim2real import manoeuvres as agreement

    c = agreement.manoeuvre_figures(agreement.c_batch, 1.0)
    warp = agreement.manoeuvre_figures(agreement.warp_batch("cpu"), 1.0)
    for name, tolerance in agreement.TOLERANCES.items():
        assert abs(warp[name] - c[name]) <= tolerance, (name, warp[name], c[name])
    # The slip world alone had friction 0.1: per-world physics reached it, and only it.
    assert warp["slip_excess_mps"] > 0.2 and abs(warp["straight_speed_mps"] - 0.3) < 0.01


@needs_warp
def test_traditional_episodes_end_alike_on_both_backends(compiled_kernels):
    from siege_mj.evaluation.runner import evaluate

    task = TaskConfig(max_steps=60)
    seeds = [0, 1, 2, 3]
    c = evaluate("traditional", task, "mujoco", seeds, False, n_worlds=4).per_episode
    warp = evaluate("traditional", task, "mujoco_warp", seeds, False, n_worlds=4).per_episode
    assert [r["outcome"] for r in warp] == [r["outcome"] for r in c]
    assert "captured" in [r["outcome"] for r in c]
    for a, b in zip(c, warp, strict=True):
        assert abs(a["steps"] - b["steps"]) <= 1
        assert abs(a["path_length_m"] - b["path_length_m"]) < 0.02


@needs_warp
@pytest.mark.parametrize("randomized", [False, True])
def test_world_i_is_the_single_env_seeded_s_plus_i_bit_for_bit(compiled_kernels, randomized):
    import dataclasses

    from siege_mj.config import RandomizationConfig
    from siege_mj.envs.gym_env import SiegeEnv
    from siege_mj.envs.vector import SiegeVectorEnv

    # Randomized: each world's own friction, mass, servo and latency draws (set_world_physics).
    task = dataclasses.replace(SHORT, randomization=RandomizationConfig(enabled=randomized))
    actions = np.random.default_rng(3).uniform(-1, 1, (2, 2, 6)).astype(np.float32)
    vec = SiegeVectorEnv(2, "mujoco_warp", task=task)
    batched = [vec.reset(seed=40)[0]]
    batched += [vec.step(action)[0] for action in actions]
    for world in range(2):
        single = SiegeEnv("mujoco_warp", task=task)
        rows = [single.reset(seed=40 + world)[0]]
        rows += [single.step(action[world])[0] for action in actions]
        for got, want in zip(batched, rows, strict=True):
            assert got[world].tobytes() == want.tobytes()


@needs_warp
def test_a_diverged_world_is_flagged_and_frozen_while_the_others_go_on(compiled_kernels):
    from siege_mj.sim.warp_backend import WarpMujocoBackend

    sim = WarpMujocoBackend(["pursuer0"], 3, device="cpu")
    sim.reset([0, 1, 2], np.zeros((3, 1, 3)))
    qvel = sim.warp_data.qvel.numpy()
    qvel[1] = np.nan  # a blown-up world
    sim.warp_data.qvel.assign(qvel)
    frozen = sim.poses()[1].copy()
    commands = np.full((3, 1, 2), 0.3)
    sim.step(commands, 0.1)
    assert sim.diverged.tolist() == [False, True, False]
    assert "non-finite" in sim.divergence_reasons()[1]
    moved = sim.poses()
    assert np.array_equal(moved[1], frozen) and (moved[[0, 2], 0, 0] > 0.005).all()
    commands[1] = np.nan  # a diverged world's commands are ignored
    sim.step(commands, 0.1)  # it stays frozen; the others go on
    assert np.array_equal(sim.poses()[1], frozen) and sim.poses()[0, 0, 0] > moved[0, 0, 0]
    sim.reset([1], np.zeros((1, 1, 3)))
    assert not sim.diverged.any() and sim.divergence_reasons() == {}
    sim.step(np.full((3, 1, 2), 0.3), 0.1)
    assert np.isfinite(sim.poses()).all() and sim.poses()[1, 0, 0] > 0.005


@needs_warp
def test_per_world_physics_and_latency_reach_their_world_only(compiled_kernels):
    from siege_mj.sim.warp_backend import WarpMujocoBackend

    sim = WarpMujocoBackend(["pursuer0"], 2, device="cpu")
    slow = PhysicsParams(wheel_friction=0.3, speed_scale=0.5)
    sim.set_world_physics(1, [slow], 0.05)
    sim.reset([0, 1], np.zeros((2, 1, 3)))
    friction = sim.warp_model.geom_friction.numpy()[
        :, sim.model.geom("pursuer0/left_wheel_contact").id
    ]
    assert friction[0, 0] == pytest.approx(1.0) and friction[1, 0] == pytest.approx(0.3)
    assert sim.latency_steps.tolist() == [0, 10]
    sim.step(np.full((2, 1, 2), [0.4, 0.0]), 0.5)
    speed = sim.body_velocities()[:, 0, 0]
    assert speed[0] == pytest.approx(0.4, abs=0.01) and speed[1] == pytest.approx(0.2, abs=0.01)


@needs_warp
def test_the_sb3_vec_env_runs_on_it(compiled_kernels):
    from stable_baselines3.common.vec_env import VecEnv

    from siege_mj.envs.vector import SiegeVecEnv

    vec = SiegeVecEnv(2, "mujoco_warp", task=SHORT, seed=5)
    assert isinstance(vec, VecEnv)
    obs = vec.reset()
    for _ in range(3):
        obs, _rewards, dones, infos = vec.step(np.zeros((2, 6), np.float32))
    assert obs.shape == (2, vec.observation_space.shape[0]) and dones.all()
    assert all(info["TimeLimit.truncated"] for info in infos)


def test_without_the_extra_the_cli_names_it(monkeypatch, capsys):
    import siege_mj.sim.warp_backend as warp_backend
    from siege_mj.cli import main

    monkeypatch.setattr(warp_backend, "warp_available", lambda: False)
    code = main(["eval", "traditional", "--backend", "mujoco_warp", "--episodes", "1"])
    assert code == 2
    assert "pip install 'siege-mj[warp]'" in capsys.readouterr().err


@needs_warp
def test_eval_and_replay_take_the_backend(compiled_kernels, tmp_path, capsys):
    import json

    from siege_mj.cli import main

    out = tmp_path / "e.json"
    assert (
        main(
            [
                "eval",
                "traditional",
                "--backend",
                "mujoco_warp",
                "--episodes",
                "1",
                "--json",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    assert json.loads(out.read_text())["per_episode"][0]["outcome"] == "captured"
    log = tmp_path / "cmds.csv"
    log.write_text(
        "t,vehicle,x,y,yaw,cmd_v,cmd_w\n0,pursuer0,0,0,0,0.3,0\n0.1,pursuer0,,,,0.3,0.5\n0.2,pursuer0,,,,0,0\n"
    )
    traj = tmp_path / "traj.csv"
    assert main(["replay", str(log), "--backend", "mujoco_warp", "--out", str(traj)]) == 0
    rows = traj.read_text().splitlines()
    assert len(rows) == 4 and float(rows[-1].split(",")[2]) > 0.02
