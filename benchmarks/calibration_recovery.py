"""Does `calibrate` find hidden physics? The recovery sweep of issue 14.

Logs are made by replaying a command log in MuJoCo with parameters the fitter is not told, plus
Gaussian pose noise of 5 mm / 0.01 rad, then fitted from the nominal parameters. Command logs:

- aggressive: 24 random segments of 0.5-1 s, speed 0 or 0.5 m/s, yaw rate -1, 0 or +1 rad/s (16 s)
- excite:     ``siege-mj excite --params <the fitted ones>`` (20 s)
- gentle:     0.1 m/s with a slow 0.2 rad/s weave (16 s): nothing slips or saturates

Cases: wheel friction at 6 values in 0.1-1.0, torque limit at 3 in 0.02-0.1 N*m, latency at 3 in
0-0.1 s, each fitted alone on each log; friction + torque jointly at 2 pairs; and a poor-fit case
(the logged robot drives at 80 % of its logged commands: no friction explains it).

Every fit grows its horizon (calibrate's default: 1, 2, 4, 6 s as far as the log gives three
segments), reports the stage that identifies the most parameters (of those, the smallest 1
sigma) and is judged on the longest stage's segments; each row gives both. A second poor-fit case hides a model
error: a robot 4x heavier with a quarter of the servo gain, fitted for friction alone.

Checks printed at the end: every parameter reported identifiable within 5 %, its fit's position
RMSE within 1.5x the noise floor, gentle-log parameters that the log does not excite reported not
identifiable, joint fits within 10 %, the poor fits flagged, and the time of each fit.

    python benchmarks/calibration_recovery.py [--quick] [--json OUT.json] [--jobs 3] [--only TEXT]
    python benchmarks/calibration_recovery.py --draws 5   # one log under 5 noise draws
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import time

import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim2real.calibrate import MIN_POSITION_NOISE_M, CalibrationResult, calibrate
from siege_mj.sim2real.excite import excitation_log
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack
from siege_mj.sim2real.replay import replay_log

RATE_HZ = 10
POSITION_NOISE_M = 0.005
YAW_NOISE_RAD = 0.01
FRICTIONS = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
TORQUES_NM = (0.02, 0.05, 0.1)
LATENCIES_S = (0.0, 0.05, 0.1)
JOINT = ((0.3, 0.05), (0.6, 0.03))
# Issue 28's hidden model error: a robot 4x the nominal mass with a quarter of the servo gain,
# fitted for friction alone; at 1 s it passed (1.18x the floor), at 6 s it showed.
HEAVY = {"wheel_friction": 0.5, "vehicle_mass_kg": 2.0, "actuator_kv": 0.025}
LOGS = ("aggressive", "excite", "gentle")


def command_log(kind: str, params: list[str], seed: int) -> TrajectoryLog:
    """The commands of one log kind, one vehicle from the origin."""
    if kind == "excite":
        return excitation_log(params, duration_s=20.0, rate_hz=RATE_HZ, seed=seed)
    rng = np.random.default_rng(seed)
    if kind == "gentle":
        t = np.arange(0, 16, 1 / RATE_HZ)
        cmd = np.c_[np.full_like(t, 0.1), 0.2 * np.sin(0.5 * t)]
    else:
        rows: list[tuple[float, float]] = []
        for _ in range(24):
            hold = round(rng.uniform(0.5, 1.0) * RATE_HZ)
            rows += [(float(rng.choice([0.0, 0.5])), float(rng.choice([-1.0, 0.0, 1.0])))] * hold
        cmd = np.array(rows)
    t = np.arange(len(cmd)) / RATE_HZ
    track = VehicleTrack("pursuer0", t, np.zeros((len(t), 3)), cmd)
    return TrajectoryLog({"pursuer0": track})


def logged(
    commands: TrajectoryLog, truth: PhysicsParams, seed: int, command_gain: float = 1.0
) -> TrajectoryLog:
    """``commands`` replayed under ``truth``, poses with Gaussian noise (the start pose too).

    With ``command_gain`` the robot executes that multiple of the logged commands: an effect
    outside the model (a miscalibrated speed controller)."""
    track = commands.track("pursuer0")
    executed = VehicleTrack("pursuer0", track.t, track.pose, track.cmd * command_gain)
    clean = replay_log(TrajectoryLog({"pursuer0": executed}), "mujoco", truth).track("pursuer0")
    rng = np.random.default_rng(seed)
    noise = rng.normal(size=clean.pose.shape) * [POSITION_NOISE_M, POSITION_NOISE_M, YAW_NOISE_RAD]
    track = VehicleTrack("pursuer0", clean.t, clean.pose + noise, track.cmd)
    return TrajectoryLog({"pursuer0": track})


def cases(quick: bool) -> list[tuple[str, dict[str, float], list[str]]]:
    """(case name, hidden truth, fitted parameters)."""
    out = [(f"friction {f:g}", {"wheel_friction": f}, ["wheel_friction"]) for f in FRICTIONS]
    out += [
        (f"torque {t:g}", {"wheel_torque_limit_nm": t}, ["wheel_torque_limit_nm"])
        for t in TORQUES_NM
    ]
    out += [
        (f"latency {x:g}", {"actuation_latency_s": x}, ["actuation_latency_s"]) for x in LATENCIES_S
    ]
    out += [
        (
            f"friction {f:g} + torque {t:g}",
            {"wheel_friction": f, "wheel_torque_limit_nm": t},
            ["wheel_friction", "wheel_torque_limit_nm"],
        )
        for f, t in JOINT
    ]
    return [out[2], out[7], out[10]] if quick else out


def run_case(
    name: str,
    kind: str,
    truth_values: dict[str, float],
    params: list[str],
    seed: int,
    command_gain: float = 1.0,
) -> dict:
    truth = dataclasses.replace(PhysicsParams(), **truth_values)
    log = logged(command_log(kind, params, seed), truth, seed + 100, command_gain)
    start = time.perf_counter()
    result: CalibrationResult = calibrate(log, params)
    seconds = time.perf_counter() - start
    # The floor as the fitter computes it, with the true noise in place of its estimate.
    estimate = max(result.noise.position_std_m, MIN_POSITION_NOISE_M)
    true_floor = result.noise_rmse_m * POSITION_NOISE_M / estimate
    fits = []
    for fit in result.fits:
        true_value = truth_values.get(fit.name, getattr(PhysicsParams(), fit.name))
        error = (fit.value - true_value) / true_value if true_value else fit.value - true_value
        fits.append(
            {
                "name": fit.name,
                "truth": true_value,
                "fitted": fit.value,
                "std": fit.std,
                "identifiable": fit.identifiable,
                "error": error,
                "note": fit.note,
            }
        )
    return {
        "case": name,
        "log": kind,
        "fits": fits,
        "seconds": seconds,
        "noise_estimate_m": result.noise.position_std_m,
        "fit_to_noise": result.fit_to_noise,
        "fit_to_true_noise": result.position_rmse_after_m / true_floor,
        "heading_to_noise": result.heading_to_noise,
        "poor_fit": result.poor_fit,
        "rmse_mm": result.position_rmse_after_m * 1e3,
        "horizon_s": result.horizon_s,
        "judged_horizon_s": result.judged_horizon_s,
    }


def _run_job(job: tuple) -> dict:
    return run_case(*job)


def describe(row: dict) -> str:
    parts = []
    for f in row["fits"]:
        if f["name"] == "actuation_latency_s":
            err = f"{(f['fitted'] - f['truth']) * 1e3:+.0f} ms"
        else:
            err = f"{f['error']:+.1%}"
        verdict = err if f["identifiable"] else f"not identifiable ({err})"
        parts.append(f"{f['name']} {f['truth']:g} -> {f['fitted']:.4g}: {verdict}")
    flag = " POOR FIT" if row["poor_fit"] else ""
    return (
        f"{row['case']:28s} {row['log']:10s} {'; '.join(parts)} | at {row['horizon_s']:g} s, fit "
        f"{row['fit_to_noise']:.2f}x floor on {row['judged_horizon_s']:g} s (est. "
        f"{row['noise_estimate_m'] * 1e3:.1f} mm), {row['seconds']:.1f} s{flag}"
    )


def noise_draws(draws: int) -> None:
    """The same command log and truth under ``draws`` pose-noise draws: how far the fits spread
    against the 1 sigma each one reports."""
    truth = dataclasses.replace(PhysicsParams(), wheel_friction=0.3)
    commands = command_log("aggressive", ["wheel_friction"], 2)
    for draw in range(draws):
        (fit,) = calibrate(logged(commands, truth, 200 + draw), ["wheel_friction"]).fits
        std = f"{fit.std / fit.value:.1%}" if fit.std is not None else "-"
        print(
            f"draw {draw}: {fit.value:.4f} ({fit.value / 0.3 - 1:+.1%}), 1 sigma {std}, "
            f"identifiable {fit.identifiable}: {fit.note}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 cases on the excite log only")
    parser.add_argument("--json", metavar="OUT", help="also write every row as JSON")
    parser.add_argument(
        "--draws",
        type=int,
        metavar="N",
        help="instead: friction 0.3 on one aggressive command log (seed 2) under N noise draws, "
        "to compare the spread of the fits with their reported 1 sigma",
    )
    parser.add_argument("--jobs", type=int, default=1, help="fits run in parallel processes")
    parser.add_argument(
        "--only", metavar="TEXT", help="only the cases whose name contains TEXT ('latency')"
    )
    args = parser.parse_args()
    if args.draws:
        noise_draws(args.draws)
        return
    rows = []
    logs = ("excite",) if args.quick else LOGS
    jobs = [
        (name, kind, truth, params, seed)
        for seed, (name, truth, params) in enumerate(cases(args.quick))
        for kind in logs
    ]
    jobs.append(("poor: motors at 80 %", "aggressive", {"wheel_friction": 0.5},
                 ["wheel_friction"], 99, 0.8))  # fmt: skip
    jobs.append(("poor: 4x heavy, soft servo", "aggressive", HEAVY, ["wheel_friction"], 98))
    if args.only:
        jobs = [job for job in jobs if args.only in job[0]]
    # Each fit is a pure function of its case: --jobs runs them in parallel processes (the
    # calibration's numbers do not depend on its threads), printed in order.
    with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
        for row in pool.imap(_run_job, jobs):
            rows.append(row)
            print(describe(row), flush=True)
    poor_rows = [r for r in rows if r["case"].startswith("poor")]
    rows = [r for r in rows if not r["case"].startswith("poor")]

    identified = [(r, f) for r in rows for f in r["fits"] if f["identifiable"]]
    joint = [(r, f) for r in rows for f in r["fits"] if "+" in r["case"] and f["identifiable"]]
    single = [r for r in rows if "+" not in r["case"]]

    def within(f: dict, limit: float) -> bool:
        if f["name"] == "actuation_latency_s":
            return abs(f["fitted"] - f["truth"]) <= max(limit * f["truth"], 1e-9)
        return abs(f["error"]) <= limit

    print()
    print(
        f"identified within 5 %: {sum(within(f, 0.05) for _, f in identified)}/{len(identified)}"
        f" (within 2 %: {sum(within(f, 0.02) for _, f in identified)}); reported not "
        f"identifiable: {sum(not f['identifiable'] for r in rows for f in r['fits'])}"
    )
    print(f"joint fits within 10 %: {sum(within(f, 0.10) for _, f in joint)}/{len(joint)}")
    fitted_rows = [r for r in rows if all(f["identifiable"] for f in r["fits"])]
    print(
        "fit RMSE / noise floor where every parameter was identified: max "
        f"{max((r['fit_to_noise'] for r in fitted_rows), default=float('nan')):.2f}x the "
        "estimated floor, max "
        f"{max((r['fit_to_true_noise'] for r in fitted_rows), default=float('nan')):.2f}x the "
        "true one"
    )
    wrong = [(r, f) for r, f in identified if not within(f, 0.05)]
    for r, f in wrong:
        print(f"  NOT within 5 %: {r['case']} on {r['log']}: {f['name']} {f['error']:+.1%}")
    for case in poor_rows:
        print(
            f"poor-fit case {case['case']!r}: flagged {case['poor_fit']} "
            f"({case['fit_to_noise']:.2f}x the floor in position, {case['heading_to_noise']:.2f}x "
            f"in heading, judged on {case['judged_horizon_s']:g} s segments), reported "
            f"identifiable: {[f['name'] for f in case['fits'] if f['identifiable']]}"
        )
    times = [r["seconds"] for r in single] or [float("nan")]
    print(
        f"single-parameter fit time: median {np.median(times):.1f} s, max {max(times):.1f} s; "
        f"joint max {max((r['seconds'] for r in rows if '+' in r['case']), default=0):.1f} s"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "poor": poor_rows}, f, indent=1)


if __name__ == "__main__":
    main()
