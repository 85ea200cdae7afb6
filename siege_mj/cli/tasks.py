"""``siege-mj tasks``: the suite's named tasks (siege_mj/task/suite.py)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from siege_mj.task.suite import TASKS, TIERS


def add_parser(subparsers: Any) -> None:
    """The ``tasks`` sub-command."""
    p = subparsers.add_parser(
        "tasks",
        help="list the suite's named tasks (tier, team size, gym id)",
        description=(
            "List the named tasks of the suite: each a fixed task configuration with its test "
            "seeds (the episodes reports score) and held-out seeds, a tier (classic: the task as "
            "the paper sets it; physics: where contact physics matters, MuJoCo only), its team "
            "size and its Gymnasium id. Commands that take --task NAME run on one; "
            "gymnasium.make(GYM_ID) and siege_mj.parallel_env(task=NAME) build it."
        ),
    )
    p.add_argument("--tier", choices=TIERS, help="only the tasks of this tier (default: all)")
    p.add_argument(
        "--json",
        action="store_true",
        help="print a JSON list of {name, tier, n_pursuers, gym_id, backends, test_seeds, "
        "heldout_seeds, description} instead of the table",
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Print the table or the JSON list."""
    rows = [t.summary() for t in TASKS.values() if args.tier in (None, t.tier)]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{'name':<13} {'tier':<8} {'n':>2}  {'gym id':<26} {'backends':<17} description")
    for row in rows:
        print(
            f"{row['name']:<13} {row['tier']:<8} {row['n_pursuers']:>2}  {row['gym_id']:<26} "
            f"{','.join(row['backends']):<17} {row['description']}"
        )
