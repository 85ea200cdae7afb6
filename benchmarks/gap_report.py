"""Kinematic (eq. 1) vs MuJoCo physics gap for the issue-2 manoeuvres and a mixed sequence.

Prints position and heading RMSE and the final position error for each command sequence,
at nominal physics and with slippery wheels (sliding friction 0.1).

    python benchmarks/gap_report.py
"""

from __future__ import annotations

import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim2real.replay import kinematic_vs_physics_gap

STEPS = 50  # 5 s at 0.1 s


def sequences() -> dict[str, np.ndarray]:
    t = np.arange(STEPS) * 0.1
    mixed = np.c_[
        np.select([t < 1, t < 2, t < 3, t < 4], [0.4, 0.3, 0.0, 0.5], 0.1),
        np.select([t < 1, t < 2, t < 3, t < 4], [0.0, 0.8, -1.0, -0.6], 0.3),
    ]
    return {
        "straight v=0.3 w=0": np.tile([0.3, 0.0], (STEPS, 1)),
        "spin v=0 w=1": np.tile([0.0, 1.0], (STEPS, 1)),
        "arc v=0.5 w=1": np.tile([0.5, 1.0], (STEPS, 1)),
        "mixed (accelerate, arcs, spin)": mixed,
    }


def main() -> None:
    print(
        f"{'sequence (5 s)':32s} {'physics':10s} {'pos RMSE mm':>12s} {'head RMSE deg':>14s} {'final mm':>9s}"
    )
    for name, commands in sequences().items():
        for label, physics in (
            ("nominal", PhysicsParams()),
            ("mu=0.1", PhysicsParams(wheel_friction=0.1)),
        ):
            gap = kinematic_vs_physics_gap(commands, physics=physics)
            print(
                f"{name:32s} {label:10s} {gap.position_rmse_m * 1e3:12.2f} "
                f"{np.degrees(gap.heading_rmse_rad):14.3f} {gap.final_position_error_m * 1e3:9.2f}"
            )


if __name__ == "__main__":
    main()
