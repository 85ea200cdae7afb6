"""Who collides, and when: every collision of a policy on random starts at one team size.

Plays ``--policy`` on ``--episodes`` random (or ``--scenarios wide``) starts at ``--n`` pursuers from ``--first-seed``
(default 2,000,000, the validation set of benchmarks/choose_actor.py) on the kinematic twin, and
prints one row per episode that ended in a collision: its seed, step, and the vehicles within the
collision distance (pursuers by their index in the start, whose random layout spreads them over an
arc in index order; or the target).

    python benchmarks/team_collisions.py [--policy baselines/init/team_ppo_stage3.agent.pt]
        [--n 6] [--episodes 200] [--first-seed 2000000] [--backend kinematic] [--scenarios random]
"""

from __future__ import annotations

import argparse
import collections
import dataclasses

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import resolve_policy
from siege_mj.evaluation.runner import run_episode
from siege_mj.task.task import SiegeTask


def colliding(task: SiegeTask, collision_m: float) -> list[str]:
    """The pairs within ``collision_m`` now, as "i-j" or "i-target"."""
    state = task.state()
    xy = state.pursuer_poses[:, :2]
    n = len(xy)
    found = [
        f"{i}-{j}"
        for i in range(n)
        for j in range(i + 1, n)
        if np.linalg.norm(xy[i] - xy[j]) <= collision_m
    ]
    found += [
        f"{i}-target"
        for i in range(n)
        if np.linalg.norm(xy[i] - state.target_pose[:2]) <= collision_m
    ]
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--policy", default="baselines/init/team_ppo_stage3.agent.pt")
    parser.add_argument("--n", type=int, default=6, help="pursuers")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--first-seed", type=int, default=2_000_000)
    parser.add_argument("--backend", default="kinematic", choices=("mujoco", "kinematic"))
    parser.add_argument("--scenarios", default="random", choices=("random", "wide"))
    args = parser.parse_args()
    config = dataclasses.replace(TaskConfig(), n_pursuers=args.n, scenarios=args.scenarios)
    policy = resolve_policy(args.policy, config)
    task = SiegeTask(config, args.backend)
    last = args.first_seed + args.episodes - 1
    print(
        f"{args.policy}, n = {args.n}, {args.scenarios} starts, seeds {args.first_seed}..{last}, "
        f"{args.backend} backend\n"
    )
    print("| seed | step | within the collision distance |\n|---:|---:|:---|")
    counts: collections.Counter[str] = collections.Counter()
    for seed in range(args.first_seed, args.first_seed + args.episodes):
        episode = run_episode(task, policy, seed)  # the task is left at the episode's end
        if episode["outcome"] == "collision":
            who = colliding(task, config.collision_distance_m)
            counts.update(who)
            print(f"| {seed} | {episode['steps']} | {', '.join(who)} |", flush=True)
    total = sum(counts.values())
    print(f"\n{total} colliding pair(s): " + ", ".join(f"{k} {v}" for k, v in counts.most_common()))


if __name__ == "__main__":
    main()
