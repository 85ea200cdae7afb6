"""``siege-mj replay``: open-loop replay of logged commands (siege_mj/sim2real/replay.py)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from siege_mj.cli.args import (
    PARAMS_HELP,
    add_backend,
    add_params,
    add_vehicle,
    check_outputs,
    params_from_args,
)


def add_parser(subparsers: Any) -> None:
    """The ``replay`` sub-command."""
    p = subparsers.add_parser(
        "replay",
        help="drive vehicles open-loop from logged commands",
        description=(
            "Simulate the vehicles named in COMMANDS.csv (columns t,vehicle,x,y,yaw,cmd_v,cmd_w). "
            "Each vehicle starts at the pose of its first row (which must have one); a command "
            "(cmd_v, cmd_w) is held until the vehicle's next command, rows with empty command "
            "cells keep it, and a vehicle stands still until its first; later poses are ignored. "
            "Commands are clipped to the vehicle's envelope (the paper's UGV: v in [0, 0.5] m/s, "
            "|w| <= 1 rad/s; --vehicle or a [vehicle] table give another robot's). "
            "Writes the simulated poses at every row's time in the same format."
        ),
    )
    p.add_argument("commands", metavar="COMMANDS.csv", type=Path)
    add_backend(p)
    add_params(p, f"{PARAMS_HELP} (default: nominal)")
    add_vehicle(p)
    p.add_argument("--out", metavar="TRAJ.csv", type=Path, required=True)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Replay COMMANDS.csv and write the simulated trajectory."""
    from siege_mj.sim2real.logio import read_log, write_log
    from siege_mj.sim2real.replay import StartOverlapError, replay_log

    check_outputs({"--out": args.out}, {"COMMANDS.csv": args.commands, "--params": args.params})
    commands = read_log(args.commands, min_rows_per_vehicle=1)
    params = params_from_args(args)  # [physics] and [vehicle]
    try:
        trajectory = replay_log(
            commands,
            backend=args.backend,
            physics=params.physics if params else None,
            vehicle=params.vehicle if params else None,
        )
    except StartOverlapError as err:
        raise StartOverlapError(f"{args.commands}: {err}") from None
    write_log(args.out, trajectory)
    n_rows = sum(len(track.t) for track in trajectory.tracks.values())
    print(
        f"replayed {len(trajectory.vehicles)} vehicle(s) ({', '.join(trajectory.vehicles)}) "
        f"on the {args.backend} backend: {n_rows} rows -> {args.out}"
    )
