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
            "the paper sets it; physics: where contact physics matters, MuJoCo only; hard: tasks "
            "with headroom, each with a feasibility witness, a policy that is not learned and "
            "captures in at least 90 % of the test episodes), its team size and its Gymnasium "
            "id. Commands that take --task NAME run on one; "
            "gymnasium.make(GYM_ID) and siege_mj.parallel_env(task=NAME) build it."
        ),
    )
    p.add_argument("--tier", choices=TIERS, help="only the tasks of this tier (default: all)")
    p.add_argument(
        "--json",
        action="store_true",
        help="print a JSON list of {name, tier, n_pursuers, gym_id, backends, test_seeds, "
        "heldout_seeds, witness, description} instead of the table",
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Print the table or the JSON list."""
    rows = [t.summary() for t in TASKS.values() if args.tier in (None, t.tier)]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    name_width = max(len("name"), *(len(row["name"]) for row in rows))
    id_width = max(len("gym id"), *(len(row["gym_id"]) for row in rows))
    print(
        f"{'name':<{name_width}} {'tier':<8} {'n':>2}  {'gym id':<{id_width}} {'backends':<17} "
        f"{'witness':<8} description"
    )
    for row in rows:
        print(
            f"{row['name']:<{name_width}} {row['tier']:<8} {row['n_pursuers']:>2}  "
            f"{row['gym_id']:<{id_width}} {','.join(row['backends']):<17} "
            f"{row['witness'] or '-':<8} {row['description']}"
        )
