"""A per-agent safety layer: a speed limit that keeps each pursuer from driving into a teammate.

It reads only the agent's own ego observation (an own block of ``own_features`` values, then one
block of ``mate_features`` per teammate, whose first two are the teammate's position in the agent's
frame, x forward: ``siege_mj/task/observation.py``), so it is as decentralized as the policy it
wraps. It is a control barrier function on each teammate's distance r: h = r - keep_distance_m
may fall no faster than h / horizon_s, and since driving at speed v toward a teammate at (x, y)
changes r at -v·x/r, the speed is limited to (r - keep)·r / (x·horizon) for every teammate ahead
(x > 0), and to 0 once within keep; turning is left alone, and so is driving sideways or away. Two
pursuers that close on each other each brake for the other; one that stands still is driven
around, not into. The teammates' own motion is not predicted: with ``horizon_s`` one control step,
only a single mover is held off; with two, each of two pursuers closing on each other takes at most
half the gap per step, so together they stay outside keep_distance_m too (up to their turning
within the step: ``tests/test_safety.py`` drives six at full speed with random turns). The target
is no obstacle: pursuers must close on it to capture (docs/decisions.md, "team_ppo and team_sac",
has the choice of the shipped settings).

The limit acts on the action's speed value ``a_v`` (speed ``(a_v + 1) / 2 · max_speed_mps``, the
action map of :class:`siege_mj.sim.dynamics.DifferentialDrive` for a vehicle whose lowest speed is
0, as the paper's UGV's; the layer keeps no vehicle spec so that an exported actor stands alone). Training applies it to the actions PPO sends to
the env (:class:`siege_mj.training.team.SafetyVecEnv`), so PPO learns with it in place; the exported
actor (:class:`siege_mj.policies.ego_set.SharedActor`) applies it to its own actions.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np


@dataclasses.dataclass(frozen=True)
class SafetyLayer:
    """The speed limit's parameters (see the module docstring)."""

    keep_distance_m: float
    horizon_s: float
    max_speed_mps: float
    own_features: int = 7
    mate_features: int = 8

    def __post_init__(self) -> None:
        for name in ("keep_distance_m", "horizon_s", "max_speed_mps"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"SafetyLayer.{name} must be a finite number > 0, got {value!r}")

    def options(self) -> dict[str, float]:
        """JSON-native fields, to rebuild it with ``SafetyLayer(**options)``."""
        return dataclasses.asdict(self)

    def limit(self, observations: Any, actions: Any) -> np.ndarray:
        """(B, 2) ``actions`` in [-1, 1] with each row's speed limited for its (B, obs) ego
        observation (padded with all-zero teammate blocks, which are ignored)."""
        obs = np.asarray(observations, dtype=np.float64)
        out = np.array(actions, dtype=np.float32, copy=True)
        mates = obs[:, self.own_features :].reshape(len(obs), -1, self.mate_features)
        if mates.shape[1] == 0:
            return out
        x, y = mates[..., 0], mates[..., 1]
        present = np.any(mates != 0.0, axis=-1)
        r = np.hypot(x, y)
        closing = present & (x > 0.0)
        # dh/dt = -v·x/r >= -h/horizon, h = r - keep (the x of teammates not ahead is unused)
        h = np.maximum(r - self.keep_distance_m, 0.0)
        allowed = h * r / (np.where(closing, x, 1.0) * self.horizon_s)
        speed = np.where(closing, allowed, np.inf).min(axis=1)
        limit = 2.0 * np.minimum(speed, self.max_speed_mps) / self.max_speed_mps - 1.0
        out[:, 0] = np.minimum(out[:, 0], limit)
        return out
