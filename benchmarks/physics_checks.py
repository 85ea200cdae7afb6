"""The issue-2 physics acceptance numbers at nominal parameters (tests/test_physics.py asserts them).

python benchmarks/physics_checks.py
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim.backends import MujocoBackend
from siege_mj.sim.scene import vehicle_names
from siege_mj.sim2real.replay import drive_from_rest, fit_circle_radius


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--impratio", type=float, help="override PhysicsParams.impratio")
    args = parser.parse_args()
    nominal = PhysicsParams() if args.impratio is None else PhysicsParams(impratio=args.impratio)
    print(f"impratio {nominal.impratio:g}")
    straight = drive_from_rest((0.3, 0.0), 5.0, nominal)
    speed = straight.velocities[-10:, 0].mean()
    print(
        f"v=0.3 w=0, 5 s: steady speed {speed:.4f} m/s ({(speed - 0.3) / 0.3:+.2%}), lateral drift "
        f"{abs(straight.poses[-1, 1]):.2e} m, yaw drift {abs(np.degrees(straight.poses[-1, 2])):.2e} deg"
    )
    spin = drive_from_rest((0.0, 1.0), 5.0, nominal)
    rate = spin.velocities[-10:, 1].mean()
    print(
        f"v=0 w=1, 5 s: steady yaw rate {rate:.4f} rad/s ({rate - 1:+.2%}), centre drift "
        f"{np.hypot(*spin.poses[-1, :2]):.2e} m"
    )
    arc = drive_from_rest((0.5, 1.0), 8.0, nominal)
    radius = fit_circle_radius(arc.poses[20:, :2])
    print(f"v=0.5 w=1: turn radius {radius:.4f} m ({(radius - 0.5) / 0.5:+.2%})")
    slip = drive_from_rest(
        (0.5, 0.0), 2.0, dataclasses.replace(nominal, wheel_friction=0.1), step_s=0.01
    )
    excess = np.max(slip.rim_speeds.mean(axis=1)[:30] - slip.velocities[:30, 0])
    print(
        f"friction 0.1, step to 0.5 m/s: max rim-minus-body speed {excess:.3f} m/s in the first 0.3 s; "
        f"steady {slip.velocities[-10:, 0].mean():.4f} m/s"
    )

    push = MujocoBackend(["pursuer0", "pursuer1"], nominal)
    push.reset(np.array([[0.0, 0.0, 0.0], [0.4, 0.0, np.pi]]))
    chassis = set(push.index.chassis_geom_ids.tolist())
    deepest = 0.0
    for _ in range(60):
        push.step(np.array([[0.5, 0.0], [0.2, 0.0]]), 0.1)
        for contact in push.data.contact[: push.data.ncon]:
            if {contact.geom1, contact.geom2} == chassis:
                deepest = min(deepest, contact.dist)
    print(
        f"head-on push (0.5 vs 0.2 m/s, 6 s): deepest chassis interpenetration {-deepest * 1e3:.2f} mm; "
        f"the slower vehicle ends at x = {push.poses()[1, 0]:.2f} m (started at 0.40 m)"
    )
    rng = np.random.default_rng(0)
    crowd = MujocoBackend(vehicle_names(3), nominal)
    crowd.reset(np.array([[0, 0, 0], [0.3, 0, 1], [0, 0.3, 2], [0.3, 0.3, 3.0]]))
    for _ in range(6000):
        crowd.step(np.c_[rng.uniform(0, 0.5, 4), rng.uniform(-1, 1, 4)], 0.1)
    finite = np.all(np.isfinite(crowd.data.qpos)) and np.all(np.isfinite(crowd.data.qvel))
    warnings = int(crowd.data.warning.number.sum())
    print(
        f"4 vehicles, 600 s of random driving: {warnings} MuJoCo warnings, state finite: {finite}"
    )


if __name__ == "__main__":
    main()
