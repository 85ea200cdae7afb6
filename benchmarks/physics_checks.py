"""The issue-2 physics acceptance numbers at nominal parameters (tests/test_physics.py asserts them).

python benchmarks/physics_checks.py
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim.backends import MujocoBackend
from siege_mj.sim.scene import vehicle_names
from siege_mj.sim2real.replay import drive_from_rest, fit_circle_radius


def measure(physics: PhysicsParams) -> dict[str, Any]:
    """The checks' figures under ``physics``: straight, spin, arc, slip, push and a crowd."""
    figures: dict[str, Any] = {}
    straight = drive_from_rest((0.3, 0.0), 5.0, physics)
    figures["straight_speed_mps"] = straight.velocities[-10:, 0].mean()
    figures["straight_lateral_drift_m"] = abs(straight.poses[-1, 1])
    figures["straight_yaw_drift_deg"] = abs(np.degrees(straight.poses[-1, 2]))
    spin = drive_from_rest((0.0, 1.0), 5.0, physics)
    figures["spin_rate_radps"] = spin.velocities[-10:, 1].mean()
    figures["spin_centre_drift_m"] = np.hypot(*spin.poses[-1, :2])
    arc = drive_from_rest((0.5, 1.0), 8.0, physics)
    figures["arc_radius_m"] = fit_circle_radius(arc.poses[20:, :2])
    slip = drive_from_rest(
        (0.5, 0.0), 2.0, dataclasses.replace(physics, wheel_friction=0.1), step_s=0.01
    )
    figures["slip_excess_mps"] = np.max(slip.rim_speeds.mean(axis=1)[:30] - slip.velocities[:30, 0])
    figures["slip_steady_mps"] = slip.velocities[-10:, 0].mean()
    push = MujocoBackend(["pursuer0", "pursuer1"], physics)
    push.reset(np.array([[0.0, 0.0, 0.0], [0.4, 0.0, np.pi]]))
    chassis = set(push.index.chassis_geom_ids.tolist())
    deepest = 0.0
    for _ in range(60):
        push.step(np.array([[0.5, 0.0], [0.2, 0.0]]), 0.1)
        for contact in push.data.contact[: push.data.ncon]:
            if {contact.geom1, contact.geom2} == chassis:
                deepest = min(deepest, contact.dist)
    figures["push_interpenetration_mm"] = -deepest * 1e3
    figures["push_slower_end_x_m"] = push.poses()[1, 0]
    rng = np.random.default_rng(0)
    crowd = MujocoBackend(vehicle_names(3), physics)
    crowd.reset(np.array([[0, 0, 0], [0.3, 0, 1], [0, 0.3, 2], [0.3, 0.3, 3.0]]))
    for _ in range(6000):
        crowd.step(np.c_[rng.uniform(0, 0.5, 4), rng.uniform(-1, 1, 4)], 0.1)
    figures["crowd_finite"] = bool(
        np.all(np.isfinite(crowd.data.qpos)) and np.all(np.isfinite(crowd.data.qvel))
    )
    figures["crowd_warnings"] = int(crowd.data.warning.number.sum())
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--impratio", type=float, help="override PhysicsParams.impratio")
    args = parser.parse_args()
    nominal = PhysicsParams() if args.impratio is None else PhysicsParams(impratio=args.impratio)
    print(f"impratio {nominal.impratio:g}")
    f = measure(nominal)
    speed, rate, radius = f["straight_speed_mps"], f["spin_rate_radps"], f["arc_radius_m"]
    print(
        f"v=0.3 w=0, 5 s: steady speed {speed:.4f} m/s ({(speed - 0.3) / 0.3:+.2%}), lateral drift "
        f"{f['straight_lateral_drift_m']:.2e} m, yaw drift {f['straight_yaw_drift_deg']:.2e} deg"
    )
    print(
        f"v=0 w=1, 5 s: steady yaw rate {rate:.4f} rad/s ({rate - 1:+.2%}), centre drift "
        f"{f['spin_centre_drift_m']:.2e} m"
    )
    print(f"v=0.5 w=1: turn radius {radius:.4f} m ({(radius - 0.5) / 0.5:+.2%})")
    print(
        f"friction 0.1, step to 0.5 m/s: max rim-minus-body speed {f['slip_excess_mps']:.3f} m/s "
        f"in the first 0.3 s; steady {f['slip_steady_mps']:.4f} m/s"
    )
    print(
        "head-on push (0.5 vs 0.2 m/s, 6 s): deepest chassis interpenetration "
        f"{f['push_interpenetration_mm']:.2f} mm; the slower vehicle ends at x = "
        f"{f['push_slower_end_x_m']:.2f} m (started at 0.40 m)"
    )
    print(
        f"4 vehicles, 600 s of random driving: {f['crowd_warnings']} MuJoCo warnings, state "
        f"finite: {f['crowd_finite']}"
    )


if __name__ == "__main__":
    main()
