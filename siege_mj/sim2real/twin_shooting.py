"""The kinematic twin as a shooting problem: what ``calibrate --backend kinematic`` fits.

:class:`KinematicShootingProblem` has :class:`~siege_mj.sim2real.shooting.ShootingProblem`'s
segments, objectives (aligned or open loop) and residuals, with eq. (1) in place of MuJoCo: the
parameters that act in the twin (the vehicle dynamics' ``calibratable_in("twin")``: the speed and
turn-rate scales and the actuation latency) and nothing else. Its rollouts are
:func:`~siege_mj.sim2real.predict.kinematic_runs`, so a fitted twin predicts in ``siege-mj
predict`` exactly as it was fitted.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim2real.predict import kinematic_runs
from siege_mj.sim2real.shooting import ShootingProblem

ROWS_PER_BATCH = 2048  # (parameter set, segment) rows integrated together


class KinematicShootingProblem(ShootingProblem):
    """Residuals of every segment under many twin parameter sets at once (see the module)."""

    def set_velocity_basis(self, params: PhysicsParams | None) -> None:
        """The twin has no velocity state: its speed is the command's, nothing to free."""
        self._velocity_basis = None

    def _run(
        self, physics: Sequence[PhysicsParams], velocity_offset: np.ndarray | None = None
    ) -> list[list[np.ndarray]]:
        sets = max(1, ROWS_PER_BATCH // max(len(self.segments), 1))
        out: list[list[np.ndarray]] = []
        for first in range(0, len(physics), sets):
            out.extend(kinematic_runs(self.segments, physics[first : first + sets], self.vehicle))
        self.rollouts += len(physics) * len(self.segments)
        return out
