"""``siege-mj perf``: what the task costs over its physics and what batching buys
(siege_mj/reporting/perf.py)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from siege_mj.cli.args import add_no_progress, bounded_int, comma_list

# Each window re-runs the whole figure (minutes at 3): beyond 100 a run takes hours, and more
# windows no longer move the best of them
REPEATS = bounded_int(1, 100, "timed windows per figure, each re-running it")

SECTIONS = ("single", "batched", "threads", "kinematic", "warp", "eval", "memory", "train")


def add_parser(subparsers: Any) -> None:
    """The ``perf`` sub-command."""
    p = subparsers.add_parser(
        "perf",
        help="measure the task's overhead over bare physics and the speed-up of batched worlds",
        description=(
            "Measure, in one run: the single env against its bare physics (the same trajectory "
            "stepped with mj_step); 64 batched worlds against bare Batch.step; thread scaling at "
            "64 worlds; the kinematic twin at 1, 64, 1024 and 4096 worlds; MuJoCo Warp at 1024, 4096 "
            "and 16384 worlds on a GPU, 4 and 64 on the CPU (with the [warp] extra) against 64 C "
            "worlds; 100 Traditional "
            "evaluation episodes batched against one at a time; the resident memory of 1024 "
            "MuJoCo worlds; and SB3 training env-steps/s of every algorithm at n_envs 1 and 8. "
            "Prints ratios, each with the two rates it divides; every figure is the best of "
            "--repeats timed windows. Takes a few minutes; other load on the machine lowers the "
            "ratios that use several cores."
        ),
    )
    p.add_argument(
        "--json", metavar="OUT", type=Path, help="also write the figures as JSON (atomically)"
    )
    p.add_argument(
        "--repeats",
        type=REPEATS,
        default=3,
        metavar="N",
        help="timed windows per figure, the best kept, in [1, 100] (default: 3)",
    )
    p.add_argument(
        "--only",
        type=comma_list,
        metavar="PARTS",
        help=f"comma-separated parts to run, of {', '.join(SECTIONS)} (default: all)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="tiny sizes (8 batched worlds, 2 training envs, short windows): checks that "
        "everything runs",
    )
    p.add_argument(
        "--warp-worlds",
        type=comma_list,
        metavar="N,N,...",
        help="world counts of the MuJoCo Warp part (default: 1024,4096,16384 on a GPU, 4,64 on "
        "Warp's CPU device; --quick: 2); the part runs where the [warp] extra is installed, on a "
        "GPU if Warp sees one",
    )
    add_no_progress(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Run the measurements and print (and optionally write) them."""
    from siege_mj.cli.args import UsageError
    from siege_mj.files import write_json_atomic
    from siege_mj.reporting.perf import format_perf, run_perf

    if args.only is not None and not args.only:
        raise UsageError(f"--only: name at least one part, of {', '.join(SECTIONS)}")
    unknown = sorted(set(args.only or ()) - set(SECTIONS))
    if unknown:
        raise UsageError(f"--only: unknown part {unknown[0]!r} (parts: {', '.join(SECTIONS)})")
    warp_worlds = None
    if args.warp_worlds is not None:
        try:
            warp_worlds = [int(w) for w in args.warp_worlds]
        except ValueError:
            warp_worlds = []
        if not warp_worlds or min(warp_worlds) < 1:
            raise UsageError(f"--warp-worlds: expected positive integers, got {args.warp_worlds}")
    results = run_perf(
        quick=args.quick,
        repeats=args.repeats,
        progress=not args.no_progress,
        sections=args.only,
        warp_worlds=warp_worlds,
    )
    print(format_perf(results))
    if args.json:
        write_json_atomic(args.json, results)
        print(f"wrote {args.json}")
