"""``siege-mj render``: headless video of one episode (siege_mj/reporting/video.py)."""

from __future__ import annotations

import argparse
from typing import Any

from siege_mj.cli.args import (
    add_scenarios,
    add_task_options,
    add_trust_checkpoint,
    comma_list,
    finite_float,
    positive_int,
    seed,
    suffix_path,
    task_from_args,
)
from siege_mj.reporting.video import DEFAULT_FPS, DEFAULT_SIZE, VIDEO_SUFFIXES

# ffmpeg takes any positive rate; beyond 1000 fps no player shows the frames, and a held frame
# costs hold x fps frames (60 s at 1000 fps is 60 000 frames already).
MAX_FPS = 1000.0
MAX_HOLD_S = 60.0


def add_parser(subparsers: Any) -> None:
    """The ``render`` sub-command."""
    p = subparsers.add_parser(
        "render",
        help="headless video of a policy (or several side by side) on one episode",
        description=(
            "Play episode SEED with POLICY and write an mp4: a top-down view that follows the "
            "group, with trajectory trails, the capture polygon (grey forming, amber encircled, "
            "green captured), the capture band around the target, its endpoint, and an overlay "
            "of time, pursuer-target distances and neighbour angles. Several comma-separated "
            "policies give a side-by-side grid on the identical episode. Rendering is off-screen "
            "(MUJOCO_GL=egl by default; osmesa is the fallback)."
        ),
    )
    p.add_argument(
        "policy",
        metavar="POLICY",
        help="'traditional', a shipped policy name or an SB3 checkpoint path; "
        "several, comma-separated, for a grid",
    )
    add_scenarios(p, "start conditions (default: paper, the Fig. 8 start)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="episode seed (default 0)")
    add_task_options(p, scenarios=False)
    p.add_argument(
        "--out",
        metavar="FILE.mp4",
        type=suffix_path(*VIDEO_SUFFIXES),
        help="output video (default POLICY_seedS.mp4)",
    )
    p.add_argument(
        "--fps",
        type=lambda text: finite_float(text, 0.0, MAX_FPS, low_open=True),
        default=DEFAULT_FPS,
        help=f"frames per second, at most {MAX_FPS:g} (default 10: real time)",
    )
    p.add_argument(
        "--size",
        default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}",
        metavar="WxH",
        help="frame size in pixels, even numbers (default 480x360; per tile for a grid unless "
        "--tile-size)",
    )
    p.add_argument("--tile-size", metavar="WxH", help="tile size of a grid (default: --size)")
    p.add_argument("--max-frames", type=positive_int, metavar="N", help="render at most N frames")
    p.add_argument(
        "--hold",
        type=lambda text: finite_float(text, 0.0, MAX_HOLD_S),
        default=1.5,
        metavar="SECONDS",
        help=f"hold the last frame, at most {MAX_HOLD_S:g} s (default 1.5 s)",
    )
    p.add_argument(
        "--still",
        metavar="FILE.png",
        type=suffix_path(".png"),
        help="also save the last frame as PNG",
    )
    add_trust_checkpoint(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Render POLICY's episode (OSMesa when EGL has no context)."""
    from siege_mj.reporting.video import parse_size, render_video, run_rendering_command

    names = comma_list(args.policy)
    size = parse_size(args.size, "--size")
    tile_size = parse_size(args.tile_size, "--tile-size") if args.tile_size else None
    if args.task is None and args.scenarios is None:
        args.scenarios = "paper"  # a named task brings its own starts
    task = task_from_args(args)
    run_rendering_command(
        "render",
        lambda: render_video(
            names,
            args.seed,
            task,
            args.backend,
            out=args.out,
            size=size,
            tile_size=tile_size,
            max_frames=args.max_frames,
            fps=args.fps,
            hold_s=args.hold,
            still=args.still,
            trust=args.trust,
        ),
    )
