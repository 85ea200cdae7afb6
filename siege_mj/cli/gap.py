"""``siege-mj gap``: a policy's robustness to the sim-to-real gap (siege_mj/sim2real/gap.py)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from siege_mj.cli.args import (
    add_no_progress,
    add_params,
    add_scenarios,
    add_task_name,
    add_trust_checkpoint,
    add_vehicle,
    comma_numbers,
    episodes,
    seed,
    task_from_args,
)
from siege_mj.sim2real.gap import DEFAULT_FRICTIONS, DEFAULT_LATENCIES_S


def add_parser(subparsers: Any) -> None:
    """The ``gap`` sub-command."""
    p = subparsers.add_parser(
        "gap",
        help="robustness of a policy to wheel friction, latency and the kinematic/MuJoCo gap",
        description=(
            "Evaluate POLICY on the same seeded episodes at several wheel friction levels, several "
            "actuation latencies, and on the kinematic twin; write a robustness table (Markdown and "
            "JSON) and a plot to --out."
        ),
    )
    p.add_argument(
        "policy", metavar="POLICY", help="traditional, a shipped name or a checkpoint path"
    )
    p.add_argument("--frictions", default=",".join(f"{f:g}" for f in DEFAULT_FRICTIONS))
    p.add_argument(
        "--latencies", default=",".join(f"{f:g}" for f in DEFAULT_LATENCIES_S), help="seconds"
    )
    p.add_argument("--episodes", type=episodes, default=50)
    p.add_argument("--seed", type=seed, default=0)
    add_scenarios(p, "start conditions (default: random)", metavar=None)
    add_params(p, "base physics (default: nominal)")
    add_vehicle(p)
    add_task_name(p)
    p.add_argument("--out", metavar="DIR", type=Path, default=Path("reports/gap"))
    add_no_progress(p, help=None)
    add_trust_checkpoint(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Evaluate POLICY under every condition; print the table and write the report."""
    from siege_mj.config import PHYSICS_BOUNDS
    from siege_mj.sim2real.gap import markdown_table, robustness, write_gap_report

    # Checked before the task: a bad flag is named even when the files are fine too.
    frictions = comma_numbers(args.frictions, "frictions", PHYSICS_BOUNDS["wheel_friction"])
    latencies = comma_numbers(args.latencies, "latencies", PHYSICS_BOUNDS["actuation_latency_s"])
    rows = robustness(
        args.policy,
        task_from_args(args),
        frictions,
        latencies,
        args.episodes,
        args.seed,
        progress=not args.no_progress,
        trust=args.trust,
    )
    print(markdown_table(args.policy, rows), end="")
    table, _, image = write_gap_report(args.out, args.policy, rows)
    print(f"wrote {table}, gap.json and {image.name}")
