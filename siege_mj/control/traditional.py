"""The paper's "Traditional" baseline: a rule-based encirclement controller.

Design (no learning; it reads the full state, :class:`siege_mj.task.task.SiegeState`, once per step):

1. **Slots on the ideal capture circle.** Seen from the target, the pursuers are sorted
   counter-clockwise by bearing and the k-th of them gets slot k of n evenly spaced slots
   (:func:`siege_mj.task.capture.ideal_capture_positions`). Keeping the bearing order means paths never
   cross; the slot set's rotation is the circular mean of ``bearing_k - 2πk/n``, which minimises the
   pursuers' summed (1 - cos) angular travel. Slots are recomputed every step.
2. **Standoff, then shrink together.** While the pursuers are not yet at their slot bearings, the
   slots lie on a standoff circle (``standoff_radius_m``, outside the evader's 0.5 m detection
   radius) so that no single pursuer makes the target flee from one side. Once every pursuer is
   within ``shrink_angle_deg`` of its bearing and near the standoff radius, the slot radius switches
   to the capture radius (the middle of the capture band); it goes back to the standoff if the
   formation breaks by more than ``regroup_angle_deg``. ``shrink_speed_mps`` optionally makes the
   common radius shrink gradually instead of switching (much safer, see below).
3. **Lead.** Target and pursuers are predicted ``lead_time_s`` ahead along their current (v, ω)
   arcs, and the geometry of step 1-2 is taken between the predicted positions.
4. **Vector field.** Each pursuer's desired world velocity is the target's velocity (feed-forward,
   so that it matches the target's motion once in the band) plus a radial correction toward the
   slot radius and a tangential correction toward the slot bearing (``path="arc"``: it goes *around*
   the target, never through it; ``path="straight"`` aims straight at the slot instead), plus
   short-range repulsion from the other pursuers and from the target.
5. **Go-to-point law for differential drive, v ≥ 0.** The vehicle turns toward the desired
   velocity's direction (ω = k·heading error, clipped to the envelope); its speed is the desired
   speed times cos(heading error)^p, and zero when the goal is behind (it turns in place: it cannot
   reverse). With (almost) no desired motion it stops and aligns with the target's heading.

Its typical failure, and what sets its success rate: when the slot radius switches from the standoff
to the capture radius, the pursuer ahead of the target wants to move backwards relative to the
target, i.e. to stand still; its desired velocity collapses, it turns away, and a target fleeing at
0.3 m/s can run into a vehicle that cannot reverse (a collision). The defaults (a 0.7 m standoff and
an immediate switch) put the success rate near the paper's 66% on both backends; a gradual shrink
(``shrink_speed_mps=0.1``) avoids most of these collisions (about 99% on the random scenarios, see
``benchmarks/tune_traditional.py``).

Works for any n ≥ 3 and either backend. For n ≥ 6 the capture radius is raised so that neighbours on
the circle stay clear of each other; for n ≥ 8 the capture band cannot hold n vehicles without a
collision.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.geometry import libm_atan2, wrap_angle
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.task import rules
from siege_mj.task.task import SiegeState

__all__ = ["TEAM_GAINS", "TraditionalController", "TraditionalGains", "default_capture_radius"]

_TWO_PI = 2.0 * math.pi
PATHS = ("arc", "straight")


@dataclasses.dataclass(frozen=True)
class TraditionalGains:
    """Gains of :class:`TraditionalController` (SI units; angles in degrees where named ``_deg``).

    The defaults put the success rate on the random scenarios near the paper's Traditional row (66%)
    on both backends; ``benchmarks/tune_traditional.py`` measures any variant.
    """

    # -- formation -------------------------------------------------------------------------------
    capture_radius_m: float | None = None  # slot radius when closing; None: default_capture_radius
    standoff_radius_m: float | None = 0.7  # slot radius while gathering; None: no gathering phase
    shrink_angle_deg: float = 15.0  # close in once every slot-bearing error is below this ...
    shrink_radius_tol_m: float = 0.12  # ... and every pursuer is this close to the standoff radius
    regroup_angle_deg: float = 40.0  # while closing, a slot-bearing error above this: regroup
    shrink_speed_mps: float | None = None  # rate of the common radius change; None: switch at once
    lead_time_s: float = 0.2  # predict target and pursuers this far ahead (unicycle arcs)
    # -- vector field ----------------------------------------------------------------------------
    path: str = "arc"  # "arc": radial + tangential field around the target; "straight": to the slot
    radial_gain: float = 2.0  # 1/s: radial speed per metre of radius error (straight: per metre)
    max_radial_speed_mps: float = 0.3
    tangential_gain: float = 1.5  # 1/s: tangential speed per metre of arc-length error
    max_tangential_speed_mps: float = 0.4  # (straight: the cap on the whole correction)
    feedforward: float = 1.0  # fraction of the target's velocity added to every pursuer's
    separation_m: float = 0.32  # pursuer-pursuer repulsion below this distance (collision: 0.232)
    separation_gain: float = 3.0  # 1/s
    separation_margin_m: float = 0.02  # ... and below the capture slots' spacing minus this
    target_clearance_m: float = 0.26  # pursuer-target repulsion below this distance
    target_clearance_gain: float = 5.0  # 1/s
    # -- drive law -------------------------------------------------------------------------------
    heading_gain: float = 3.0  # ω = gain · heading error (rad/s per rad), clipped to the envelope
    speed_exponent: float = 2.0  # v = |u| · cos(heading error)^p while |error| < 90°, else 0
    deadband_mps: float = 0.01  # desired speed below this: stop, align with the target's heading

    def __post_init__(self) -> None:
        positive = (
            "shrink_angle_deg",
            "regroup_angle_deg",
            "radial_gain",
            "max_radial_speed_mps",
            "tangential_gain",
            "max_tangential_speed_mps",
            "heading_gain",
        )
        non_negative = (
            "shrink_radius_tol_m",
            "lead_time_s",
            "feedforward",
            "separation_m",
            "separation_gain",
            "separation_margin_m",
            "target_clearance_m",
            "target_clearance_gain",
            "speed_exponent",
            "deadband_mps",
        )
        optional_positive = ("capture_radius_m", "standoff_radius_m", "shrink_speed_mps")
        for name in positive + non_negative + optional_positive:
            value = getattr(self, name)
            if value is None and name in optional_positive:
                continue
            ok = (
                isinstance(value, int | float)
                and not isinstance(value, bool)
                and math.isfinite(value)
            )
            if not ok or value < 0 or (value == 0 and name not in non_negative):
                bound = ">= 0" if name in non_negative else "> 0"
                raise ValueError(
                    f"TraditionalGains.{name} must be a finite number {bound}, got {value!r}"
                )
        if self.path not in PATHS:
            raise ValueError(f"TraditionalGains.path must be one of {PATHS}, got {self.path!r}")
        if self.regroup_angle_deg < self.shrink_angle_deg:
            raise ValueError("TraditionalGains.regroup_angle_deg must be >= shrink_angle_deg")


# Gains for teams of any size (the ``traditional_team`` policy and the team demonstrations of
# ``benchmarks/team_bc.py --demonstrator team``): the gradual shrink, slots near the band's outer
# edge and a strong repulsion that starts just below the slots' spacing. The default gains'
# failures at n = 5 and 6 are pursuer-pursuer collisions: their repulsion starts 20 mm below a
# spacing that is itself only 38 mm above the collision distance at n = 6, and is weak
# (results/teams/README.md, "A controller for every team size").
TEAM_GAINS = TraditionalGains(
    shrink_speed_mps=0.1, capture_radius_m=0.29, separation_gain=40.0, separation_margin_m=0.005
)


def default_capture_radius(task: TaskConfig, clearance_m: float = 0.27) -> float:
    """Slot radius for closing: the capture band's middle, raised for large n (neighbours clear).

    n slots on a circle of radius r are 2r·sin(π/n) apart; from n = 6 on the band's middle would put
    neighbours near the collision distance, so r grows to keep ``clearance_m`` between them, capped
    just inside the band's outer edge (for n ≥ 8 no radius in the band is collision-free).
    """
    cap = task.capture
    mid = 0.5 * (cap.d_min_m + cap.d_max_m)
    needed = clearance_m / (2.0 * math.sin(math.pi / task.n_pursuers))
    return float(min(max(mid, needed), cap.d_max_m - 0.005))


def predict_arcs(
    poses: np.ndarray, velocities: np.ndarray, tau_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (..., 2) after ``tau_s`` on each vehicle's (v, ω) arc, and world velocities then.

    ``poses`` (..., 3) [x, y, yaw], ``velocities`` (..., 2) [forward m/s, yaw rate rad/s] (one
    vehicle, m vehicles, or worlds × vehicles; a single pose gives (1, 2) results); a negative
    forward speed (physics noise) counts as 0. Elementwise, so a row's result does not depend on
    the others.
    """
    poses = np.asarray(poses, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    if poses.ndim == 1:
        poses, velocities = poses[None], velocities[None]
    x, y, yaw = poses[..., 0], poses[..., 1], poses[..., 2]
    v, w = np.maximum(velocities[..., 0], 0.0), velocities[..., 1]
    turning = np.abs(w) > 1e-6
    safe_w = np.where(turning, w, 1.0)
    new_yaw = yaw + w * tau_s
    dx = np.where(turning, v / safe_w * (np.sin(new_yaw) - np.sin(yaw)), v * np.cos(yaw) * tau_s)
    dy = np.where(turning, v / safe_w * (np.cos(yaw) - np.cos(new_yaw)), v * np.sin(yaw) * tau_s)
    world_velocity = v[..., None] * np.stack([np.cos(new_yaw), np.sin(new_yaw)], axis=-1)
    return np.stack([x + dx, y + dy], axis=-1), world_velocity


class TraditionalController:
    """Rule-based encirclement: ideal capture circle + a go-to-point law for differential drive.

    ``commands(state)`` returns (n, 2) [v m/s, ω rad/s] inside the vehicle's envelope
    (v ∈ [min, max speed], |ω| ≤ max yaw rate); ``act(state)`` the same as a flat float32 env action
    in [-1, 1]^(2n). Gains are keyword arguments named as the fields of :class:`TraditionalGains`,
    or a whole ``gains=TraditionalGains(...)``. The state kept between steps is the gathering /
    closing phase and the current slot radius: call :meth:`reset` at the start of every episode,
    and one of :meth:`commands` / :meth:`act` once per control step (each call advances the phase).

    With ``n_worlds`` > 1 it drives W worlds at once (:meth:`world_commands`, a phase and radius
    per world); the one-world controller is that computation with W = 1, and each world's commands
    are bit for bit those of a one-world controller given that world's states.
    """

    def __init__(self, task: TaskConfig, n_worlds: int = 1, **gains: object) -> None:
        base = gains.pop("gains", None)
        if base is not None and not isinstance(base, TraditionalGains):
            raise TypeError(f"gains must be a TraditionalGains, got {type(base).__name__}")
        known = {f.name for f in dataclasses.fields(TraditionalGains)}
        unknown = sorted(set(gains) - known)
        if unknown:
            raise TypeError(f"unknown gain {unknown[0]!r} (known: {', '.join(sorted(known))})")
        self.gains: TraditionalGains = dataclasses.replace(base or TraditionalGains(), **gains)  # type: ignore[arg-type]
        self.task = task
        self.n = task.n_pursuers
        self.n_worlds = int(n_worlds)
        self.spec = task.vehicle  # commands stay inside the task's vehicle envelope
        self.dynamics = vehicle_dynamics(self.spec)
        g = self.gains
        self.capture_radius_m = (
            g.capture_radius_m if g.capture_radius_m is not None else default_capture_radius(task)
        )
        self.standoff_radius_m = (
            g.standoff_radius_m if g.standoff_radius_m is not None else self.capture_radius_m
        )
        # Repulsion must not fight the formation itself: start it below the slots' spacing.
        chord = 2.0 * self.capture_radius_m * math.sin(math.pi / self.n)
        self.separation_m = min(g.separation_m, chord - g.separation_margin_m)
        self._closing = np.zeros(self.n_worlds, dtype=bool)
        self._radius_m = np.zeros(self.n_worlds)
        self.reset()

    def for_worlds(self, n_worlds: int) -> TraditionalController:
        """A controller with the same task and gains for ``n_worlds`` worlds (fresh phases)."""
        return TraditionalController(self.task, n_worlds, gains=self.gains)

    @property
    def closing(self) -> bool:
        """Whether (world 0) is closing in on the capture radius, not gathering on the standoff."""
        return bool(self._closing[0])

    @property
    def radius_m(self) -> float:
        """(World 0's) current slot radius."""
        return float(self._radius_m[0])

    def reset(self, worlds: np.ndarray | None = None) -> None:
        """Start a new episode (in ``worlds``, default all): back to gathering on the standoff."""
        index = slice(None) if worlds is None else worlds
        closing = self.gains.standoff_radius_m is None
        self._closing[index] = closing
        self._radius_m[index] = self.capture_radius_m if closing else self.standoff_radius_m

    # -- geometry ----------------------------------------------------------------------------
    def slot_bearings(self, target_xy: np.ndarray, pursuers_xy: np.ndarray) -> np.ndarray:
        """Slot bearing (radians, world frame, seen from the target) of each pursuer, by index.

        Slots are evenly spaced, assigned in the pursuers' counter-clockwise bearing order, the set
        rotated to the circular mean of the pursuers' offsets from it. ``target_xy`` (2,) and
        ``pursuers_xy`` (n, 2) give (n,); (W, 2) and (W, n, 2) give (W, n).
        """
        target_xy, pursuers_xy = np.asarray(target_xy, float), np.asarray(pursuers_xy, float)
        if target_xy.ndim == 1:
            return self.slot_bearings(target_xy[None], pursuers_xy[None])[0]
        w, n = pursuers_xy.shape[:2]
        judgement = rules.Judgement(w, n)
        rules.measure_geometry(
            np.ascontiguousarray(target_xy[:, :2]),
            np.ascontiguousarray(pursuers_xy[..., :2]),
            np.arange(w),
            judgement.geometry,
        )
        b = judgement.bearings
        order = np.argsort(b, axis=-1, kind="stable")
        offsets = np.take_along_axis(b, order, axis=-1) - _TWO_PI * np.arange(n) / n
        first = libm_atan2(np.sin(offsets).sum(axis=-1), np.cos(offsets).sum(axis=-1))
        a = first[:, None] + _TWO_PI * np.arange(n) / n  # capture.ideal_capture_positions' slots
        slots = 0.0 + 1.0 * np.stack([np.cos(a), np.sin(a)], axis=-1)
        out = np.empty((w, n))
        np.put_along_axis(out, order, np.arctan2(slots[..., 1], slots[..., 0]), axis=-1)
        return out

    def _update_radius(
        self, rows: np.ndarray, angle_error: np.ndarray, r: np.ndarray
    ) -> np.ndarray:
        """Advance the gathering/closing phase of worlds ``rows``; their common slot radius now."""
        g = self.gains
        closing = self._closing[rows]
        if g.standoff_radius_m is not None:
            worst_deg = np.degrees(np.max(np.abs(angle_error), axis=-1))
            near = np.all(np.abs(r - self.standoff_radius_m) < g.shrink_radius_tol_m, axis=-1)
            closing = np.where(
                closing, ~(worst_deg > g.regroup_angle_deg), (worst_deg < g.shrink_angle_deg) & near
            )
            self._closing[rows] = closing
        goal = np.where(closing, self.capture_radius_m, self.standoff_radius_m)
        if g.shrink_speed_mps is None:
            radius = goal
        else:
            step = g.shrink_speed_mps * self.task.control_dt_s
            radius = self._radius_m[rows]
            radius = np.minimum(np.maximum(goal, radius - step), radius + step)
        self._radius_m[rows] = radius
        return radius

    # -- control -----------------------------------------------------------------------------
    def desired_velocities(self, state: SiegeState) -> np.ndarray:
        """(n, 2) desired world-frame pursuer velocities (the drive law's input); advances phase."""
        return self._desired(_ONE_WORLD, *_world_arrays(state))[0]

    def _desired(
        self,
        rows: np.ndarray,
        target_pose: np.ndarray,
        target_velocity: np.ndarray,
        pursuer_poses: np.ndarray,
        pursuer_velocities: np.ndarray,
    ) -> np.ndarray:
        """(k, n, 2) desired velocities of worlds ``rows`` from their (k, ...) states."""
        g = self.gains
        centre, target_vel = predict_arcs(target_pose, target_velocity, g.lead_time_s)
        p, _ = predict_arcs(pursuer_poses, pursuer_velocities, g.lead_time_s)
        rel = p - centre[:, None, :]
        r = np.maximum(np.hypot(rel[..., 0], rel[..., 1]), 1e-9)
        e_r = rel / r[..., None]
        e_t = np.stack([-e_r[..., 1], e_r[..., 0]], axis=-1)  # counter-clockwise tangent
        bearing = np.arctan2(rel[..., 1], rel[..., 0])
        slot_bearing = self.slot_bearings(centre, p)
        angle_error = wrap_angle(slot_bearing - bearing)
        radius = self._update_radius(rows, angle_error, r)[:, None]

        if g.path == "arc":
            radial = np.clip(
                g.radial_gain * (radius - r), -g.max_radial_speed_mps, g.max_radial_speed_mps
            )
            arc = np.clip(
                g.tangential_gain * r * angle_error,
                -g.max_tangential_speed_mps,
                g.max_tangential_speed_mps,
            )
            correction = radial[..., None] * e_r + arc[..., None] * e_t
        else:
            slot = centre[:, None, :] + radius[..., None] * np.stack(
                [np.cos(slot_bearing), np.sin(slot_bearing)], axis=-1
            )
            correction = g.radial_gain * (slot - p)
            norm = np.hypot(correction[..., 0], correction[..., 1])
            correction *= np.minimum(1.0, g.max_tangential_speed_mps / np.maximum(norm, 1e-9))[
                ..., None
            ]
        u = g.feedforward * target_vel[:, None, :] + correction

        # Short-range repulsion (between predicted positions): from the other pursuers, the target.
        if g.separation_gain > 0 and self.separation_m > 0:
            diff = p[:, :, None, :] - p[:, None, :, :]
            dist = np.hypot(diff[..., 0], diff[..., 1])
            diagonal = np.arange(self.n)
            dist[:, diagonal, diagonal] = np.inf
            push = g.separation_gain * np.clip(self.separation_m - dist, 0.0, None)
            u += (push[..., None] * diff / np.maximum(dist, 1e-9)[..., None]).sum(axis=2)
        if g.target_clearance_gain > 0 and g.target_clearance_m > 0:
            u += (g.target_clearance_gain * np.clip(g.target_clearance_m - r, 0.0, None))[
                ..., None
            ] * e_r
        return u

    def commands(self, state: SiegeState) -> np.ndarray:
        """(n, 2) [v m/s, ω rad/s] per pursuer, within the vehicle's envelope."""
        return self.world_commands(_ONE_WORLD, *_world_arrays(state))[0]

    def world_commands(
        self,
        rows: np.ndarray,
        target_pose: np.ndarray,
        target_velocity: np.ndarray,
        pursuer_poses: np.ndarray,
        pursuer_velocities: np.ndarray,
    ) -> np.ndarray:
        """(k, n, 2) commands of worlds ``rows`` (indices) from their states: (k, 3) target
        poses, (k, 2) target velocities, (k, n, 3) pursuer poses and (k, n, 2) velocities."""
        g = self.gains
        u = self._desired(rows, target_pose, target_velocity, pursuer_poses, pursuer_velocities)
        yaw = np.asarray(pursuer_poses, dtype=float)[..., 2]
        speed = np.hypot(u[..., 0], u[..., 1])
        moving = speed >= g.deadband_mps
        goal_heading = np.where(
            moving, np.arctan2(u[..., 1], u[..., 0]), np.asarray(target_pose, float)[:, 2:3]
        )
        error = wrap_angle(goal_heading - yaw)
        ahead = np.clip(np.cos(error), 0.0, 1.0)  # 0 when the goal is behind: turn in place
        v = np.where(moving, speed * ahead**g.speed_exponent, 0.0)
        return self.dynamics.saturate(np.stack([v, g.heading_gain * error], axis=-1))

    def act(self, state: SiegeState) -> np.ndarray:
        """:meth:`commands` as a flat float32 env action in [-1, 1]^(2n)."""
        return self.dynamics.commands_to_action(self.commands(state))


_ONE_WORLD = np.zeros(1, dtype=np.intp)


def _world_arrays(state: SiegeState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One state as the (1, ...) arrays of a one-world batch."""
    return (
        np.asarray(state.target_pose, dtype=float)[None],
        np.asarray(state.target_velocity, dtype=float)[None],
        np.asarray(state.pursuer_poses, dtype=float)[None],
        np.asarray(state.pursuer_velocities, dtype=float)[None],
    )
