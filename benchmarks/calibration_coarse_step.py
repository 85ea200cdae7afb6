"""The friction fit of one of tests/test_calibrate.py's logs at the default 5 ms physics step and
at 10 ms (truth and fit at the same step): at 10 ms it is 13 % off yet reported identified, why a
fit at a coarser step than the validated one prints a warning (docs/decisions.md):

    python benchmarks/calibration_coarse_step.py > results/calibration/coarse_step.txt
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import test_calibrate as tc

from siege_mj.config import PhysicsParams
from siege_mj.sim2real.calibrate import calibrate

TRUTH = 0.45  # pursuer1 of test_several_vehicles_jointly_and_per_vehicle


def main() -> None:
    print("step / s  truth  fitted  1 sigma  identified  fit / noise floor")
    for step in (0.005, 0.01):
        base = dataclasses.replace(PhysicsParams(), timestep_s=step)
        truth = dataclasses.replace(base, wheel_friction=TRUTH)
        log = tc.logged(tc.excite_commands(2), truth, seed=6, name="pursuer1", start=(4, 0, 0))
        result = calibrate(log, ["wheel_friction"], initial=base)
        (fit,) = result.fits
        sigma = f"{fit.std / fit.value:.1%}" if fit.std is not None else "-"
        print(
            f"{step:8g}  {TRUTH:5g}  {fit.value:6.4f}  {sigma:>7s}  {fit.identifiable!s:>10s}"
            f"  {result.fit_to_noise:17.2f}"
        )


if __name__ == "__main__":
    main()
