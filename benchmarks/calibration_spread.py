"""Do `calibrate`'s numbers and verdicts depend on the machine? Issue 25, item 1.

Each fit runs in a fresh process under one setting of the things that differ between x86 machines
of one kind: MuJoCo's batch threads, OpenBLAS's threads and its CPU kernel (``OPENBLAS_CORETYPE``:
the SkylakeX kernel this machine picks, Haswell's that an AVX2-only or AMD machine picks, the
generic one), numpy's SIMD paths (``NPY_DISABLE_CPU_FEATURES``: AVX-512 and AVX2 off) and numba's
target CPU (``NUMBA_CPU_NAME=generic``). MuJoCo itself has no runtime switch: its wheel is compiled
for AVX without FMA and no runtime dispatch, so it computes the same bits on every AVX machine.

Logs (the tests' own, tests/test_calibrate.py):

- gappy: ``test_gaps_and_irregular_pose_times``, friction 0.3, an excite log with irregular pose
  times and a 2 s gap, through the CSV file (``--gappy-duration`` sets the excite log's length)
- excite: the ``slipping_log`` fixture, friction 0.3, an excite log of 20 s at 10 Hz

Printed per log and setting: the fitted friction, its formal and bootstrap 1 sigma, the
reported 1 sigma against the 2.5 % threshold, the 2-sigma profile's wider side against 5 %, the
verdict, and the fit's RMSE over the noise floor against the poor-fit threshold; then each
number's spread over the settings.

    python benchmarks/calibration_spread.py [--logs gappy,excite] [--settings baseline,haswell]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

SETTINGS: dict[str, dict[str, str]] = {
    "baseline": {},
    "mujoco-1-thread": {"SPREAD_NTHREAD": "1"},
    "openblas-1-thread": {"OPENBLAS_NUM_THREADS": "1"},
    "openblas-haswell": {"OPENBLAS_CORETYPE": "Haswell"},
    "openblas-generic": {"OPENBLAS_CORETYPE": "Prescott"},
    "numpy-no-avx512": {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"},
    "numpy-no-avx2": {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"},
    "numba-generic": {"NUMBA_CPU_NAME": "generic"},
    "all-generic": {
        "SPREAD_NTHREAD": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "OPENBLAS_CORETYPE": "Prescott",
        "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
        "NUMBA_CPU_NAME": "generic",
    },
}
LOGS = ("gappy", "excite")
RATE_HZ = 10
NOISE = (0.005, 0.005, 0.01)


def _log(kind: str, duration_s: float, gappy_seed: int = 0):
    """The tests' logs, built as tests/test_calibrate.py builds them."""
    from siege_mj.config import PhysicsParams
    from siege_mj.sim2real.excite import excitation_log
    from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, read_log, write_log
    from siege_mj.sim2real.replay import replay_log

    truth = PhysicsParams(wheel_friction=0.3)
    if kind == "excite":
        cmd = excitation_log(["wheel_friction"], duration_s=duration_s).track("pursuer0").cmd
        t = np.arange(len(cmd)) / RATE_HZ
        executed = VehicleTrack("pursuer0", t, np.zeros((len(t), 3)), cmd)
        clean = replay_log(TrajectoryLog({"pursuer0": executed}), "mujoco", truth)
        noisy = clean.track("pursuer0").pose
        noisy = noisy + np.random.default_rng(2).normal(size=noisy.shape) * NOISE
        return TrajectoryLog({"pursuer0": VehicleTrack("pursuer0", t, noisy, cmd)})
    fine_hz = 100
    commands = excitation_log(["wheel_friction"], duration_s=duration_s, seed=gappy_seed)
    cmd = np.repeat(commands.track("pursuer0").cmd, fine_hz // RATE_HZ, axis=0)
    t = np.arange(len(cmd)) / fine_hz
    dense = VehicleTrack("pursuer0", t, np.zeros((len(t), 3)), cmd)
    clean = replay_log(TrajectoryLog({"pursuer0": dense}), "mujoco", truth)
    rng = np.random.default_rng(0)
    rows = np.cumsum(rng.integers(7, 14, size=len(t)))
    rows = np.concatenate([[0], rows[rows < len(t)]])
    rows = rows[(t[rows] < 6.0) | (t[rows] > 8.0)]
    has_pose = np.zeros(len(t), bool)
    has_pose[rows] = True
    has_cmd = np.arange(len(t)) % (fine_hz // RATE_HZ) == 0
    keep = has_pose | has_cmd
    pose = clean.track("pursuer0").pose + rng.normal(size=(len(t), 3)) * NOISE
    pose[~has_pose] = np.nan
    logged_cmd = np.where(has_cmd[:, None], cmd, np.nan)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "gappy.csv"
        track = VehicleTrack("pursuer0", t[keep], pose[keep], logged_cmd[keep])
        write_log(path, TrajectoryLog({"pursuer0": track}))
        return read_log(path)


def worker(kind: str, duration_s: float, gappy_seed: int) -> None:
    """One fit in this process's setting; prints one JSON line."""
    from siege_mj.sim2real.calibrate import calibrate

    nthread = int(os.environ["SPREAD_NTHREAD"]) if "SPREAD_NTHREAD" in os.environ else None
    result = calibrate(_log(kind, duration_s, gappy_seed), ["wheel_friction"], nthread=nthread)
    (fit,) = result.fits

    def relative(x: float | None) -> float | None:
        return None if x is None else x / fit.value

    print(
        json.dumps(
            {
                "value": fit.value,
                "formal": relative(fit.formal_std),
                "bootstrap": relative(fit.bootstrap_std),
                "sigma": fit.relative_std,
                "profile": fit.profile_spread,
                "identifiable": fit.identifiable,
                "fit_to_noise": result.fit_to_noise,
                "poor_fit": result.poor_fit,
                "note": fit.note,
            }
        )
    )


def _percent(x: float | None) -> str:
    return "-" if x is None else f"{x:.2%}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", default=",".join(LOGS), help="comma-separated: gappy, excite")
    parser.add_argument("--settings", default=",".join(SETTINGS), help="comma-separated names")
    parser.add_argument(
        "--duration", type=float, default=40.0, metavar="S", help="excite logs' length"
    )
    parser.add_argument("--gappy-seed", type=int, default=0, metavar="N", help="its excite seed")
    parser.add_argument("--worker", metavar="LOG", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker, args.duration, args.gappy_seed)
        return
    from siege_mj.sim2real.calibrate import IDENTIFIABLE_REL_STD, POOR_FIT_RATIO, PROFILE_REL_SPREAD

    print(
        f"thresholds: 1 sigma <= {IDENTIFIABLE_REL_STD:.1%}, profile <= {PROFILE_REL_SPREAD:.0%}, "
        f"poor fit > {POOR_FIT_RATIO:g}x the noise floor"
    )
    for kind in args.logs.split(","):
        label = f"{kind} ({args.duration:g} s)"
        print(f"\nlog {label}, truth wheel_friction 0.3")
        print(
            f"{'setting':18s} {'fitted':>12s} {'formal':>7s} {'boot':>7s} "
            f"{'1 sigma':>7s} {'profile':>7s} {'fit/noise':>9s}  verdict"
        )
        rows = []
        for name in args.settings.split(","):
            env = {**os.environ, **SETTINGS[name]}
            command = [sys.executable, __file__, "--worker", kind]
            command += ["--duration", str(args.duration)]
            command += ["--gappy-seed", str(args.gappy_seed)]
            out = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(row)
            verdict = "identifiable" if row["identifiable"] else "not identifiable"
            print(
                f"{name:18s} {row['value']:12.9g} {_percent(row['formal']):>7s} "
                f"{_percent(row['bootstrap']):>7s} "
                f"{_percent(row['sigma']):>7s} {_percent(row['profile']):>7s} "
                f"{row['fit_to_noise']:9.4f}  {verdict}{', POOR FIT' if row['poor_fit'] else ''}",
                flush=True,
            )
        spread = {
            key: max(r[key] for r in rows) - min(r[key] for r in rows)
            for key in ("value", "sigma", "fit_to_noise")
            if all(r[key] is not None for r in rows)
        }
        verdicts = {(r["identifiable"], r["poor_fit"]) for r in rows}
        print(
            f"spread over {len(rows)} settings: fitted {spread.get('value', float('nan')):.3g}, "
            f"1 sigma {spread.get('sigma', float('nan')):.3g}, fit/noise "
            f"{spread.get('fit_to_noise', float('nan')):.3g}; verdicts "
            f"{'agree' if len(verdicts) == 1 else 'DIFFER'}"
        )


if __name__ == "__main__":
    main()
