"""No confident wrong answer (issue 28): the default joint fit on a noise-free nominal log.

``siege-mj excite --params wheel_friction,wheel_torque_limit_nm`` (20 s, seed 0), replayed in
MuJoCo at nominal physics (friction 1, torque limit 0.1 N m) without noise, then fitted with
``calibrate``'s defaults (friction and torque limit jointly, the horizon grown) and, for
comparison, with one 1 s stage (the default before issue 28). Prints both reports and whether
every parameter reported identified is within 3 of its 1 sigma and 2 % of the truth.

    python benchmarks/calibration_nominal.py > results/calibration/nominal_joint.txt
"""

from __future__ import annotations

import time

from siege_mj.config import PhysicsParams
from siege_mj.sim2real.calibrate import calibrate
from siege_mj.sim2real.excite import excitation_log
from siege_mj.sim2real.replay import replay_log

PARAMS = ["wheel_friction", "wheel_torque_limit_nm"]


def main() -> None:
    truth = PhysicsParams()
    log = replay_log(excitation_log(PARAMS, duration_s=20.0, seed=0), "mujoco", truth)
    for label, horizon in (("one 1 s stage", 1.0), ("grown horizon (the default)", None)):
        start = time.perf_counter()
        result = calibrate(log, PARAMS, horizon_s=horizon)
        seconds = time.perf_counter() - start
        print(f"== {label}: {seconds:.0f} s")
        print(result.summary(), end="")
        for fit in result.fits:
            true = getattr(truth, fit.name)
            error = fit.value / true - 1
            if fit.identifiable:
                sigmas = abs(fit.value - true) / fit.std if fit.std else float("inf")
                ok = sigmas <= 3 and abs(error) <= 0.02
                verdict = f"identified, {error:+.2%} off the truth, {sigmas:.1f} sigma: " + (
                    "right" if ok else "CONFIDENTLY WRONG"
                )
            else:
                verdict = f"says it cannot identify it (fit {error:+.2%} off, kept at the initial)"
            print(f"{fit.name}: {verdict}")
        print(flush=True)


if __name__ == "__main__":
    main()
