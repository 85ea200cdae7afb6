"""The ``siege-mj`` command line. Heavy modules are imported inside each command, so ``--help`` is fast."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from siege_mj.config import ConfigError, PhysicsParams, load_physics_params

EPILOG = "Run 'siege-mj COMMAND --help' for a command's options. Units are SI throughout."


class UsageError(Exception):
    """Bad input from the user: printed as 'siege-mj: error: ...' with exit status 2."""


def _physics(path: str | None) -> PhysicsParams:
    return load_physics_params(path) if path else PhysicsParams()


def cmd_replay(args: argparse.Namespace) -> None:
    from siege_mj.logio import read_log, write_log
    from siege_mj.replay import replay_log

    commands = read_log(args.commands, min_rows_per_vehicle=1)
    trajectory = replay_log(commands, backend=args.backend, physics=_physics(args.params))
    write_log(args.out, trajectory)
    n_rows = sum(len(track.t) for track in trajectory.tracks.values())
    print(
        f"replayed {len(trajectory.vehicles)} vehicle(s) ({', '.join(trajectory.vehicles)}) "
        f"on the {args.backend} backend: {n_rows} rows -> {args.out}"
    )


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (one sub-parser per command)."""
    parser = argparse.ArgumentParser(
        prog="siege-mj",
        description="MuJoCo benchmark for cooperative capture of an evading two-wheel UGV.",
        epilog=EPILOG,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    replay = sub.add_parser(
        "replay",
        help="drive vehicles open-loop from logged commands",
        description=(
            "Simulate the vehicles named in COMMANDS.csv (columns t,vehicle,x,y,yaw,cmd_v,cmd_w). "
            "Each vehicle starts at the pose of its first row; its (cmd_v, cmd_w) is held until its "
            "next row; later poses are ignored. Commands are clipped to the vehicle's envelope "
            "(v in [0, 0.5] m/s, |w| <= 1 rad/s). Writes the simulated poses at the command times "
            "in the same format."
        ),
    )
    replay.add_argument("commands", metavar="COMMANDS.csv", type=Path)
    replay.add_argument("--backend", choices=("mujoco", "kinematic"), default="mujoco")
    replay.add_argument(
        "--params", metavar="FILE.toml", help="physics parameters, table [physics] (default: nominal)"
    )
    replay.add_argument("--out", metavar="TRAJ.csv", type=Path, required=True)
    replay.set_defaults(handler=cmd_replay)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``siege-mj`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Callable[[argparse.Namespace], None] = args.handler
    try:
        handler(args)
    except (ConfigError, UsageError, ValueError, FileNotFoundError) as err:
        print(f"siege-mj {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"siege-mj {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
