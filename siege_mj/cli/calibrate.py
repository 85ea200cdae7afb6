"""``siege-mj calibrate``: fit physics parameters to a logged trajectory
(siege_mj/sim2real/calibrate.py)."""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path
from typing import Any

from siege_mj.cli.args import (
    UsageError,
    add_backend,
    add_vehicle,
    check_outputs,
    comma_list,
    finite_float,
    params_from_args,
)
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.sim2real.calibrate import (
    CALIBRATABLE,
    CALIBRATION_BACKENDS,
    GROWN_HORIZONS_S,
    MIN_STAGE_SEGMENTS,
    OBJECTIVES,
    POOR_FIT_RATIO,
    REFERENCES,
)
from siege_mj.sim2real.shooting import HORIZON_BOUNDS_S

POOR_FIT_EXIT = 3
# What --params fits when it is left out, per --backend
DEFAULT_PARAMS = {
    "mujoco": ("wheel_friction", "wheel_torque_limit_nm"),
    "kinematic": vehicle_dynamics().calibratable_in("twin"),
}


def add_parser(subparsers: Any) -> None:
    """The ``calibrate`` sub-command."""
    p = subparsers.add_parser(
        "calibrate",
        help="fit physics parameters to a logged trajectory",
        description=(
            "Fit the named physics parameters so that LOG.csv's logged poses are reproduced from "
            "its commands. The log is cut into segments of --horizon-s, each simulated from its "
            "logged start (multiple shooting), so that the residual is smooth in the parameters; "
            "a grid across the bounds, evaluated as one batch of MuJoCo worlds, then a local "
            "response-surface search find the fit. Prints each fitted value with its 1-sigma (the "
            "larger of the formal one and a bootstrap over segments), flags parameters the log "
            "cannot identify (they keep their initial values), reports the correlations of the "
            "fitted parameters, and compares the fit's position RMSE with the pose noise "
            "estimated from the log itself. Writes FITTED.toml ([physics] for --params of replay, "
            "eval, bench and train; [calibration], the fit's quality) and a plot. "
            "It also reports every model's open-loop prediction from logged poses after the "
            "longest horizon (MuJoCo fitted and initial, the kinematic twin nominal and fitted). "
            f"A fit whose position or heading RMSE exceeds {POOR_FIT_RATIO:g}x the noise's (or, "
            "with --reference twin, that predicts worse than the nominal twin) is a "
            "POOR FIT: the file "
            f"is written and marked so, and the command exits with status {POOR_FIT_EXIT} unless "
            "--accept-poor-fit is given. Logs may have pose-only and command-only rows "
            "(empty cells), irregular times, gaps and several vehicles; a constant delay between "
            "commands and poses is actuation_latency_s. 'siege-mj excite' writes command logs "
            "designed to make parameters identifiable."
        ),
    )
    p.add_argument("log", metavar="LOG.csv", type=Path)
    p.add_argument(
        "--params",
        help=f"comma-separated names from: {', '.join(CALIBRATABLE)} (default: "
        f"{','.join(DEFAULT_PARAMS['mujoco'])}; with --backend kinematic, "
        f"{','.join(DEFAULT_PARAMS['kinematic'])}, the only ones that act in the twin)",
    )
    add_backend(
        p,
        "the model to fit: 'mujoco' (contact physics, every parameter) or 'kinematic' (eq. 1 "
        "with its speed and turn-rate scales and latency); both models' predictions are reported",
        choices=CALIBRATION_BACKENDS,
    )
    p.add_argument(
        "--initial",
        metavar="FILE.toml",
        help="starting physics, table [physics], and the robot's geometry, table [vehicle] "
        "(default: nominal; the [vehicle] table is copied to FITTED.toml)",
    )
    add_vehicle(
        p,
        "the robot, a named one (its geometry, envelope and mass, and nominal physics as the "
        "starting point; with --initial, that file's [physics] on this robot)",
    )
    p.add_argument(
        "--horizon-s",
        type=functools.partial(finite_float, low=HORIZON_BOUNDS_S[0], high=HORIZON_BOUNDS_S[1]),
        default=None,
        help="length of each shooting segment, s (default: grown over "
        f"{', '.join(f'{h:g}' for h in GROWN_HORIZONS_S)} s, as far as the log gives "
        f"{MIN_STAGE_SEGMENTS} segments, each stage starting from the last one's fit; the "
        "reported stage is the one that identifies the most parameters, pinning them best; "
        "the quality is judged on the longest)",
    )
    p.add_argument(
        "--objective",
        choices=[o.replace("_", "-") for o in OBJECTIVES],
        default="aligned",
        help="aligned (default): each segment's start pose and velocity are fitted away, the "
        "parameters explain the shape of the motion; open-loop: each segment starts at a logged "
        "pose and is compared as simulated, the parameters predict the robot as 'siege-mj "
        "predict' scores it (for real robots)",
    )
    p.add_argument(
        "--reference",
        choices=REFERENCES,
        default="noise",
        help=f"what a poor fit is: noise (default): the residual above {POOR_FIT_RATIO:g}x what "
        "the log's pose noise leaves; twin: the fitted MuJoCo model's open-loop prediction after "
        "the longest horizon worse than the nominal kinematic twin's (real logs, whose tracker "
        "noise no model comes down to)",
    )
    p.add_argument(
        "--per-vehicle",
        action="store_true",
        help="fit every vehicle of the log on its own and write FITTED_<vehicle>.toml for each "
        "(default: one fit to all vehicles together)",
    )
    p.add_argument(
        "--accept-poor-fit",
        action="store_true",
        help=f"exit 0 even when the fit does not come down to {POOR_FIT_RATIO:g}x the noise "
        "floor (the file is marked poor_fit either way)",
    )
    p.add_argument("--out", metavar="FITTED.toml", type=Path, required=True)
    p.add_argument(
        "--plot", metavar="FILE.png", type=Path, help="default: FITTED_fit.png beside --out"
    )
    p.set_defaults(handler=run)


