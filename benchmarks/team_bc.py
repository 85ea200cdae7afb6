"""Can one shared, team-size-free network imitate the Traditional controller at n = 3..6? (issue 15)

The demonstrator is the Traditional controller with the gradual shrink the training
demonstrations use (``[train] demo_shrink_speed_mps = 0.1``). Per n it drives ``--worlds`` batched
kinematic worlds from random starts; every pursuer's ego observation
(:func:`siege_mj.task.observation.ego_observations`) and the action that produces its command
(:func:`siege_mj.sim.drive.commands_to_action`) become one training pair. One network,
:class:`siege_mj.policies.ego_set.EgoSetExtractor` plus a linear head, is fitted to all n at once
(mean squared error, minibatches alternating over n), then evaluated with
:class:`siege_mj.evaluation.policies.AgentPolicy` on ``--episodes`` random starts per n (seeds
0..N-1, the kinematic twin), beside the demonstrator on the same episodes.

The controller keeps a phase (gathering, then closing) and a shrinking radius that the ego
observation does not show, so a memoryless copy can only approximate it: the gap between the two
columns is what behaviour cloning alone leaves for RL to close.

    python benchmarks/team_bc.py [--ns 3,4,5,6] [--demo-steps 300] [--worlds 64] [--epochs 30]
        [--episodes 100] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch as th
from torch import nn

from siege_mj.config import TaskConfig
from siege_mj.control.traditional import TraditionalController
from siege_mj.evaluation.policies import AgentPolicy, ScriptedPolicy
from siege_mj.evaluation.runner import evaluate
from siege_mj.policies.ego_set import EgoSetExtractor
from siege_mj.sim.drive import commands_to_action
from siege_mj.task.observation import ego_observation_bounds, ego_observations
from siege_mj.task.worlds import SiegeWorlds

SHRINK_MPS = 0.1  # [train] demo_shrink_speed_mps of the baselines


def demonstrations(n: int, steps: int, n_worlds: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(ego observations, actions) of every pursuer over ``steps`` steps of ``n_worlds`` worlds."""
    task = TaskConfig(n_pursuers=n)
    worlds = SiegeWorlds(task, "kinematic", n_worlds)
    controller = TraditionalController(task, n_worlds, shrink_speed_mps=SHRINK_MPS)
    rng = np.random.default_rng([seed, n])
    everyone = np.arange(n_worlds)
    worlds.reset(everyone, rng.integers(2**31 - 1, size=n_worlds))
    controller.reset()
    observations, actions = [], []
    for _ in range(steps):
        poses, velocities = worlds.measured_poses, worlds.velocities
        commands = controller.world_commands(
            everyone, poses[:, -1], velocities[:, -1], poses[:, :-1], velocities[:, :-1]
        )
        for w in range(n_worlds):
            s = worlds.state(w)
            observations.append(
                ego_observations(
                    s.target_pose,
                    s.pursuer_poses,
                    float(s.target_velocity[0]),
                    s.pursuer_velocities[:, 0],
                )
            )
            actions.append(commands_to_action(commands[w], task.vehicle).reshape(n, 2))
        worlds.step(commands)
        ended = np.flatnonzero(worlds.ended)
        if ended.size:
            worlds.reset(ended, rng.integers(2**31 - 1, size=ended.size))
            controller.reset(ended)
    return np.concatenate(observations), np.concatenate(actions)


class SharedActor(nn.Module):
    """EgoSetExtractor, one hidden layer, tanh: an agent's (v, ω) action from its ego observation."""

    def __init__(self, n: int) -> None:
        super().__init__()
        import gymnasium as gym

        low, high = ego_observation_bounds(n)
        self.features = EgoSetExtractor(gym.spaces.Box(low, high, dtype=np.float32))
        self.head = nn.Sequential(
            nn.Linear(self.features.features_dim, 64), nn.ReLU(), nn.Linear(64, 2), nn.Tanh()
        )

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.head(self.features(observations))

    def predict(
        self, observations: np.ndarray, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        with th.no_grad():
            return self(th.as_tensor(observations, dtype=th.float32)).numpy(), None


def fit(data: dict[int, tuple[np.ndarray, np.ndarray]], epochs: int, seed: int) -> SharedActor:
    """One network for every n (its parameters do not depend on n)."""
    th.manual_seed(seed)
    actor = SharedActor(min(data))
    optimizer = th.optim.Adam(actor.parameters(), lr=1e-3)
    rng = np.random.default_rng(seed)
    tensors = {n: (th.as_tensor(o), th.as_tensor(a)) for n, (o, a) in data.items()}
    for epoch in range(epochs):
        losses = []
        batches = [(n, i) for n, (o, _) in tensors.items() for i in range(0, len(o), 512)]
        for k in rng.permutation(len(batches)):
            n, _ = batches[k]
            o, a = tensors[n]
            pick = th.as_tensor(rng.integers(0, len(o), 512))
            loss = ((actor(o[pick]) - a[pick]) ** 2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
        if epoch % 10 == 9 or epoch == epochs - 1:
            print(f"  epoch {epoch + 1}: mse {np.mean(losses):.4f}", flush=True)
    return actor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ns", default="3,4,5,6")
    parser.add_argument("--demo-steps", type=int, default=300, help="control steps per world")
    parser.add_argument("--worlds", type=int, default=64)
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    th.set_num_threads(1)
    ns = [int(v) for v in args.ns.split(",")]
    started = time.perf_counter()
    data = {n: demonstrations(n, args.demo_steps, args.worlds, args.seed) for n in ns}
    for n, (o, _) in data.items():
        print(f"n={n}: {len(o)} agent-steps of demonstrations")
    actor = fit(data, args.epochs, args.seed)
    print(f"\n{args.episodes} random starts per n (seeds 0..{args.episodes - 1}), kinematic twin")
    print("| n | demonstrator success | collision | shared BC policy success | collision |")
    print("|---:|---:|---:|---:|---:|")
    for n in ns:
        task = TaskConfig(n_pursuers=n)
        seeds = range(args.episodes)
        demo = evaluate(
            ScriptedPolicy(TraditionalController(task, shrink_speed_mps=SHRINK_MPS)),
            task, "kinematic", seeds, progress=False,
        ).summary  # fmt: skip
        cloned = evaluate(AgentPolicy(actor), task, "kinematic", seeds, progress=False).summary
        print(
            f"| {n} | {demo['success_rate']:.0%} | {demo['collision_rate']:.0%} "
            f"| {cloned['success_rate']:.0%} | {cloned['collision_rate']:.0%} |",
            flush=True,
        )
    print(
        f"\n({time.perf_counter() - started:.0f} s; {sum(p.numel() for p in actor.parameters())} parameters, one network for every n)"
    )


if __name__ == "__main__":
    main()
