"""``siege-mj calibrate``: fit physics parameters to a logged trajectory
(siege_mj/sim2real/calibrate.py)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from siege_mj.cli.args import UsageError, add_backend, comma_list
from siege_mj.sim2real.calibrate import CALIBRATABLE


def add_parser(subparsers: Any) -> None:
    """The ``calibrate`` sub-command."""
    p = subparsers.add_parser(
        "calibrate",
        help="fit physics parameters to a logged trajectory",
        description=(
            "Fit the named physics parameters so that replaying LOG.csv's commands reproduces its "
            "poses (box-constrained Gauss-Newton over rollouts, mujoco.minimize). Prints the fitted "
            "values with their formal 1-sigma, flags parameters the log cannot identify, the "
            "position/heading RMSE before and after, and writes FITTED.toml (a [physics] table for "
            "--params of replay, eval, bench and train) and a plot of logged vs simulated paths."
        ),
    )
    p.add_argument("log", metavar="LOG.csv", type=Path)
    p.add_argument(
        "--params",
        default="wheel_friction,wheel_torque_limit_nm",
        help=f"comma-separated names from: {', '.join(CALIBRATABLE)} "
        "(default: wheel_friction,wheel_torque_limit_nm)",
    )
    add_backend(p, choices=("mujoco",))  # the kinematic twin has no physics to fit
    p.add_argument(
        "--initial",
        metavar="FILE.toml",
        help="starting physics, table [physics], and the robot's geometry, table [vehicle] "
        "(default: nominal; the [vehicle] table is copied to FITTED.toml)",
    )
    p.add_argument("--out", metavar="FITTED.toml", type=Path, required=True)
    p.add_argument(
        "--plot", metavar="FILE.png", type=Path, help="default: FITTED_fit.png beside --out"
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Fit the parameters, print the table and write FITTED.toml and the plot."""
    from siege_mj.config import ParamsFile, PhysicsParams, load_params_file
    from siege_mj.sim2real.calibrate import MIN_ROWS_PER_VEHICLE, calibrate, write_fit
    from siege_mj.sim2real.logio import read_log

    names = comma_list(args.params)
    if not names:
        raise UsageError(f"--params: name at least one of {', '.join(CALIBRATABLE)}")
    log = read_log(args.log, min_rows_per_vehicle=MIN_ROWS_PER_VEHICLE)
    start = load_params_file(args.initial) if args.initial else ParamsFile(PhysicsParams(), None)
    result = calibrate(
        log,
        names,
        backend=args.backend,
        initial=start.physics,
        vehicle=start.vehicle,
    )
    print(result.summary(), end="")
    plot = write_fit(args.out, log, result, start.vehicle, args.plot)
    print(f"wrote {args.out} and {plot}")
