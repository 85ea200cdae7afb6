"""Choose among a team run's evaluated actors on a validation set of starts of its own.

A team run keeps every actor its periodic evaluation saw (``RUN/eval_actors/step_<N>.agent.pt``).
This plays each on the same ``--episodes`` random starts per team size of the validation set
(benchmarks/validation_set.py) and prints one row per actor: success / collisions at each n. The
choice is the actor with the highest worst-n success rate; ties go to fewer collisions over all n,
then to the earlier step.

    python benchmarks/choose_actor.py RUN [RUN ...] [--ns 3,4,5,6] [--episodes 200]
        [--backend kinematic] [--first-seed 2000000] [--every 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import validation_set

from siege_mj.evaluation.policies import resolve_policy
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
    validation_set.add_arguments(parser)
    parser.add_argument("--every", type=int, default=1, help="play every k-th actor only")
    args = parser.parse_args()
    if args.episodes < 1 or args.every < 1:
        parser.error("--episodes and --every must be >= 1")
    actors = actors_of(args.runs, args.every)
    started = time.perf_counter()
    validation_set.print_header(args, "actor", "success / collisions")
    scores = []
    for path in actors:
        rates = [
            (s["success_rate"], s["collision_rate"])
            for s in validation_set.summaries(
                lambda task, path=path: resolve_policy(str(path), task), args
            )
        ]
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
