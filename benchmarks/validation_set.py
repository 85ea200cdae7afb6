"""The validation set of the team benchmarks: random starts per team size from seed 2,000,000,
beside the bench's seeds 0..99 and the training runs' evaluation seeds from 1,000,000, so that a
choice made on it (a checkpoint, a setting) is not made on the bench. Shared by
benchmarks/choose_actor.py and benchmarks/safety_layer.py."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable
from typing import Any

from siege_mj.config import TaskConfig
from siege_mj.evaluation.runner import evaluate

FIRST_SEED = 2_000_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--ns``, ``--episodes``, ``--backend`` and ``--first-seed``."""
    parser.add_argument("--ns", default="3,4,5,6", help="team sizes, comma-separated")
    parser.add_argument("--episodes", type=int, default=200, help="random starts per team size")
    parser.add_argument("--backend", default="kinematic", choices=("mujoco", "kinematic"))
    parser.add_argument(
        "--first-seed", type=int, default=FIRST_SEED, help="seed of the first start"
    )


def summaries(policy_for: Callable[[TaskConfig], Any], args: argparse.Namespace) -> list[dict]:
    """The evaluation summary at each of ``args.ns`` of the policy ``policy_for(task)`` builds."""
    seeds = range(args.first_seed, args.first_seed + args.episodes)
    out = []
    for n in (int(n) for n in args.ns.split(",")):
        task = dataclasses.replace(TaskConfig(), n_pursuers=n, scenarios="random")
        out.append(evaluate(policy_for(task), task, args.backend, seeds, progress=False).summary)
    return out


def print_header(args: argparse.Namespace, first_column: str, what: str) -> None:
    """The set's description, then a markdown header: ``first_column`` and one column per n."""
    last = args.first_seed + args.episodes - 1
    print(
        f"{args.episodes} random starts per n (seeds {args.first_seed}..{last}), "
        f"{args.backend} backend; {what}\n"
    )
    ns = args.ns.split(",")
    print(f"| {first_column} | " + " | ".join(f"n = {n}" for n in ns) + " |")
    print("|:---|" + "---:|" * len(ns))
