"""``siege-mj excite``: a command log that makes physics parameters identifiable
(siege_mj/sim2real/excite.py)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from siege_mj.cli.args import UsageError, check_outputs, comma_list
from siege_mj.sim2real.calibrate import CALIBRATABLE

# The settings of plan_excitation and the flags that set them, for the one-line errors.
FLAGS = {"duration_s": "--duration-s", "rate_hz": "--rate-hz", "space_m": "--space-m"}


def add_parser(subparsers: Any) -> None:
    """The ``excite`` sub-command."""
    p = subparsers.add_parser(
        "excite",
        help="write a command log that makes physics parameters identifiable for calibrate",
        description=(
            "Write CMDS.csv (columns t,vehicle,x,y,yaw,cmd_v,cmd_w): commands for one vehicle, "
            "pursuer0, starting at (0, 0, 0), a row every 1/--rate-hz s, each command held until "
            "the next row (every row repeats the start pose: replay reads only the first). The commands are a seeded mix of short blocks (0.5-1.5 s) chosen for the "
            "named parameters: rests of at least 0.5 s followed by full-speed steps (latency, "
            "torque limit, mass), small steps to 20 % of full speed (servo gain), launches and "
            "hard stops (torque limit, mass), steady full-rate turns (mass), yaw reversals at full "
            "speed and spins in place (friction), half-speed cruises (rolling friction); each "
            "repeated in rounds across the log. Commands stay inside the vehicle's envelope, and "
            "the robot within --space-m of its start: before a block that would leave that disc it "
            "spins toward the start (and drives back if needed), planned with the kinematic "
            "model (eq. 1) from where the MuJoCo model puts it. Prints the blocks, the farthest "
            "distance from the start in a MuJoCo replay with --initial's physics, and the next "
            "step: drive CMDS.csv on the robot, log its poses at the command times in the same "
            "format (LOGGED.csv), then run 'siege-mj calibrate LOGGED.csv --params ...'."
        ),
    )
    p.add_argument(
        "--params",
        required=True,
        help=f"comma-separated names from: {', '.join(CALIBRATABLE)}",
    )
    p.add_argument(
        "--out", metavar="CMDS.csv", type=Path, required=True, help="the command log to write"
    )
    p.add_argument(
        "--duration-s",
        default="20",
        metavar="S",
        help="length of the log, at most 600 s; too short for one block of each kind the "
        "parameters need is an error that says the minimum (default: 20)",
    )
    p.add_argument(
        "--rate-hz",
        default="10",
        metavar="HZ",
        help="command rate, at most 200 Hz; log the robot's poses at the same times (default: 10)",
    )
    p.add_argument(
        "--seed", default="0", metavar="N", help="seed of the block mix, >= 0 (default: 0)"
    )
    p.add_argument(
        "--space-m",
        default="1.5",
        metavar="M",
        help="radius of the free floor around the robot's start, in m (default: 1.5)",
    )
    p.add_argument(
        "--initial",
        metavar="FILE.toml",
        help="the robot: physics, table [physics], for the planning model and the replay check, "
        "and geometry and command envelope, table [vehicle] (default: nominal; pass the same "
        "file to calibrate --initial)",
    )
    p.set_defaults(handler=run)


def _number(text: str, flag: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"{flag}: expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise UsageError(f"{flag}: expected a finite number, got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"--seed: expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise UsageError(f"--seed: expected a whole number >= 0, got {text!r}")
    return value


def run(args: argparse.Namespace) -> None:
    """Plan the excitation log, write CMDS.csv and print its summary."""
    from siege_mj.config import ParamsFile, PhysicsParams, VehicleSpec, load_params_file
    from siege_mj.sim2real.excite import (
        VEHICLE,
        ExcitationSettingError,
        check_params,
        farthest_distance_m,
        plan_excitation,
    )
    from siege_mj.sim2real.logio import write_log

    check_outputs({"--out": args.out}, {"--initial": args.initial})
    try:
        names = check_params(comma_list(args.params))
    except ValueError as err:
        raise UsageError(f"--params: {err}") from None
    settings = {name: _number(getattr(args, name), flag) for name, flag in FLAGS.items()}
    seed = _seed(args.seed)
    start = load_params_file(args.initial) if args.initial else ParamsFile(PhysicsParams(), None)
    vehicle = start.vehicle or VehicleSpec()
    try:
        plan = plan_excitation(names, seed=seed, vehicle=vehicle, physics=start.physics, **settings)
    except ExcitationSettingError as err:
        raise UsageError(f"{FLAGS[err.setting]}: {err.problem}") from None
    write_log(args.out, plan.log)

    track = plan.log.track(VEHICLE)
    farthest = farthest_distance_m(plan.log, start.physics, start.vehicle)
    physics = f"the physics of {args.initial}" if args.initial else "nominal physics"
    blocks = ", ".join(f"{kind} x{n}" for kind, n in plan.counts().items())
    print(
        f"wrote {args.out}: {VEHICLE} from (0, 0, 0), {track.t[-1]:g} s at {plan.rate_hz:g} Hz, "
        f"{len(track)} rows, seed {seed}"
    )
    print(f"blocks: {blocks}")
    print(
        f"farthest from the start in the MuJoCo replay ({physics}): {farthest:.2f} m "
        f"(--space-m {settings['space_m']:g})"
    )
    if farthest > settings["space_m"]:
        print(
            "warning: the replay leaves the space; a real robot drifts from any plan too: "
            "keep clear floor beyond it, or use a larger --space-m or a shorter --duration-s"
        )
    initial = f" --initial {args.initial}" if args.initial else ""
    print(
        f"next: drive {args.out} on the robot, log its poses at the command times in the same "
        f"format, then:\n  siege-mj calibrate LOGGED.csv --params {','.join(names)}{initial} "
        "--out FITTED.toml"
    )
