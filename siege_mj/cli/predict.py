"""``siege-mj predict``: how well each model predicts a logged robot (siege_mj/sim2real/predict.py)."""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
from typing import Any

from siege_mj.cli.args import (
    add_params,
    add_vehicle,
    check_outputs,
    comma_numbers,
    finite_float,
    params_from_args,
)
from siege_mj.sim2real.predict import DEFAULT_HORIZONS_S, DEFAULT_STRIDE_S, MODELS


def add_parser(subparsers: Any) -> None:
    """The ``predict`` sub-command."""
    p = subparsers.add_parser(
        "predict",
        help="open-loop prediction error of each model against a logged robot",
        description=(
            "From anchors every --stride-s along each vehicle of LOG.csv, start every model at the "
            "logged pose (no alignment) and drive it with the logged commands; report the "
            "position and heading RMSE against the logged pose after each horizon, for "
            f"{', '.join(MODELS)}. The nominal models use --vehicle's physics (default: the "
            "project's nominal, with --params' mass and [vehicle]); the fitted ones --params' "
            "[physics] (without --params they equal the nominal ones). The fitted kinematic twin takes "
            "the latency and the speed and turn-rate scales (of --twin-params, a fit of the twin "
            "itself, when given); MuJoCo starts with the speed and turn "
            "rate the logged poses show at "
            "the anchor. A horizon is scored at the first logged pose at or after it (within 0.1 "
            "s): anchors whose log ends or drops out there are left out of it."
        ),
    )
    p.add_argument("log", metavar="LOG.csv", type=Path)
    add_params(p, "fitted physics, table [physics] (and [vehicle]): e.g. calibrate's FITTED.toml")
    p.add_argument(
        "--twin-params",
        metavar="FILE.toml",
        type=Path,
        help="the fitted kinematic twin's physics, table [physics]: a fit of the twin itself "
        "(calibrate --backend kinematic); default: --params'",
    )
    add_vehicle(p)
    p.add_argument(
        "--horizons",
        default=",".join(f"{h:g}" for h in DEFAULT_HORIZONS_S),
        help="comma-separated horizons, s (default: %(default)s)",
    )
    p.add_argument(
        "--stride-s",
        type=functools.partial(finite_float, low=0.01, high=600.0),
        default=DEFAULT_STRIDE_S,
        help=f"spacing of the anchors, s (default: {DEFAULT_STRIDE_S:g}); segments may overlap",
    )
    p.add_argument("--json", metavar="OUT.json", type=Path, help="write the result as JSON")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Run every model on LOG.csv's anchors; print the table and write the JSON."""
    from siege_mj.config import ParamsFile, PhysicsParams, load_params_file
    from siege_mj.files import write_json_atomic
    from siege_mj.resources import vehicle_path
    from siege_mj.sim2real.logio import read_log
    from siege_mj.sim2real.predict import prediction_benchmark

    inputs = {"LOG.csv": args.log, "--params": args.params, "--twin-params": args.twin_params}
    check_outputs({"--json": args.json}, inputs)
    horizons = comma_numbers(args.horizons, "horizons")
    if any(not 0 < h <= 60 for h in horizons):
        raise ValueError(f"--horizons: expected numbers in (0, 60] s, got {args.horizons!r}")
    log = read_log(args.log)
    fitted = params_from_args(args) or ParamsFile(PhysicsParams(), None)
    twin = load_params_file(args.twin_params) if args.twin_params else None
    if args.vehicle:
        nominal = load_params_file(vehicle_path(args.vehicle))
    else:  # the project's nominal physics on the file's robot, with its mass
        nominal = ParamsFile(
            PhysicsParams(vehicle_mass_kg=fitted.physics.vehicle_mass_kg), fitted.vehicle
        )
    try:
        result = prediction_benchmark(log, nominal, fitted, horizons, args.stride_s, twin=twin)
    except ValueError as err:
        raise ValueError(f"{args.log}: {err}") from None
    print(
        f"predict: {args.log}, {', '.join(result.vehicles)}, anchors every {args.stride_s:g} s; "
        "position RMSE and heading RMSE after each horizon"
        + ("" if args.params else " (no --params: the fitted models are the nominal ones)")
    )
    print(result.table(), end="")
    if args.json:
        payload = {"log": str(args.log), "params": args.params, "vehicle": args.vehicle}
        if args.twin_params:
            payload["twin_params"] = str(args.twin_params)
        write_json_atomic(args.json, {**payload, **result.to_json()})
        print(f"wrote {args.json}")
