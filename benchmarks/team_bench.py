"""Every policy that runs at any team size, on identical episodes at n = 3..6 (issue 15's table).

For each n, ``--episodes`` random starts (seeds 0..N-1) and, at n = 3, the project's two held-out
sets; each policy plays the same episodes on ``--backend``. Prints one markdown table of success
and collision rates; the Traditional controller with its default gains is the paper's reference,
``traditional_team`` the same controller with TEAM_GAINS.

    python benchmarks/team_bench.py [--policies traditional,traditional_team,team_bc,...]
        [--ns 3,4,5,6] [--episodes 100] [--backend mujoco] [--scenarios random] [--first-seed 0]
        [--json OUT]

``--json`` also writes every episode of every row (``{policy: {"n=N starts": [episode, ...]}}``,
the runner's per-episode records), the reference that tests/test_regression.py pins.

``--first-seed`` moves the random starts (a validation set beside the bench's seeds 0..99 to choose
between checkpoints; the held-out sets, files of 100 starts, are then left out).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import resolve_policy
from siege_mj.evaluation.runner import evaluate

RESULTS = Path(__file__).resolve().parents[1] / "results"
HELDOUT = ("heldout_scenarios.json", "heldout_far_scenarios.json")  # three pursuers each


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--policies", default="traditional,traditional_team,team_bc")
    parser.add_argument("--ns", default="3,4,5,6")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--backend", default="mujoco", choices=("mujoco", "kinematic"))
    parser.add_argument("--scenarios", default="random", help="the starts at every n")
    parser.add_argument("--first-seed", type=int, default=0, help="seed of the first start")
    parser.add_argument("--json", metavar="OUT", help="also write every episode to OUT")
    args = parser.parse_args()
    policies = args.policies.split(",")
    rows = [(int(n), args.scenarios) for n in args.ns.split(",")]
    if any(n == 3 for n, _ in rows) and args.first_seed == 0:
        rows += [(3, str(RESULTS / name)) for name in HELDOUT]
    seeds = range(args.first_seed, args.first_seed + args.episodes)
    started = time.perf_counter()
    print(
        f"{args.episodes} episodes per row (seeds {seeds.start}..{seeds.stop - 1}), "
        f"{args.backend} backend"
    )
    print("success / collisions per policy\n")
    print("| n | starts | " + " | ".join(policies) + " |")
    print("|---:|:---|" + "---:|" * len(policies))
    episodes: dict[str, dict[str, list[dict]]] = {name: {} for name in policies}
    for n, scenarios in rows:
        starts = Path(scenarios).name.removesuffix("_scenarios.json")
        task = dataclasses.replace(TaskConfig(), n_pursuers=n, scenarios=scenarios)
        cells = []
        for name in policies:
            result = evaluate(
                resolve_policy(name, task), task, args.backend, seeds,
                progress=False, policy_name=name,
            )  # fmt: skip
            summary = result.summary
            episodes[name][f"n={n} {starts}"] = result.per_episode
            cells.append(f"{summary['success_rate']:.0%} / {summary['collision_rate']:.0%}")
        print(f"| {n} | {starts} | " + " | ".join(cells) + " |", flush=True)
    print(f"\n({time.perf_counter() - started:.0f} s)")
    if args.json:
        meta = {"backend": args.backend, "seeds": [seeds.start, seeds.stop]}
        Path(args.json).write_text(json.dumps({**meta, "episodes": episodes}, indent=1) + "\n")


if __name__ == "__main__":
    main()
