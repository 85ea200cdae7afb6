"""Does `calibrate` recover hidden physics? Logs are made by replay with parameters the fitter is
not told, plus pose noise (5 mm, 0.01 rad), then fitted from the nominal parameters.

Cases (each one vehicle, 12 s at 10 Hz):
- slip: sliding friction 0.15; full-speed steps and tight turns make the wheels slip.
- torque: torque limit 0.05 N*m on grippy wheels; hard accelerations saturate the motors.
- gentle: a slow log (nothing slips) fitted for friction: must be reported as not identifiable.

    python benchmarks/calibration_recovery.py
    python benchmarks/calibration_recovery.py --timing   # one calibration, single-world vs batched
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim2real.calibrate import calibrate
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack
from siege_mj.sim2real.replay import replay_log

RATE_HZ = 10
POSITION_NOISE_M = 0.005
YAW_NOISE_RAD = 0.01


def commands(kind: str) -> np.ndarray:
    t = np.arange(0, 12, 1 / RATE_HZ)
    if kind == "gentle":
        return np.c_[np.full_like(t, 0.1), 0.2 * np.sin(0.5 * t)]
    # Bang-bang speed with turns: stop, full speed, full-speed turns, spins.
    v = np.where((t % 3) < 1.5, 0.5, 0.0)
    w = np.select([(t % 4) < 1, (t % 4) < 2, (t % 4) < 3], [1.0, 0.0, -1.0], 0.0)
    return np.c_[v, w]


def make_log(kind: str, truth: PhysicsParams, seed: int) -> TrajectoryLog:
    cmd = commands(kind)
    t = np.arange(len(cmd)) / RATE_HZ
    track = VehicleTrack(name="pursuer0", t=t, pose=np.zeros((len(t), 3)), cmd=cmd)
    clean = replay_log(TrajectoryLog({"pursuer0": track}), "mujoco", truth).track("pursuer0")
    rng = np.random.default_rng(seed)
    noisy = clean.pose + rng.normal(size=clean.pose.shape) * [
        POSITION_NOISE_M,
        POSITION_NOISE_M,
        YAW_NOISE_RAD,
    ]
    noisy[0] = clean.pose[0]
    return TrajectoryLog({"pursuer0": VehicleTrack(name="pursuer0", t=t, pose=noisy, cmd=cmd)})


CASES = [
    ("slip", dataclasses.replace(PhysicsParams(), wheel_friction=0.15), ["wheel_friction"]),
    (
        "torque",
        dataclasses.replace(PhysicsParams(), wheel_torque_limit_nm=0.05),
        ["wheel_torque_limit_nm"],
    ),
    (
        "slip+torque",
        dataclasses.replace(PhysicsParams(), wheel_friction=0.2, wheel_torque_limit_nm=0.06),
        ["wheel_friction", "wheel_torque_limit_nm"],
    ),
    ("gentle", dataclasses.replace(PhysicsParams(), wheel_friction=0.6), ["wheel_friction"]),
]


def main() -> None:
    for name, truth, params in CASES:
        log = make_log("gentle" if name == "gentle" else "aggressive", truth, seed=1)
        start = time.perf_counter()
        result = calibrate(log, params)
        print(f"== {name}: fit {', '.join(params)} ({time.perf_counter() - start:.1f} s)")
        for fit in result.fits:
            true_value = getattr(truth, fit.name)
            error = (fit.value - true_value) / true_value
            verdict = f"error {error:+.1%}" if fit.identifiable else "reported not identifiable"
            print(
                f"   {fit.name}: true {true_value:.4g}, fitted {fit.value:.4g} +- {fit.std or float('nan'):.2g} -> {verdict}"
            )
        ratio = result.position_rmse_before_m / max(result.position_rmse_after_m, 1e-12)
        print(
            f"   position RMSE {result.position_rmse_before_m * 1e3:.1f} -> {result.position_rmse_after_m * 1e3:.1f} mm "
            f"({ratio:.1f}x); heading RMSE {np.degrees(result.heading_rmse_before_rad):.2f} -> "
            f"{np.degrees(result.heading_rmse_after_rad):.2f} deg"
        )


def timing(case: str = "slip+torque") -> None:
    """Wall time of one calibration of ``case``'s log replayed one world at a time and batched
    (all cores), on the same log; the two results must be the same fit."""
    _, truth, params = next(c for c in CASES if c[0] == case)
    log = make_log("aggressive", truth, seed=1)
    results, seconds = {}, {}
    for batched in (False, True):
        start = time.perf_counter()
        results[batched] = calibrate(log, params, batched=batched)
        seconds[batched] = time.perf_counter() - start
    same = results[True].summary() == results[False].summary()
    # The batch's threads only help on idle cores: the load says how many others were using.
    print(
        f"== timing {case}: fit {', '.join(params)}, {results[True].evaluations} rollouts, "
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}"
    )
    print(f"   single-world {seconds[False]:.2f} s, batched {seconds[True]:.2f} s")
    print(f"   ratio single/batched {seconds[False] / seconds[True]:.2f}x; same fit: {same}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timing", action="store_true", help="time single-world vs batched")
    if parser.parse_args().timing:
        timing()
    else:
        main()
