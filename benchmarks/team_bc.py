"""Can one shared, team-size-free network imitate the Traditional controller at n = 3..6? (issue 15)

The demonstrator is the Traditional controller with the gradual shrink the training
demonstrations use (``[train] demo_shrink_speed_mps = 0.1``). Per n it drives ``--worlds`` batched
kinematic worlds from random starts; every pursuer's ego observation
(:func:`siege_mj.task.observation.ego_observations`) and the action that produces its command
(the vehicle dynamics' ``commands_to_action``) become one training pair
(:func:`siege_mj.training.cloning.agent_demonstrations`). One network,
:class:`siege_mj.policies.ego_set.SharedActor`, is fitted to all n at once (mean squared error,
minibatches alternating over n: :func:`~siege_mj.training.cloning.clone_shared_actor`), then
evaluated with
:class:`siege_mj.evaluation.policies.AgentPolicy` on ``--episodes`` random starts per n (seeds
0..N-1) and, at n = 3, the project's two held-out sets, on each of ``--backends``, beside the
demonstrator on the same episodes.

The controller keeps a phase (gathering, then closing) and a shrinking radius that the ego
observation does not show, so a memoryless copy can only approximate it: the gap between the two
columns is what behaviour cloning alone leaves for RL to close.

    python benchmarks/team_bc.py [--ns 3,4,5,6] [--demo-steps 300] [--worlds 64] [--epochs 30]
        [--episodes 100] [--seed 0] [--noise 0.3] [--backends kinematic,mujoco] [--save STEM]
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import torch as th

from siege_mj.config import TaskConfig
from siege_mj.control.traditional import TEAM_GAINS, TraditionalController
from siege_mj.evaluation.policies import AgentPolicy, ScriptedPolicy
from siege_mj.evaluation.runner import evaluate
from siege_mj.evaluation.shared import save_agent_actor
from siege_mj.training.cloning import (
    DEMONSTRATION_GAINS,
    agent_demonstrations,
    clone_shared_actor,
)

DEMONSTRATORS = {
    "shrink": (DEMONSTRATION_GAINS, "traditional, shrink 0.1 m/s"),
    "team": (TEAM_GAINS, "traditional_team (TEAM_GAINS)"),
}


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
        "--demonstrator",
        choices=sorted(DEMONSTRATORS),
        default="shrink",
        help="the Traditional controller's gains: the training demonstrations' (shrink) or TEAM_GAINS",
    )
    parser.add_argument(
        "--squash",
        choices=("tanh", "clip"),
        default="tanh",
        help="the actor's output: tanh (team_bc) or linear and clipped (a team_ppo init_policy)",
    )
    parser.add_argument(
        "--backends", default="kinematic", help="evaluation backends, comma-separated"
    )
    parser.add_argument(
        "--save", metavar="STEM", help="also write the actor as STEM.agent.pt + STEM.agent.json"
    )
    args = parser.parse_args()
    th.set_num_threads(1)
    ns = [int(v) for v in args.ns.split(",")]
    gains, demonstrator = DEMONSTRATORS[args.demonstrator]
    started = time.perf_counter()
    data = {
        n: agent_demonstrations(
            TaskConfig(n_pursuers=n),
            args.demo_steps,
            args.worlds,
            args.seed,
            args.noise,
            gains,
        )
        for n in ns
    }
    for n, (o, _) in data.items():
        print(f"n={n}: {len(o)} agent-steps of demonstrations")
    actor = clone_shared_actor(
        data, args.epochs, args.seed, log=lambda line: print(line, flush=True), squash=args.squash
    )
    if args.save:
        trained_on = {
            "n_pursuers": ns,
            "backend": "kinematic",
            "scenarios": "random",
            "demonstrator": demonstrator,
            "dart_noise_std": args.noise,
            "agent_steps": {str(n): len(o) for n, (o, _) in data.items()},
            "epochs": args.epochs,
            "seed": args.seed,
        }
        command = shlex.join(["python", "benchmarks/team_bc.py", *sys.argv[1:]])
        print(f"wrote {save_agent_actor(args.save, actor, trained_on, command)}")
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
                ScriptedPolicy(TraditionalController(task, gains=gains)),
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
