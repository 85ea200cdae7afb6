"""Can one shared, team-size-free network imitate the Traditional controller at n = 3..6? (issue 15)

The demonstrator is the Traditional controller with the gradual shrink the training
demonstrations use (``[train] demo_shrink_speed_mps = 0.1``). Per n it drives ``--worlds`` batched
kinematic worlds from random starts; every pursuer's ego observation
(:func:`siege_mj.task.observation.ego_observations`) and the action that produces its command
(:func:`siege_mj.sim.drive.commands_to_action`) become one training pair. One network,
:class:`siege_mj.policies.ego_set.EgoSetExtractor` plus a linear head, is fitted to all n at once
(mean squared error, minibatches alternating over n), then evaluated with
:class:`siege_mj.evaluation.policies.AgentPolicy` on ``--episodes`` random starts per n (seeds
0..N-1) and, at n = 3, the project's two held-out sets, on each of ``--backends``, beside the
demonstrator on the same episodes.

The controller keeps a phase (gathering, then closing) and a shrinking radius that the ego
observation does not show, so a memoryless copy can only approximate it: the gap between the two
columns is what behaviour cloning alone leaves for RL to close.

    python benchmarks/team_bc.py [--ns 3,4,5,6] [--demo-steps 300] [--worlds 64] [--epochs 30]
        [--episodes 100] [--seed 0] [--noise 0.3] [--backends kinematic,mujoco]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch as th
from torch import nn

from siege_mj.config import TaskConfig
from siege_mj.control.traditional import TraditionalController
from siege_mj.evaluation.policies import AgentPolicy, ScriptedPolicy
from siege_mj.evaluation.runner import evaluate
from siege_mj.policies.ego_set import EgoSetExtractor
from siege_mj.sim.drive import actions_to_commands, commands_to_action
from siege_mj.task.observation import ego_observation_bounds, ego_observations
from siege_mj.task.worlds import SiegeWorlds

SHRINK_MPS = 0.1  # [train] demo_shrink_speed_mps of the baselines


def demonstrations(
    n: int, steps: int, n_worlds: int, seed: int, noise_std: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """(ego observations, actions) of every pursuer over ``steps`` steps of ``n_worlds`` worlds.

    ``noise_std`` > 0 (DART): the worlds are driven with Gaussian noise on the controller's
    actions, while the label stays the controller's clean action, so the data also show how to
    recover from states beside the controller's own path."""
    task = TaskConfig(n_pursuers=n)
    worlds = SiegeWorlds(task, "kinematic", n_worlds)
    controller = TraditionalController(task, n_worlds, shrink_speed_mps=SHRINK_MPS)
    rng = np.random.default_rng([seed, n])
    noise_rng = np.random.default_rng([seed, n, 1])
    everyone = np.arange(n_worlds)
    worlds.reset(everyone, rng.integers(2**31 - 1, size=n_worlds))
    controller.reset()
    observations, actions = [], []
    for _ in range(steps):
        poses, velocities = worlds.measured_poses, worlds.velocities
        commands = controller.world_commands(
            everyone, poses[:, -1], velocities[:, -1], poses[:, :-1], velocities[:, :-1]
        )
        labels = np.stack([commands_to_action(c, task.vehicle) for c in commands])
        executed = commands
        if noise_std > 0:
            noisy = np.clip(labels + noise_rng.normal(0.0, noise_std, labels.shape), -1.0, 1.0)
            executed = actions_to_commands(noisy, task.vehicle, n)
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
            actions.append(labels[w].reshape(n, 2))
        worlds.step(executed)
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
    parser.add_argument(
        "--noise", type=float, default=0.0, help="DART: action noise std while demonstrating"
    )
    parser.add_argument(
        "--backends", default="kinematic", help="evaluation backends, comma-separated"
    )
    args = parser.parse_args()
    th.set_num_threads(1)
    ns = [int(v) for v in args.ns.split(",")]
    started = time.perf_counter()
    data = {n: demonstrations(n, args.demo_steps, args.worlds, args.seed, args.noise) for n in ns}
    for n, (o, _) in data.items():
        print(f"n={n}: {len(o)} agent-steps of demonstrations")
    actor = fit(data, args.epochs, args.seed)
    root = Path(__file__).resolve().parents[1] / "results"
    for backend in args.backends.split(","):
        print(
            f"\n{args.episodes} episodes per row (seeds 0..{args.episodes - 1}), {backend} backend"
        )
        print(
            "| n | starts | demonstrator success | collision | shared BC policy success | collision |"
        )
        print("|---:|:---|---:|---:|---:|---:|")
        rows = [(n, "random") for n in ns]
        if 3 in ns:  # the project's held-out sets are for three pursuers
            rows += [(3, "heldout_scenarios.json"), (3, "heldout_far_scenarios.json")]
        for n, starts in rows:
            scenarios = starts if starts == "random" else str(root / starts)
            task = TaskConfig(n_pursuers=n, scenarios=scenarios)
            seeds = range(args.episodes)
            demo = evaluate(
                ScriptedPolicy(TraditionalController(task, shrink_speed_mps=SHRINK_MPS)),
                task, backend, seeds, progress=False,
            ).summary  # fmt: skip
            cloned = evaluate(AgentPolicy(actor), task, backend, seeds, progress=False).summary
            print(
                f"| {n} | {starts.removesuffix('_scenarios.json')} "
                f"| {demo['success_rate']:.0%} | {demo['collision_rate']:.0%} "
                f"| {cloned['success_rate']:.0%} | {cloned['collision_rate']:.0%} |",
                flush=True,
            )
    print(
        f"\n({time.perf_counter() - started:.0f} s; {sum(p.numel() for p in actor.parameters())} parameters, one network for every n)"
    )


if __name__ == "__main__":
    main()
