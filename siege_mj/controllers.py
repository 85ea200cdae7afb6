"""The paper's "Traditional" baseline: a rule-based encirclement controller.

Design (no learning, full state, one decision per control step):

1. **Slots on the ideal capture circle.** Seen from the (predicted) target, the pursuers are sorted
   counter-clockwise by bearing; the k-th of them is given slot k of n evenly spaced slots
   (:func:`siege_mj.capture.ideal_capture_positions`). Keeping the bearing order means paths never
   cross; the slot set's rotation is the circular mean of ``bearing_k - 2πk/n``, which minimises
   the pursuers' summed squared angular travel.
2. **Standoff, then shrink together.** While any pursuer is more than ``shrink_angle_deg`` off its
   slot bearing, the slots sit on a standoff circle (``standoff_radius_m``, outside the evader's
   0.5 m detection radius) so that no single pursuer makes the target flee from one side. Once all
   are at their bearings and near the standoff radius, the circle shrinks to the capture radius (the
   middle of the capture band); it grows back only if the formation breaks by more than
   ``regroup_angle_deg``.
3. **Polar vector field.** Each pursuer's desired world velocity is the target's velocity
   (feed-forward, so it matches the target once in the band) plus a radial correction toward the
   slot radius and a tangential correction toward the slot bearing (so it goes *around* the target,
   never through it), plus short-range repulsion from the other pursuers and from the target.
4. **Go-to-pose law for differential drive, v ≥ 0.** The vehicle turns toward the desired velocity's
   direction (ω = k·heading error); its speed is the desired speed scaled by cos(heading error), and
   zero when the goal is behind (turn in place: it cannot reverse). With no desired motion it aligns
   with the target's heading, ready to follow it.

The controller only reads :class:`siege_mj.task.SiegeState`, so it works on either backend and for
any n ≥ 3 (for n ≥ 7 the capture radius is raised so that neighbours on the circle stay clear of
each other; for n ≥ 8 the capture band cannot hold n vehicles without a collision).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from siege_mj import capture, drive
from siege_mj.backends import wrap_angle
from siege_mj.config import TaskConfig, VehicleSpec
from siege_mj.task import SiegeState

__all__ = ["TraditionalController", "TraditionalGains"]

_TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True)
class TraditionalGains:
    """Gains of :class:`TraditionalController` (SI units; angles in degrees where named ``_deg``).

    Defaults were tuned on random scenarios (``benchmarks/tune_traditional.py``) for a success rate
    near the paper's Traditional row, on both backends.
    """

    capture_radius_m: float | None = None  # slot radius when closing; None = middle of the band
    standoff_radius_m: float = 0.62  # slot radius while gathering (> the evader's 0.5 m detection)
    shrink_angle_deg: float = 15.0  # all slot-bearing errors below this (and near standoff): shrink
    shrink_radius_tol_m: float = 0.12  # ... and every pursuer within this of the standoff radius
    regroup_angle_deg: float = 40.0  # a slot-bearing error above this while closing: back to standoff
    lead_time_s: float = 0.2  # predict the target this far ahead (unicycle model of its motion)
    radial_gain: float = 2.0  # 1/s, radial speed per metre of radius error
    max_radial_speed_mps: float = 0.3
    tangential_gain: float = 1.5  # 1/s, tangential speed per metre of arc error
    max_tangential_speed_mps: float = 0.4
    feedforward: float = 1.0  # fraction of the target's velocity added to every pursuer's
    heading_gain: float = 3.0  # ω = gain · heading error (rad/s per rad), clipped to the envelope
    speed_exponent: float = 2.0  # v = |u| · cos(heading error)^p for |error| < 90°, else 0
    deadband_mps: float = 0.01  # below this desired speed: stop and align with the target's heading
    separation_m: float = 0.32  # pursuer-pursuer repulsion starts below this distance
    separation_gain: float = 3.0  # 1/s
    target_clearance_m: float = 0.26  # target repulsion starts below this distance
    target_clearance_gain: float = 5.0  # 1/s

    def __post_init__(self) -> None:
        positive = (
            "standoff_radius_m",
            "shrink_angle_deg",
            "regroup_angle_deg",
            "radial_gain",
            "max_radial_speed_mps",
            "tangential_gain",
            "max_tangential_speed_mps",
            "heading_gain",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"TraditionalGains.{name} must be a finite number > 0, got {value!r}")
        non_negative = (
            "shrink_radius_tol_m",
            "lead_time_s",
            "feedforward",
            "speed_exponent",
            "deadband_mps",
            "separation_m",
            "separation_gain",
            "target_clearance_m",
            "target_clearance_gain",
        )
        for name in non_negative:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"TraditionalGains.{name} must be a finite number >= 0, got {value!r}")
        if self.capture_radius_m is not None and not (
            math.isfinite(self.capture_radius_m) and self.capture_radius_m > 0
        ):
            raise ValueError(f"TraditionalGains.capture_radius_m must be > 0, got {self.capture_radius_m!r}")
        if self.regroup_angle_deg < self.shrink_angle_deg:
            raise ValueError("TraditionalGains.regroup_angle_deg must be >= shrink_angle_deg (hysteresis)")


def default_capture_radius(task: TaskConfig, clearance_m: float = 0.25) -> float:
    """Slot radius for closing: the capture band's middle, raised for large n so neighbours stay clear.

    n slots on a circle of radius r are 2r·sin(π/n) apart; for n ≥ 7 the band's middle would put
    neighbours within the collision distance, so r grows to keep ``clearance_m`` between them (capped
    just inside the band's outer edge).
    """
    cap = task.capture
    mid = 0.5 * (cap.d_min_m + cap.d_max_m)
    needed = clearance_m / (2.0 * math.sin(math.pi / task.n_pursuers))
    return float(min(max(mid, needed), cap.d_max_m - 0.005))


class TraditionalController:
    """Rule-based encirclement: ideal capture circle + a go-to-pose law for differential drive.

    ``commands(state)`` returns (n, 2) [v m/s, ω rad/s] inside the envelope (v ∈ [0, v_max],
    |ω| ≤ ω_max); ``act(state)`` the same as a flat float32 env action in [-1, 1]^(2n).
    Gains are keyword arguments (the fields of :class:`TraditionalGains`) or ``gains=TraditionalGains(...)``.
    The only state kept between steps is the gather/close phase; call :meth:`reset` per episode.
    """

    def __init__(self, task: TaskConfig, vehicle_spec: VehicleSpec | None = None, **gains: object) -> None:
        base = gains.pop("gains", None)
        if base is not None and not isinstance(base, TraditionalGains):
            raise TypeError(f"gains must be a TraditionalGains, got {type(base).__name__}")
        known = {f.name for f in dataclasses.fields(TraditionalGains)}
        unknown = sorted(set(gains) - known)
        if unknown:
            raise TypeError(f"unknown gain {unknown[0]!r} (known: {', '.join(sorted(known))})")
        self.gains = dataclasses.replace(base or TraditionalGains(), **gains)  # type: ignore[arg-type]
        self.task = task
        self.n = task.n_pursuers
        self.spec = vehicle_spec or VehicleSpec()
        g = self.gains
        self.capture_radius_m = (
            g.capture_radius_m if g.capture_radius_m is not None else default_capture_radius(task)
        )
        self.closing = False

    def reset(self) -> None:
        """Start a new episode (back to the gathering phase)."""
        self.closing = False

    # -- geometry ----------------------------------------------------------------------------
    def _predict(self, pose: np.ndarray, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``lead_time_s`` ahead and world velocities, from each vehicle's (v, ω) arc."""
        pose = np.atleast_2d(np.asarray(pose, dtype=float))
        velocity = np.atleast_2d(np.asarray(velocity, dtype=float))
        x, y, yaw = pose[:, 0], pose[:, 1], pose[:, 2]
        v, w = np.maximum(velocity[:, 0], 0.0), velocity[:, 1]
        tau = self.gains.lead_time_s
        turning = np.abs(w) > 1e-6
        safe_w = np.where(turning, w, 1.0)
        new_yaw = yaw + w * tau
        dx = np.where(turning, v / safe_w * (np.sin(new_yaw) - np.sin(yaw)), v * np.cos(yaw) * tau)
        dy = np.where(turning, v / safe_w * (np.cos(yaw) - np.cos(new_yaw)), v * np.sin(yaw) * tau)
        world_velocity = v[:, None] * np.stack([np.cos(new_yaw), np.sin(new_yaw)], axis=1)
        return np.stack([x + dx, y + dy], axis=1), world_velocity

    def slot_bearings(self, target_xy: np.ndarray, pursuers_xy: np.ndarray) -> np.ndarray:
        """Slot bearing (radians) of each pursuer, indexed by pursuer; bearing order is kept."""
        b = capture.bearings(target_xy, pursuers_xy)
        order = np.argsort(b, kind="stable")
        spacing = _TWO_PI * np.arange(self.n) / self.n
        offsets = b[order] - spacing
        first = math.atan2(float(np.sin(offsets).sum()), float(np.cos(offsets).sum()))
        slots = capture.ideal_capture_positions(np.zeros(2), 1.0, self.n, first)
        out = np.empty(self.n)
        out[order] = np.arctan2(slots[:, 1], slots[:, 0])
        return out

    # -- control -----------------------------------------------------------------------------
    def desired_velocities(self, state: SiegeState) -> np.ndarray:
        """(n, 2) desired world-frame velocities of the pursuers (before the drive law)."""
        g = self.gains
        centre, target_vel = (a[0] for a in self._predict(state.target_pose, state.target_velocity))
        p, _ = self._predict(state.pursuer_poses, state.pursuer_velocities)
        rel = p - centre
        r = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)
        e_r = rel / r[:, None]
        e_t = np.stack([-e_r[:, 1], e_r[:, 0]], axis=1)  # counter-clockwise tangent
        bearing = np.arctan2(rel[:, 1], rel[:, 0])
        angle_error = wrap_angle(self.slot_bearings(centre, p) - bearing)
        worst_deg = math.degrees(float(np.max(np.abs(angle_error))))

        if self.closing and worst_deg > g.regroup_angle_deg:
            self.closing = False
        elif not self.closing and worst_deg < g.shrink_angle_deg:
            self.closing = bool(np.all(np.abs(r - g.standoff_radius_m) < g.shrink_radius_tol_m))
        radius = self.capture_radius_m if self.closing else g.standoff_radius_m

        radial = np.clip(g.radial_gain * (radius - r), -g.max_radial_speed_mps, g.max_radial_speed_mps)
        arc = np.clip(
            g.tangential_gain * r * angle_error, -g.max_tangential_speed_mps, g.max_tangential_speed_mps
        )
        u = g.feedforward * target_vel + radial[:, None] * e_r + arc[:, None] * e_t

        # Short-range repulsion (on the predicted positions): from the other pursuers and the target.
        if g.separation_gain > 0 and g.separation_m > 0:
            diff = p[:, None, :] - p[None, :, :]
            dist = np.hypot(diff[..., 0], diff[..., 1])
            np.fill_diagonal(dist, np.inf)
            push = np.clip(g.separation_m - dist, 0.0, None) * g.separation_gain
            u += (push[..., None] * diff / np.maximum(dist, 1e-9)[..., None]).sum(axis=1)
        if g.target_clearance_gain > 0 and g.target_clearance_m > 0:
            push = np.clip(g.target_clearance_m - r, 0.0, None) * g.target_clearance_gain
            u += push[:, None] * e_r
        return u

    def commands(self, state: SiegeState) -> np.ndarray:
        """(n, 2) [v m/s, ω rad/s] per pursuer, within the vehicle's envelope."""
        g = self.gains
        u = self.desired_velocities(state)
        yaw = np.asarray(state.pursuer_poses, dtype=float)[:, 2]
        speed = np.hypot(u[:, 0], u[:, 1])
        moving = speed >= g.deadband_mps
        goal_heading = np.where(moving, np.arctan2(u[:, 1], u[:, 0]), float(state.target_pose[2]))
        error = wrap_angle(goal_heading - yaw)
        cos_e = np.cos(error)
        v = np.where(moving & (cos_e > 0), speed * np.clip(cos_e, 0.0, 1.0) ** g.speed_exponent, 0.0)
        w = g.heading_gain * error
        return drive.saturate(np.stack([v, w], axis=1), self.spec)

    def act(self, state: SiegeState) -> np.ndarray:
        """:meth:`commands` as a flat float32 env action in [-1, 1]^(2n)."""
        return drive.commands_to_action(self.commands(state), self.spec)
