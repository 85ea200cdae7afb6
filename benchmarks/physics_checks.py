"""The issue-2 physics acceptance numbers at nominal parameters (tests/test_physics.py asserts them).

python benchmarks/physics_checks.py
"""

from __future__ import annotations

import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.replay import drive_from_rest, fit_circle_radius


def main() -> None:
    straight = drive_from_rest((0.3, 0.0), 5.0)
    speed = straight.velocities[-10:, 0].mean()
    print(
        f"v=0.3 w=0, 5 s: steady speed {speed:.4f} m/s ({(speed - 0.3) / 0.3:+.2%}), lateral drift "
        f"{abs(straight.poses[-1, 1]):.2e} m, yaw drift {abs(np.degrees(straight.poses[-1, 2])):.2e} deg"
    )
    spin = drive_from_rest((0.0, 1.0), 5.0)
    rate = spin.velocities[-10:, 1].mean()
    print(
        f"v=0 w=1, 5 s: steady yaw rate {rate:.4f} rad/s ({rate - 1:+.2%}), centre drift "
        f"{np.hypot(*spin.poses[-1, :2]):.2e} m"
    )
    arc = drive_from_rest((0.5, 1.0), 8.0)
    radius = fit_circle_radius(arc.poses[20:, :2])
    print(f"v=0.5 w=1: turn radius {radius:.4f} m ({(radius - 0.5) / 0.5:+.2%})")
    slip = drive_from_rest((0.5, 0.0), 2.0, PhysicsParams(wheel_friction=0.1), step_s=0.01)
    excess = np.max(slip.rim_speeds.mean(axis=1)[:30] - slip.velocities[:30, 0])
    print(
        f"friction 0.1, step to 0.5 m/s: max rim-minus-body speed {excess:.3f} m/s in the first 0.3 s; "
        f"steady {slip.velocities[-10:, 0].mean():.4f} m/s"
    )


if __name__ == "__main__":
    main()
