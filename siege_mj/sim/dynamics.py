"""The vehicle dynamics interface: how a vehicle is driven, in one place (issue 28 item 3).

Modelled on VMAS's ``Dynamics``: one object per vehicle spec (:func:`vehicle_dynamics`) holds

- the **action map**: a policy's actions in [-1, 1] to body commands (v m/s, ω rad/s) and back;
- the **envelope**: :meth:`VehicleDynamics.saturate`;
- the **actuators**: body commands to the wheel servos' targets (:meth:`~VehicleDynamics.
  wheel_targets`), their inverse, the MJCF motors and the servo settings a ``PhysicsParams`` gives;
- the **kinematic step**: eq. (1) of the paper integrated exactly over a held command;
- the **parameters calibration may fit** (:attr:`~VehicleDynamics.calibratable`), with the models
  (``mujoco``, ``twin``) each one acts in.

Every backend (MuJoCo single and batched, MuJoCo Warp, the kinematic twins), the controllers, the
environments, the training aids and sim2real call it; no other module knows the differential
drive's formulas. :class:`DifferentialDrive` is the one drive today; another (a skid-steer with a
wheel-slip model, an Ackermann car) is a new subclass.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
from collections.abc import Sequence

import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.geometry import wrap_angle

TURNING_EPS_RADPS = 1e-9  # below this |ω| the straight-line limit replaces the arc (v/ω blows up)


@dataclasses.dataclass(frozen=True)
class CalibratableParameter:
    """A ``PhysicsParams`` field calibration may fit: its search box and the models it acts in."""

    name: str
    low: float
    high: float
    log_space: bool  # searched in log coordinates (a positive scale parameter)
    models: tuple[str, ...]  # "mujoco" and/or "twin"
    meaning: str


@dataclasses.dataclass(frozen=True)
class ServoSettings:
    """One wheel velocity servo as MuJoCo's actuator fields hold it."""

    gain: float  # gainprm[0]: kv on ctrl
    bias_velocity: float  # biasprm[2]: -kv on the joint velocity
    force_range: tuple[float, float]


