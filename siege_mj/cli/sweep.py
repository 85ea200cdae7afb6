"""``siege-mj sweep``: algorithms x seeds x task variants x hyperparameters on Ray Tune
(siege_mj/sweep/)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from siege_mj.cli.args import UsageError


def add_parser(subparsers: Any) -> None:
    """The ``sweep`` sub-command."""
    p = subparsers.add_parser(
        "sweep",
        help="train and evaluate a grid of algorithms x seeds x variants on Ray Tune",
        description=(
            "Run the trials of SWEEP.toml (baselines/sweeps/ holds examples; the format is in "
            "siege_mj/sweep/spec.py): each trains one [[row]] at one seed and grid point, then "
            "evaluates its best model on the [eval] episode sets. Trials run in parallel on an "
            "embedded local Ray (no server to start), or on a running cluster with --address; each "
            "gets cpus_per_trial CPUs, which also set its torch and MuJoCo threads. A crashed trial "
            "is retried max_failures times. Kill the sweep at any point and --resume finishes it: "
            "finished trials are not run again, interrupted ones continue from their last training "
            "checkpoint. Aggregate the seeds with 'siege-mj bench --runs OUT'. Needs the [sweep] "
            "extra (ray[tune], optuna, rliable)."
        ),
    )
    p.add_argument("sweep_file", metavar="SWEEP.toml", help="the sweep file")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="output folder (default ~/siege-runs/sweeps/NAME): runs/, tune/, sweep_results.json",
    )
    p.add_argument(
        "--address",
        metavar="ADDR",
        help="a running Ray cluster (host:port of `ray start --head`, or 'auto'); default: a "
        "local Ray started for this sweep. On several machines --out must be shared storage",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="finish the sweep in --out: finished trials are kept, the others (re)started",
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Check the sweep file, then run it."""
    from siege_mj.sweep.spec import load_sweep

    spec = load_sweep(args.sweep_file)  # before importing Ray: a typo fails at once
    try:
        from siege_mj.sweep.tune import SweepError, run_sweep
    except ImportError as err:
        raise UsageError(
            f"siege-mj sweep needs Ray Tune ({err}): pip install 'siege-mj[sweep]'"
        ) from None
    out = Path(args.out) if args.out else Path.home() / "siege-runs" / "sweeps" / spec.name
    try:
        run_sweep(args.sweep_file, out, address=args.address, resume=args.resume)
    except SweepError as err:
        raise UsageError(str(err)) from None
