"""The calibration tests' six fits: a digest of each result, its rollouts and its time.

Shows that a change to the search leaves the fits as they were (the same digests) and what it
costs (docs/decisions.md, "Calibration search: a start held at a bound"):

    python benchmarks/calibration_fits.py > results/calibration/fits.txt
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import test_calibrate as tc

from siege_mj.config import PhysicsParams
from siege_mj.sim2real.calibrate import calibrate

TORQUE = dataclasses.replace(PhysicsParams(), wheel_torque_limit_nm=0.05)
LATENCY = dataclasses.replace(PhysicsParams(), actuation_latency_s=0.06)
CASES = {
    "slipping": (lambda: tc.logged(tc.excite_commands(), tc.with_friction(0.3), seed=2),
                 ["wheel_friction"]),
    "issue": (lambda: tc.logged(tc.aggressive(1), tc.with_friction(0.37), seed=3),
              ["wheel_friction"]),
    "joint": (lambda: tc.logged(tc.aggressive(1), tc.with_friction(0.3, wheel_torque_limit_nm=0.05)),
              ["wheel_friction", "wheel_torque_limit_nm"]),
    "latency": (lambda: tc.logged(tc.aggressive(5), LATENCY, seed=1), ["actuation_latency_s"]),
    "gentle": (lambda: tc.logged(tc.gentle(12.0), tc.with_friction(0.6)), ["wheel_friction"]),
    "torque": (lambda: tc.logged(tc.aggressive(4), TORQUE), ["wheel_torque_limit_nm"]),
}  # fmt: skip


def main() -> None:
    print("log       sha256 of the fits    rollouts  seconds")
    for name, (make, params) in CASES.items():
        start = time.perf_counter()
        result = calibrate(make(), params)
        fitted = (result.fits, result.physics, result.position_rmse_after_m)
        digest = hashlib.sha256(repr((*fitted, result.correlation.tobytes())).encode())
        seconds = time.perf_counter() - start
        print(f"{name:<9} {digest.hexdigest()[:16]}  {result.evaluations:>9}  {seconds:7.1f}")


if __name__ == "__main__":
    main()
