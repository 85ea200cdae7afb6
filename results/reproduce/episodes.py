"""Observations and rewards of 60 (kinematic) or 40 (MuJoCo) episodes of seeded random actions on
the shipped configuration's task (relative observation, wide starts, shaped reward), saved to
OUT.npz; with two files, compares them value by value.

    python results/reproduce/episodes.py BACKEND EPISODES OUT.npz
    python results/reproduce/episodes.py --compare A.npz B.npz

The first form runs on whichever siege_mj is imported (PYTHONPATH=<a git archive> for an old one).
"""

from __future__ import annotations

import sys

import numpy as np


def record(backend: str, episodes: int, out: str) -> None:
    import gymnasium as gym

    import siege_mj  # noqa: F401  (registers the ids)

    env_id = "siege_mj/Siege-v0" if backend == "mujoco" else "siege_mj/SiegeKinematic-v0"
    env = gym.make(env_id, observation="relative", scenarios="wide", reward={"kind": "shaped"})
    rng = np.random.default_rng(0)
    rows, rewards, episode_of = [], [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=1000 + episode)
        rows.append(obs)
        rewards.append(np.nan)
        episode_of.append(episode)
        done = False
        while not done:
            action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32) * 0.6 + 0.3
            obs, reward, terminated, truncated, _ = env.step(action)
            rows.append(obs)
            rewards.append(reward)
            episode_of.append(episode)
            done = terminated or truncated
    np.savez(out, obs=np.array(rows), rew=np.array(rewards), ep=np.array(episode_of))


def compare(a_path: str, b_path: str) -> None:
    a, b = np.load(a_path), np.load(b_path)
    print(f"{a_path}: {len(a['obs'])} rows; {b_path}: {len(b['obs'])} rows")
    same_shape = a["obs"].shape == b["obs"].shape
    print("same episodes and lengths:", same_shape and bool((a["ep"] == b["ep"]).all()))
    if not same_shape:
        return
    d_obs = np.abs(a["obs"] - b["obs"])
    d_rew = np.abs(np.nan_to_num(a["rew"]) - np.nan_to_num(b["rew"]))
    print(
        f"observations (float32) that differ: {int((d_obs > 0).sum())}, largest {d_obs.max():.3g}"
    )
    print(
        f"rewards (float64) that differ: {int((d_rew > 0).sum())} of {len(d_rew)} steps, "
        f"largest {d_rew.max():.3g}"
    )
    f32 = np.nan_to_num(a["rew"]).astype(np.float32) != np.nan_to_num(b["rew"]).astype(np.float32)
    print(f"rewards that differ as float32 (what SB3's replay buffer stores): {int(f32.sum())}")


if __name__ == "__main__":
    if sys.argv[1] == "--compare":
        compare(sys.argv[2], sys.argv[3])
    else:
        record(sys.argv[1], int(sys.argv[2]), sys.argv[3])