class ArcWorkspace:
    """Preallocated buffers for :func:`arc_step` on poses of shape ``(*shape, 3)``."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.shape = tuple(shape)
        # Row 0 is yaw, row 1 yaw + ω·dt: one sin and one cos call cover both.
        self.angles = np.empty((2, *self.shape))
        self.sines = np.empty((2, *self.shape))
        self.cosines = np.empty((2, *self.shape))
        self.straight = np.empty(self.shape, dtype=bool)
        self.safe_w = np.empty(self.shape)
        self.ratio = np.empty(self.shape)
        self.line = np.empty(self.shape)
        self.dx = np.empty(self.shape)
        self.dy = np.empty(self.shape)


def arc_step(
    poses: np.ndarray,
    commands: np.ndarray,
    duration_s: float | np.ndarray,
    out: np.ndarray | None = None,
    workspace: ArcWorkspace | None = None,
) -> np.ndarray:
    """Poses after holding ``commands`` for ``duration_s``: eq. (1) integrated exactly.

    ``poses`` (..., 3) [x, y, yaw], ``commands`` (..., 2) [v, ω], already saturated;
    ``duration_s`` a number or an array of the batch shape (one duration per vehicle). For ω ≠ 0
    the vehicle follows an arc, for |ω| ≤ ``TURNING_EPS_RADPS`` the straight-line limit. Yaw is
    wrapped to [-π, π). The result goes to ``out`` (which may be ``poses`` itself) or a new array;
    a ``workspace`` of the batch shape avoids allocating the temporaries.
    """
    shape = poses.shape[:-1]
    ws = workspace if workspace is not None else ArcWorkspace(shape)
    if ws.shape != shape or commands.shape != (*shape, 2):
        raise ValueError(
            f"poses {poses.shape}, commands {commands.shape} and workspace {ws.shape} disagree"
        )
    if out is None:
        out = np.empty_like(poses)
    v, w = commands[..., 0], commands[..., 1]
    yaw, new_yaw = ws.angles[0], ws.angles[1]
    yaw[...] = poses[..., 2]
    np.multiply(w, duration_s, out=new_yaw)
    np.add(yaw, new_yaw, out=new_yaw)
    np.sin(ws.angles, out=ws.sines)
    np.cos(ws.angles, out=ws.cosines)
    (sin0, sin1), (cos0, cos1) = ws.sines, ws.cosines
    np.abs(w, out=ws.safe_w)
    np.less_equal(ws.safe_w, TURNING_EPS_RADPS, out=ws.straight)
    # ω + 1 on the straight lines only keeps v/ω finite there; those arcs are discarded below.
    np.add(w, ws.straight, out=ws.safe_w)
    np.divide(v, ws.safe_w, out=ws.ratio)
    # The arc (v/ω)·(sin(yaw') − sin(yaw)), then v·cos(yaw)·dt on the straight lines: the same
    # operations, in the same order, as one np.where over both branches. The mask marks the
    # straight lines, the rare case (a policy's ω is seldom exactly 0), so the masked copy is cheap.
    np.subtract(sin1, sin0, out=ws.dx)
    np.multiply(ws.ratio, ws.dx, out=ws.dx)
    np.multiply(v, cos0, out=ws.line)
    np.multiply(ws.line, duration_s, out=ws.line)
    np.copyto(ws.dx, ws.line, where=ws.straight)
    # −(v/ω)·(cos(yaw') − cos(yaw)): negating the product is exact, so this equals (−v/ω)·(...) bit
    # for bit, signed zeros included.
    np.subtract(cos1, cos0, out=ws.dy)
    np.multiply(ws.ratio, ws.dy, out=ws.dy)
    np.negative(ws.dy, out=ws.dy)
    np.multiply(v, sin0, out=ws.line)
    np.multiply(ws.line, duration_s, out=ws.line)
    np.copyto(ws.dy, ws.line, where=ws.straight)
    np.add(poses[..., 0], ws.dx, out=out[..., 0])
    np.add(poses[..., 1], ws.dy, out=out[..., 1])
    wrap_angle(new_yaw, out=out[..., 2])
    return out


class VehicleDynamics(abc.ABC):
    """What every simulator, controller and fit needs to know about driving one kind of vehicle.

    Commands are body commands, (..., ``command_size``); actions are a policy's flat vectors of
    ``action_size`` values in [-1, 1] per vehicle.
    """

    spec: VehicleSpec
    action_size: int  # per vehicle
    command_size: int
    motors: tuple[str, ...]  # the MJCF actuators of one vehicle, in ctrl order
    calibratable: tuple[CalibratableParameter, ...]

    @abc.abstractmethod
    def actions_to_commands(
        self, actions: np.ndarray, n_pursuers: int | None = None, worlds: bool = False
    ) -> np.ndarray:
        """(2n,) -> (n, 2) commands, or with ``worlds`` (W, 2n) -> (W, n, 2)."""

    @abc.abstractmethod
    def commands_to_action(self, commands: np.ndarray) -> np.ndarray:
        """(n, 2) commands -> the flat float32 action that maps back to them (saturated first)."""

    @abc.abstractmethod
    def saturate(self, commands: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Commands clipped to the envelope."""

    @abc.abstractmethod
    def wheel_targets(self, commands: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
        """(m, 2) commands, saturated and scaled by the achieved-over-commanded ``scale``, as the
        (m, len(motors)) targets of the motors."""

    @abc.abstractmethod
    def body_speeds(self, wheel_speeds: np.ndarray) -> np.ndarray:
        """The motors' joint speeds -> the body speeds they drive at (the inverse map)."""

    @abc.abstractmethod
    def servo_settings(self, physics: PhysicsParams) -> ServoSettings:
        """The motors' MuJoCo settings under ``physics``."""

    # The twin's poses after holding achieved (saturated, scaled) body commands [v, ω]: eq. (1)'s
    # exact arc, the twin of any drive commanded in (v, ω); a subclass may override it.
    kinematic_step = staticmethod(arc_step)

    def achieved(self, commands: np.ndarray, scale: np.ndarray | None) -> np.ndarray:
        """What the vehicle does for ``commands``: saturated, times ``scale`` unless it is None."""
        out = self.saturate(commands)
        if scale is not None:
            out *= scale
        return out

    def calibratable_in(self, model: str) -> tuple[str, ...]:
        """The names of the calibratable parameters that act in ``model`` (``mujoco``/``twin``)."""
        return tuple(p.name for p in self.calibratable if model in p.models)


# The parameters a fit may move, with the boxes calibration searches (narrower than the
# PHYSICS_BOUNDS of config.py, which only keep MuJoCo in its working range).
DIFFERENTIAL_DRIVE_CALIBRATABLE = (
    CalibratableParameter("wheel_friction", 0.02, 3.0, True, ("mujoco",), "wheel-ground sliding"),
    CalibratableParameter(
        "wheel_rolling_friction", 1e-5, 1e-2, True, ("mujoco",), "rolling resistance length, m"
    ),
    CalibratableParameter("actuator_kv", 0.005, 2.0, True, ("mujoco",), "wheel servo gain"),
    CalibratableParameter(
        "wheel_torque_limit_nm", 0.005, 1.0, True, ("mujoco",), "wheel motor stall torque"
    ),
    CalibratableParameter("vehicle_mass_kg", 0.1, 5.0, True, ("mujoco",), "vehicle mass"),
    CalibratableParameter(
        "actuation_latency_s", 0.0, 0.25, False, ("mujoco", "twin"), "command-to-wheels delay"
    ),
    CalibratableParameter(
        "speed_scale", 0.5, 1.5, False, ("mujoco", "twin"), "achieved over commanded speed"
    ),
    CalibratableParameter(
        "yaw_rate_scale", 0.5, 1.5, False, ("mujoco", "twin"), "achieved over commanded turn rate"
    ),
)


class DifferentialDrive(VehicleDynamics):
    """Two driven wheels on one axle, velocity servos, eq. (1) as the twin.

    Body (v, ω) <-> wheel angular speeds (v ∓ ω·b/2)/r; an action maps to v = (a_v + 1)/2 ·
    (v_max − v_min) + v_min (−1 is the envelope's lowest speed) and ω = a_ω · ω_max.
    """

    action_size = 2
    command_size = 2
    motors = ("left_motor", "right_motor")
    calibratable = DIFFERENTIAL_DRIVE_CALIBRATABLE

    def __init__(self, spec: VehicleSpec) -> None:
        self.spec = spec
        self._low = np.array([spec.min_speed_mps, -spec.max_yaw_rate_radps])
        self._high = np.array([spec.max_speed_mps, spec.max_yaw_rate_radps])
        self._wheel_map = self._body_to_wheels(np.eye(2))  # linear in (v, ω)
        half_range = 0.5 * (spec.max_speed_mps - spec.min_speed_mps)
        # commands = clip(action) * scale + offset
        self._action_scale = np.array([half_range, spec.max_yaw_rate_radps])
        self._action_offset = np.array([spec.min_speed_mps + half_range, 0.0])

    def __repr__(self) -> str:
        return f"DifferentialDrive({self.spec!r})"

    def saturate(self, commands: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Clip (..., 2) [v, ω] to v ∈ [min, max], |ω| ≤ max yaw rate (into ``out`` if given)."""
        commands = np.asarray(commands, dtype=float)
        if out is None:
            out = np.empty_like(commands)
        spec = self.spec
        # np.clip's value, min(max(x, low), high), without its Python wrapper's cost.
        np.maximum(commands[..., 0], spec.min_speed_mps, out=out[..., 0])
        np.minimum(out[..., 0], spec.max_speed_mps, out=out[..., 0])
        np.maximum(commands[..., 1], -spec.max_yaw_rate_radps, out=out[..., 1])
        np.minimum(out[..., 1], spec.max_yaw_rate_radps, out=out[..., 1])
        return out

    def _body_to_wheels(self, commands: np.ndarray) -> np.ndarray:
        half_track = 0.5 * self.spec.track_m
        left = (commands[..., 0] - commands[..., 1] * half_track) / self.spec.wheel_radius_m
        right = (commands[..., 0] + commands[..., 1] * half_track) / self.spec.wheel_radius_m
        return np.stack([left, right], axis=-1)

    def wheel_speeds(self, commands: np.ndarray) -> np.ndarray:
        """(..., 2) [v, ω] -> (..., 2) [left, right] wheel angular speeds, rad/s (no clip)."""
        return self._body_to_wheels(np.asarray(commands, dtype=float))

    def wheel_targets(self, commands: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
        """(m, 2) [v, ω] clipped to the envelope, times ``scale`` (broadcast: [speed_scale,
        yaw_rate_scale] per vehicle; None leaves it, bit for bit), as (m, 2) [left, right] wheel
        speed targets in rad/s."""
        # saturate and the wheel map as two clips and one matrix product.
        clipped = np.minimum(np.maximum(commands, self._low), self._high)
        if scale is not None:
            clipped = clipped * scale
        return clipped @ self._wheel_map

    def body_speeds(self, wheel_speeds: np.ndarray) -> np.ndarray:
        """(..., 2) [left, right] wheel speeds in rad/s -> (..., 2) [v m/s, ω rad/s]."""
        wheel_speeds = np.asarray(wheel_speeds, dtype=float)
        rim_left = wheel_speeds[..., 0] * self.spec.wheel_radius_m
        rim_right = wheel_speeds[..., 1] * self.spec.wheel_radius_m
        return np.stack(
            [0.5 * (rim_left + rim_right), (rim_right - rim_left) / self.spec.track_m], axis=-1
        )

    def rim_speeds(self, commands: np.ndarray) -> np.ndarray:
        """(..., 2) [v, ω] -> the left/right wheel rims' speeds, m/s (wheel speed × radius)."""
        return self.wheel_speeds(commands) * self.spec.wheel_radius_m

    def servo_settings(self, physics: PhysicsParams) -> ServoSettings:
        """A velocity actuator: gain kv on ctrl, bias -kv on the joint velocity, ± the stall torque."""
        limit = physics.wheel_torque_limit_nm
        return ServoSettings(physics.actuator_kv, -physics.actuator_kv, (-limit, limit))

    def actions_to_commands(
        self, actions: np.ndarray, n_pursuers: int | None = None, worlds: bool = False
    ) -> np.ndarray:
        """Map a flat action of 2n values in [-1, 1] to (n, 2) [v, ω] commands ((W, 2n) -> (W, n,
        2) with ``worlds``; row w is bit for bit the single map of ``actions[w]``).

        v = (a_v + 1)/2 · (v_max − v_min) + v_min, ω = a_ω · ω_max; out-of-range values are clipped.
        The action must be numbers of exactly shape (2n,) (``n_pursuers`` when given, else any even
        length): nothing is broadcast or flattened, since a (2,) action meant for one pursuer, or a
        (n, 2) array, would otherwise drive the team without a word. NaN or inf raises ValueError
        naming the entry (and its world); so do booleans (True is not a speed).
        """
        name = "actions" if worlds else "action"
        try:
            raw = np.asarray(actions)
        except (ValueError, TypeError) as err:  # a ragged list: numpy's message names no action
            raise ValueError(
                f"{name} must be an array of numbers, got {actions!r:.60} ({err})"
            ) from None
        if raw.dtype.kind not in "iuf":  # a bool array would drive at True = 1, False = 0
            raise ValueError(f"{name} must be numbers, got an array of {raw.dtype}")
        length = raw.shape[-1] if raw.ndim else 0
        bad_length = length % 2 or (n_pursuers is not None and length != 2 * n_pursuers)
        if raw.ndim != (2 if worlds else 1) or bad_length:
            expected = "(W, 2n)" if worlds else "(2n,)"
            if n_pursuers is not None:
                expected = f"({'W, ' if worlds else ''}{2 * n_pursuers}{'' if worlds else ','})"
            raise ValueError(
                f"{name} must have shape {expected} (v, ω per pursuer, pursuer by pursuer), "
                f"got shape {raw.shape}"
            )
        action = raw.astype(float, copy=False)
        if not np.isfinite(action).all():
            index = np.argwhere(~np.isfinite(action))[0]
            i = int(index[-1])
            where = f"world {int(index[0])}, " if worlds else ""
            raise ValueError(
                f"{name}{list(index.tolist())} ({where}pursuer {i // 2} "
                f"{'v' if i % 2 == 0 else 'ω'}) is {action[tuple(index)]}: actions must be finite"
            )
        # np.minimum/np.maximum: np.clip's Python wrapper costs more than the work on a few values.
        clipped = np.minimum(np.maximum(action, -1.0), 1.0)
        return (
            clipped.reshape(*clipped.shape[:-1], -1, 2) * self._action_scale + self._action_offset
        )

    def commands_to_action(self, commands: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`actions_to_commands` (commands are saturated first)."""
        cmd = self.saturate(commands)
        spec = self.spec
        a_v = (
            2.0 * (cmd[:, 0] - spec.min_speed_mps) / (spec.max_speed_mps - spec.min_speed_mps) - 1.0
        )
        return (
            np.stack([a_v, cmd[:, 1] / spec.max_yaw_rate_radps], axis=1)
            .reshape(-1)
            .astype(np.float32)
        )


@functools.cache
def vehicle_dynamics(spec: VehicleSpec | None = None) -> DifferentialDrive:
    """The dynamics of vehicles of ``spec`` (the paper's UGV if None): one object per spec."""
    return DifferentialDrive(spec if spec is not None else VehicleSpec())


def command_scale(physics: Sequence[PhysicsParams]) -> np.ndarray | None:
    """(m, 2) [speed_scale, yaw_rate_scale] of each vehicle's physics, None where all are 1 (so
    that nominal physics runs the very same operations as before the scales existed)."""
    scale = np.array([[p.speed_scale, p.yaw_rate_scale] for p in physics], dtype=float)
    return None if (scale == 1.0).all() else scale