def _progress(line: str) -> None:
    """A stage line before the report, flushed at once (errors alone go to stderr)."""
    print(f"calibrate: {line}", flush=True)


def run(args: argparse.Namespace) -> None:
    """Fit the parameters, print the report and write FITTED.toml and the plot."""
    from siege_mj.config import ParamsFile, PhysicsParams
    from siege_mj.sim2real.calibrate import MIN_ROWS_PER_VEHICLE, calibrate, write_fit
    from siege_mj.sim2real.logio import read_log

    inputs = {"LOG.csv": args.log, "--initial": args.initial}
    check_outputs({"--out": args.out, "--plot": args.plot}, inputs)
    names = comma_list(args.params or ",".join(DEFAULT_PARAMS[args.backend]))
    if not names:
        raise UsageError(f"--params: name at least one of {', '.join(CALIBRATABLE)}")
    _progress(f"reading {args.log} ...")
    log = read_log(args.log, min_rows_per_vehicle=MIN_ROWS_PER_VEHICLE)
    rows = sum(len(track.t) for track in log.tracks.values())
    span = max(float(track.t[-1] - track.t[0]) for track in log.tracks.values())
    _progress(f"read {rows} rows of {len(log.vehicles)} vehicle(s), {span:.0f} s")
    start = params_from_args(args, "initial") or ParamsFile(PhysicsParams(), None)
    groups = [(v,) for v in log.vehicles] if args.per_vehicle else [tuple(log.vehicles)]
    poor = []
    for vehicles in groups:
        out, plot = args.out, args.plot
        if args.per_vehicle:
            out = out.with_name(f"{out.stem}_{vehicles[0]}{out.suffix}")
            plot = plot and plot.with_name(f"{plot.stem}_{vehicles[0]}{plot.suffix}")
            check_outputs({"--out (per vehicle)": out, "--plot (per vehicle)": plot}, inputs)
            print(f"== {vehicles[0]}")
        # the fit simulates every segment at each design point: minutes for a long log
        _progress(
            f"fitting {', '.join(names)} to {', '.join(vehicles)} on the {args.backend} backend "
            + (
                f"(segments of {args.horizon_s:g} s"
                if args.horizon_s
                else f"(segments grown over {', '.join(f'{h:g}' for h in GROWN_HORIZONS_S)} s"
            )
            + f", {args.objective}; a long log takes minutes) ..."
        )
        try:
            result = calibrate(
                log,
                names,
                backend=args.backend,
                initial=start.physics,
                vehicle=start.vehicle,
                horizon_s=args.horizon_s,
                vehicles=vehicles,
                objective=args.objective.replace("-", "_"),
                reference=args.reference,
            )
        except ValueError as err:
            raise ValueError(f"{args.log}: {err}") from None
        print(result.summary(), end="")
        plot = write_fit(out, log, result, start.vehicle, plot, str(args.log), args.accept_poor_fit)
        print(f"wrote {out} and {plot}")
        if result.poor_fit:
            if result.reference == "twin":
                poor.append(f"{out} (predicts worse than the nominal kinematic twin)")
            else:
                worst = max(result.fit_to_noise, result.heading_to_noise)
                poor.append(f"{out} ({worst:.1f}x the noise floor)")
    if poor and not args.accept_poor_fit:
        print(
            f"siege-mj calibrate: poor fit: {', '.join(poor)}; the fitted physics do not "
            "reproduce the log (written, marked poor_fit = true; pass --accept-poor-fit to use "
            "it anyway)",
            file=sys.stderr,
        )
        raise SystemExit(POOR_FIT_EXIT)
