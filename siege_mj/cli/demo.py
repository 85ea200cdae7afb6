"""``siege-mj demo``: the main job as a small report folder (siege_mj/reporting/demo.py)."""

from __future__ import annotations

import argparse
from typing import Any

from siege_mj.cli.args import (
    add_backend,
    add_no_progress,
    episodes_or_none,
    positive_int,
)
from siege_mj.reporting.demo import DEFAULT_EPISODES, DEFAULT_OUT


def add_parser(subparsers: Any) -> None:
    """The ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo",
        help="the main job: shipped policies and traditional on the paper scenario -> report",
        description=(
            "Traditional and every shipped learned policy play the paper's start (Fig. 8) in "
            "MuJoCo. Writes DIR/index.html with a side-by-side video, trajectory snapshots, "
            "distance and angle plots, training curves (when committed) and metrics.json, plus "
            "success rates over N random starts. Prints its wall time."
        ),
    )
    p.add_argument(
        "--out", metavar="DIR", default=DEFAULT_OUT, help=f"report folder (default {DEFAULT_OUT})"
    )
    add_backend(p)
    p.add_argument(
        "--episodes",
        type=episodes_or_none,
        default=DEFAULT_EPISODES,
        metavar="N",
        help=f"random-start episodes per policy for the metrics table (default {DEFAULT_EPISODES}; "
        "0: none)",
    )
    p.add_argument("--max-frames", type=positive_int, metavar="N", help="cap the video at N frames")
    add_no_progress(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Run the demo into --out (OSMesa when EGL has no context)."""
    from siege_mj.reporting.demo import run_demo
    from siege_mj.reporting.video import run_rendering_command

    run_rendering_command(
        "demo",
        lambda: run_demo(
            args.out,
            backend=args.backend,
            episodes=args.episodes,
            max_frames=args.max_frames,
            progress=not args.no_progress,
        ),
    )
