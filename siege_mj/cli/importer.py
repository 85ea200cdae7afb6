"""``siege-mj import``: real robots' logs converted to the project's log format
(siege_mj/sim2real/importers.py)."""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
from typing import Any

from siege_mj.cli.args import UsageError, check_outputs, comma_list, finite_float, positive_int

_COMMON = (
    "Writes LOG.csv (columns t,vehicle,x,y,yaw,cmd_v,cmd_w): one row per time stamp, the pose "
    "and the command of a shared stamp in one row, pose-only and command-only rows otherwise; "
    "yaw wrapped to [-pi, pi); a tracker dropout leaves rows without a pose (nothing is "
    "interpolated). Then: 'siege-mj calibrate LOG.csv' or 'siege-mj predict LOG.csv'."
)


def add_parser(subparsers: Any) -> None:
    """The ``import`` sub-command, one sub-parser per source format."""
    p = subparsers.add_parser(
        "import",
        help="convert a real robot's log (MRCLAM, Robotarium) to the log format",
        description="Convert a real robot's log to the project's log format. " + _COMMON,
    )
    formats = p.add_subparsers(dest="source_format", metavar="FORMAT", required=True)

    m = formats.add_parser(
        "mrclam",
        help="UTIAS MRCLAM dataset: commanded (v, w) + Vicon poses of one robot",
        description=(
            "One robot of a UTIAS MRCLAM dataset folder (Leung et al., IJRR 2011): "
            "RobotN_Odometry.dat (time, commanded forward and angular velocity) and "
            "RobotN_Groundtruth.dat (time, Vicon x, y, orientation), on one Unix clock. t = 0 is "
            "the earlier stream's first stamp plus --start-s; of a stream's samples with one stamp "
            "the last is kept; the command in effect at the window's start is given at t = 0. "
            + _COMMON
        ),
    )
    m.add_argument("directory", metavar="DIR", type=Path, help="folder of RobotN_*.dat files")
    m.add_argument("--robot", type=positive_int, required=True, help="robot number N (1-based)")
    m.add_argument(
        "--start-s",
        type=functools.partial(finite_float, low=0.0, high=1e5),
        default=0.0,
        help="start of the window, s after the recording's first stamp (default: 0)",
    )
    m.add_argument(
        "--duration-s",
        type=functools.partial(finite_float, low=0.0, high=3600.0, low_open=True),
        help="length of the window, s (default: to the end)",
    )
    m.add_argument("--out", metavar="LOG.csv", type=Path, required=True)
    m.set_defaults(handler=run_mrclam)

    r = formats.add_parser(
        "robotarium",
        help="Robotarium MATLAB recording: pose_data and input_data of GRITSbots",
        description=(
            "Robots of a Robotarium .mat recording (variables pose_data [3 x N x T] x, y, theta "
            "and input_data [2 x N x T] commanded v, w). Step k is at t = k * --step-s (the "
            "Robotarium's fixed step; the file's own 'time' is not used); row k holds the pose "
            "read after command k was set and before it acted. A pose repeated bit for bit is the "
            "tracker not updating: that row has no pose. Robots become pursuer0, pursuer1, ... "
            "in the order given. " + _COMMON
        ),
    )
    r.add_argument("file", metavar="FILE.mat", type=Path)
    r.add_argument(
        "--robot", help="comma-separated robot numbers, 1-based (default: all in the file)"
    )
    r.add_argument(
        "--step-s",
        type=functools.partial(finite_float, low=0.0, high=1.0, low_open=True),
        default=0.033,
        help="the recording's control step, s (default: 0.033, the Robotarium's)",
    )
    r.add_argument("--out", metavar="LOG.csv", type=Path, required=True)
    r.set_defaults(handler=run_robotarium)


def _write(args: argparse.Namespace, log: Any, summary: Any) -> None:
    from siege_mj.sim2real.logio import write_log

    write_log(args.out, log)
    print(f"imported {summary.line()} -> {args.out}")


def run_mrclam(args: argparse.Namespace) -> None:
    """Convert one MRCLAM robot."""
    from siege_mj.sim2real.importers import import_mrclam

    check_outputs({"--out": args.out}, {})
    log, summary = import_mrclam(args.directory, args.robot, args.start_s, args.duration_s)
    _write(args, log, summary)


def run_robotarium(args: argparse.Namespace) -> None:
    """Convert robots of a Robotarium recording."""
    from siege_mj.sim2real.importers import import_robotarium

    check_outputs({"--out": args.out}, {"FILE.mat": args.file})
    robots = None
    if args.robot is not None:
        try:
            robots = [positive_int(k) for k in comma_list(args.robot)]
        except argparse.ArgumentTypeError as err:
            raise UsageError(f"--robot: {err}") from None
        if not robots:
            raise UsageError("--robot: give at least one robot number")
    log, summary = import_robotarium(args.file, robots, args.step_s)
    _write(args, log, summary)
