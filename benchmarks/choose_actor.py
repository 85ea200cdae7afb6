"""Choose among a team run's evaluated actors on a validation set of starts of its own.

A team run keeps every actor its periodic evaluation saw (``RUN/eval_actors/step_<N>.agent.pt``).
This plays each on the same ``--episodes`` random starts per team size, from ``--first-seed``
(default 2,000,000: beside the bench's seeds 0..99 and the runs' evaluation seeds from 1,000,000),
and prints one row per actor: success / collisions at each n. The choice is the actor with the
highest worst-n success rate; ties go to fewer collisions over all n, then to the earlier step.

    python benchmarks/choose_actor.py RUN [RUN ...] [--ns 3,4,5,6] [--episodes 200]
        [--backend kinematic] [--first-seed 2000000] [--every 1]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import resolve_policy
from siege_mj.evaluation.runner import evaluate
from siege_mj.training.team import EVAL_ACTORS


def actors_of(runs: list[str], every: int) -> list[Path]:
    """Every ``every``-th evaluated actor of each run, in step order; exits naming a run without."""
    found = []
    for run in runs:
        kept = sorted((Path(run).expanduser() / EVAL_ACTORS).glob("step_*.agent.pt"))
        if not kept:
            sys.exit(f"choose_actor: {run}: no {EVAL_ACTORS}/step_*.agent.pt (not a team run?)")
        found += kept[::every]
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", help="team run folders")
    parser.add_argument("--ns", default="3,4,5,6", help="team sizes, comma-separated")
    parser.add_argument("--episodes", type=int, default=200, help="random starts per team size")
    parser.add_argument("--backend", default="kinematic", choices=("mujoco", "kinematic"))
    parser.add_argument("--first-seed", type=int, default=2_000_000, help="seed of the first start")
    parser.add_argument("--every", type=int, default=1, help="play every k-th actor only")
    args = parser.parse_args()
    if args.episodes < 1 or args.every < 1:
        parser.error("--episodes and --every must be >= 1")
    ns = [int(n) for n in args.ns.split(",")]
    seeds = range(args.first_seed, args.first_seed + args.episodes)
    actors = actors_of(args.runs, args.every)
    started = time.perf_counter()
    print(
        f"{args.episodes} random starts per n (seeds {seeds.start}..{seeds.stop - 1}), "
        f"{args.backend} backend; success / collisions\n"
    )
    print("| actor | " + " | ".join(f"n = {n}" for n in ns) + " |")
    print("|:---|" + "---:|" * len(ns))
    scores = []
    for path in actors:
        rates = []
        for n in ns:
            task = dataclasses.replace(TaskConfig(), n_pursuers=n, scenarios="random")
            summary = evaluate(
                resolve_policy(str(path), task), task, args.backend, seeds, progress=False
            ).summary
            rates.append((summary["success_rate"], summary["collision_rate"]))
        name = f"{path.parent.parent.name}/{path.name.removesuffix('.agent.pt')}"
        print(
            f"| {name} | " + " | ".join(f"{s:.1%} / {c:.1%}" for s, c in rates) + " |", flush=True
        )
        scores.append((-min(s for s, _ in rates), sum(c for _, c in rates), len(scores), path))
    best = min(scores)
    print(f"\nchosen (highest worst-n success, then fewest collisions): {best[3]}")
    print(f"({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
