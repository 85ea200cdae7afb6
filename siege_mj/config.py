"""Frozen configuration dataclasses and their strict TOML loading.

Every config is a frozen dataclass; a variant is ``dataclasses.replace(cfg, ...)``. Loading from a
mapping (TOML) rejects unknown keys and wrong types with a message that names the file, table and key.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import numbers
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


# Positions in logs and scenario files are bounded: beyond this the arena's distances overflow
# or lose every digit (a 1e300 m pose diverged MuJoCo); no arena comes near 1000 km.
COORDINATE_LIMIT_M = 1e6


class ConfigError(ValueError):
    """A configuration file or mapping is invalid; the message names the file, table and key."""


class UnknownOptionError(ConfigError, TypeError):
    """A keyword argument that names no task option. A TypeError as well, whose message says
    "unexpected keyword argument" as Python's own does: libraries that pass optional keywords to
    an env (TorchRL's ``GymEnv`` passes ``frameskip``) retry without them on that error."""


@dataclasses.dataclass(frozen=True)
class Bound:
    """The allowed range of one numeric field, with its unit and the reason for the range.

    Each config keeps a table of these next to its fields (``PHYSICS_BOUNDS``, ...); its
    ``__post_init__`` checks every field against it (:func:`check_fields`), so a file, a keyword
    override and a direct construction meet the same rule.
    """

    low: float
    high: float
    why: str
    unit: str = ""
    low_open: bool = False  # the low end itself is excluded
    high_open: bool = False

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the range (NaN never does)."""
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return bool(above and below)

    def describe(self) -> str:
        """``[0.0001, 0.02] s``."""
        left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
        text = f"{left}{self.low:g}, {self.high:g}{right}"
        return f"{text} {self.unit}" if self.unit else text

    def check(self, name: str, value: float) -> None:
        """Raise :class:`ConfigError` naming ``name`` and the range unless ``value`` is in it."""
        if not self.contains(value):
            raise ConfigError(f"{name} must be in {self.describe()} ({self.why}), got {value!r}")


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def check_fields(obj: Any, table: str, bounds: dict[str, Bound]) -> None:
    """Check every field of the dataclass ``obj`` against its annotation, and the fields named in
    ``bounds`` (numbers, or [low, high] pairs of numbers) against their range.

    Errors name ``table.field``; :func:`from_mapping` adds the file and table in front.
    """
    hints = _hints(type(obj))
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if not _accepts(hints[field.name], value):
            raise ConfigError(
                f"{table}.{field.name}: expected {_type_name(hints[field.name])}, got {value!r}"
            )
    for name, bound in bounds.items():
        value = getattr(obj, name)
        for item in value if isinstance(value, tuple) else (value,):
            bound.check(f"{table}.{name}", item)


def _type_name(annotation: Any) -> str:
    return annotation.__name__ if isinstance(annotation, type) else str(annotation)


def check_choice(table: str, name: str, value: object, choices: tuple[object, ...]) -> None:
    """Raise :class:`ConfigError` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ConfigError(f"{table}.{name} must be one of {choices}, got {value!r}")


def check_component_name(table: str, name: str, value: object, component: str) -> None:
    """Raise :class:`ConfigError` unless ``value`` can name a registered component (an
    identifier); whether one is registered under it is checked as a task is built
    (``siege_mj.task.components``), since the registries live above this module."""
    if not (isinstance(value, str) and value.isidentifier()):
        raise ConfigError(
            f"{table}.{name} must be the name of a registered {component}, got {value!r}"
        )


def _length(high: float, why: str) -> Bound:
    """A length in (0, high] m."""
    return Bound(0.0, high, why, "m", low_open=True)


MANY = 10**12  # the upper bound of step counts: no run comes near it, a typo's 1e300 does

_SMALL_UGV = "a small UGV: the arena, capture band and collision distance are sized for it"
VEHICLE_BOUNDS = {
    **{
        name: _length(2.0, _SMALL_UGV)
        for name in (
            "chassis_length_m",
            "chassis_width_m",
            "chassis_height_m",
            "wheel_radius_m",
            "track_m",
            "wheel_width_m",
            "caster_radius_m",
        )
    },
    "wheel_mass_kg": Bound(0.0, 50.0, _SMALL_UGV, "kg", low_open=True),
    "min_speed_mps": Bound(-10.0, 10.0, "a ground robot's speed", "m/s"),
    "max_speed_mps": Bound(0.0, 10.0, "a ground robot's speed", "m/s", low_open=True),
    "max_yaw_rate_radps": Bound(0.0, 50.0, "a ground robot's turn rate", "rad/s", low_open=True),
}


# Keywords only: the fields are many look-alike floats, and new ones join among their kin.
@dataclasses.dataclass(frozen=True, kw_only=True)
class VehicleSpec:
    """Geometry, wheel mass and command envelope of one UGV; the paper's robot by default (Table 3,
    section 3.1).

    The single source of the vehicle's geometry: ``siege_mj/sim/scene.py`` writes it into the MJCF
    of ``assets/mjcf/ugv.xml`` (which holds structure only) at build time. The vehicle's total mass
    is ``PhysicsParams.vehicle_mass_kg``: it is calibrated and randomized with the other physics.
    """

    chassis_length_m: float = 0.11975
    chassis_width_m: float = 0.10501
    chassis_height_m: float = 0.07907
    wheel_radius_m: float = 0.03025
    track_m: float = 0.08467  # between the two wheel contact centres (the paper's "wheelbase")
    wheel_width_m: float = 0.02  # visual only: the wheel contact is a sphere (ugv.xml says why)
    wheel_mass_kg: float = 0.03  # each wheel; the chassis gets the rest of vehicle_mass_kg
    # Two frictionless ball casters, front and rear; the chassis bottom sits at their centres.
    caster_radius_m: float = 0.008
    min_speed_mps: float = 0.0
    max_speed_mps: float = 0.5
    max_yaw_rate_radps: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self, "vehicle", VEHICLE_BOUNDS)
        if not self.min_speed_mps < self.max_speed_mps:
            raise ConfigError(
                "vehicle.min_speed_mps must be < vehicle.max_speed_mps "
                f"({self.max_speed_mps!r}), got {self.min_speed_mps!r}"
            )

    @property
    def footprint_radius_m(self) -> float:
        """The radius of the smallest circle about the vehicle's centre that holds it seen from
        above: the chassis' corners, the wheels' contact spheres and their visual width. Two
        vehicles whose centres are closer than twice this may overlap (scenarios check starts)."""
        chassis = math.hypot(0.5 * self.chassis_length_m, 0.5 * self.chassis_width_m)
        spheres = 0.5 * self.track_m + self.wheel_radius_m
        wheels = math.hypot(self.wheel_radius_m, 0.5 * (self.track_m + self.wheel_width_m))
        return max(chassis, spheres, wheels)

    @property
    def wheels_mass_kg(self) -> float:
        """Mass of both wheels; the chassis carries the rest of ``PhysicsParams.vehicle_mass_kg``."""
        return 2 * self.wheel_mass_kg


# The simulators behind siege_mj.sim.factory.make_backend: contact physics and eq. (1).
# mujoco_warp: MuJoCo Warp (the [warp] extra), the same MJCF on NVIDIA GPUs or Warp's CPU device.
BACKENDS = ("mujoco", "kinematic", "mujoco_warp")
INTEGRATORS = ("euler", "implicit", "implicitfast", "rk4")
CONES = ("pyramidal", "elliptic")
# Named physics profiles (issue 29): the PhysicsParams fields each one fixes. "reference" fixes
# none: it is the physics of every shipped result. "fast" takes 10 substeps per 0.1 s control step
# instead of 20, skips the sensors, stops MuJoCo's Newton solver at a 1e-5 relative cost
# improvement instead of 1e-8, and models no rolling friction (wheel contacts of condim 4, sliding
# and torsional friction: 4 constraint rows each instead of 6); benchmarks/fast_profile.py
# measures what that keeps (results/physics/fast_profile.txt) and benchmarks/physics_levers.py
# what each setting costs (results/physics/physics_levers.txt).
PHYSICS_PROFILES: dict[str, dict[str, Any]] = {
    "reference": {},
    "fast": {
        "timestep_s": 0.01,
        "sensors": False,
        "solver_tolerance": 1e-5,
        "wheel_condim": 4,
        "wheel_rolling_friction": 0.0,
    },
}
# MuJoCo's condim of the wheel-floor contacts: 6 = sliding, torsional and rolling friction (the
# MJCF's), 4 = sliding and torsional, 3 = sliding only
WHEEL_CONDIMS = (3, 4, 6)


# Wide enough for every robot the benchmark models (calibrate.py's fit bounds lie inside), narrow
# enough that MuJoCo's solver and the velocity servos stay in their working range: beyond them the
# simulation diverges (1e300) or quietly does nothing (a 1e300 s timestep or latency).
PHYSICS_BOUNDS = {
    "wheel_friction": Bound(0.0, 10.0, "a sliding friction coefficient; rubber on concrete ~1"),
    "wheel_torsional_friction_m": Bound(0.0, 0.1, "a length below the wheel's size", "m"),
    "wheel_rolling_friction": Bound(0.0, 0.1, "a length below the wheel's size", "m"),
    "actuator_kv": Bound(0.0, 10.0, "the wheel servo's gain", "N*m*s/rad", low_open=True),
    "wheel_torque_limit_nm": Bound(
        0.0, 10.0, "a small gear motor's stall torque", "N*m", low_open=True
    ),
    "vehicle_mass_kg": Bound(0.0, 100.0, "a small UGV", "kg", low_open=True),
    "actuation_latency_s": Bound(0.0, 1.0, "a longer delay is a lost link, not latency", "s"),
    "speed_scale": Bound(0.1, 10.0, "the achieved over the commanded speed"),
    "yaw_rate_scale": Bound(0.1, 10.0, "the achieved over the commanded turn rate"),
    "timestep_s": Bound(1e-4, 0.02, "the wheel servos and contacts need small steps", "s"),
    "impratio": Bound(1.0, 100.0, "MuJoCo's friction-to-normal impedance ratio"),
    "noslip_iterations": Bound(0, 1000, "MuJoCo's no-slip solver iterations"),
    "solver_tolerance": Bound(0.0, 0.01, "MuJoCo's solver stopping rule; 0: no early stop"),
}


@dataclasses.dataclass(frozen=True)
class PhysicsParams:
    """Physics parameters users calibrate and randomize (docs/design.md section 2).

    The defaults equal the values written in the MJCF (which holds no masses); ``scene.build_model``
    applies every field at build time, so a field is the single source of its value.
    """

    wheel_friction: float = 1.0  # sliding friction coefficient, wheel-ground
    wheel_torsional_friction_m: float = 0.001  # torsional (spin) friction length
    wheel_rolling_friction: float = 0.0003  # rolling friction length, m
    # the wheel contacts' condim (WHEEL_CONDIMS): below 6 no rolling friction, below 4 no
    # torsional friction either, and their fields must then be 0
    wheel_condim: int = 6
    actuator_kv: float = 0.1  # wheel velocity-servo gain, N*m*s/rad
    wheel_torque_limit_nm: float = 0.1  # stall torque of an N20 6 V 1:100 gear motor
    vehicle_mass_kg: float = 0.5  # one vehicle, chassis + wheels
    actuation_latency_s: float = 0.0  # command -> wheels delay
    # Commanded -> achieved: the wheels are driven for speed_scale x the commanded forward speed
    # and yaw_rate_scale x the commanded turn rate (after the envelope's clip), as a real robot's
    # wheel radii, gearing and firmware make it fall short of or overshoot its commands.
    speed_scale: float = 1.0
    yaw_rate_scale: float = 1.0
    timestep_s: float = 0.005  # physics timestep: 20 substeps per 0.1 s control step
    integrator: str = "implicitfast"  # velocity servos are only stable with implicit(fast)
    cone: str = "elliptic"  # elliptic: isotropic friction, fewer constraint rows than pyramidal
    # impratio 10 costs 19% more per step (benchmarks/bench_physics.py) and moves no check of
    # benchmarks/physics_checks.py by more than 0.4 points; raise it to stiffen friction.
    impratio: float = 1.0
    noslip_iterations: int = 0
    # MuJoCo's option tolerance (its default): the constraint solver stops once an iteration improves
    # the cost by less than this, relative
    solver_tolerance: float = 1e-8
    # compute the MJCF's sensors each physics step; the task reads qpos and qvel, never them
    sensors: bool = True
    # a named set of the settings above (PHYSICS_PROFILES): "fast" trades fidelity for speed
    profile: str = "reference"

    def __post_init__(self) -> None:
        check_choice("physics", "profile", self.profile, tuple(PHYSICS_PROFILES))
        for name, value in PHYSICS_PROFILES[self.profile].items():
            current, default = getattr(self, name), self.__dataclass_fields__[name].default
            if current not in (value, default):
                raise ConfigError(
                    f"physics.{name} = {current!r}: profile {self.profile!r} sets it to "
                    f'{value!r}; leave it out, or set it with profile = "reference"'
                )
            object.__setattr__(self, name, value)
        check_fields(self, "physics", PHYSICS_BOUNDS)
        check_choice("physics", "integrator", self.integrator, INTEGRATORS)
        check_choice("physics", "cone", self.cone, CONES)
        check_choice("physics", "wheel_condim", self.wheel_condim, WHEEL_CONDIMS)
        for condim, name in ((6, "wheel_rolling_friction"), (4, "wheel_torsional_friction_m")):
            if self.wheel_condim < condim and getattr(self, name) != 0:
                raise ConfigError(
                    f"physics.{name} = {getattr(self, name)!r}: wheel_condim {self.wheel_condim} "
                    f"models no such friction; set it to 0, or wheel_condim to {condim}"
                )
        # That the mass exceeds the wheels' is checked where the vehicle is known too:
        # check_vehicle_mass (TaskConfig and the scene build call it).


def check_vehicle_mass(
    masses_kg: typing.Iterable[float], vehicle: VehicleSpec, key: str = "physics.vehicle_mass_kg"
) -> None:
    """Raise :class:`ConfigError` naming ``key`` unless every mass exceeds the vehicle's two wheels.

    The chassis gets the vehicle mass minus the wheels' (``siege_mj/sim/scene.py``), so it must stay
    positive.
    """
    for mass in masses_kg:
        if not mass > vehicle.wheels_mass_kg:
            raise ConfigError(
                f"{key} must exceed the two wheels' {vehicle.wheels_mass_kg!r} kg "
                f"(2 x vehicle.wheel_mass_kg), got {mass!r}"
            )


def _accepts(annotation: Any, value: Any) -> bool:
    """Whether a TOML value fits a dataclass field annotation (int is accepted for float)."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        return any(_accepts(arg, value) for arg in typing.get_args(annotation))
    if annotation is type(None):
        return value is None
    # numbers.*: numpy scalars count too (code computes config values with numpy)
    if annotation is float:
        return isinstance(value, numbers.Real) and not isinstance(value, bool)
    if annotation is int:
        return isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            return False
        args = typing.get_args(annotation)
        if len(args) == 2 and args[1] is Ellipsis:
            return all(_accepts(args[0], v) for v in value)
        return len(args) == len(value) and all(
            _accepts(a, v) for a, v in zip(args, value, strict=True)
        )
    if isinstance(annotation, type):
        return isinstance(value, annotation)
    return True


def from_mapping(cls: type[T], mapping: dict[str, Any], where: str) -> T:
    """Build the frozen dataclass ``cls`` from ``mapping``; ``where`` names the source in errors.

    Unknown keys and values of the wrong type raise :class:`ConfigError` naming ``where`` and the key.
    Nested dataclass fields are read from nested tables.
    """
    if not isinstance(mapping, dict):
        raise ConfigError(f"{where}: expected a table, got {type(mapping).__name__}")
    from_table = getattr(cls, "from_table", None)
    if from_table is not None:  # a table with its own reading (TrainConfig: flat, split by algo)
        return from_table(mapping, where)  # type: ignore[no-any-return]
    kwargs = _checked_kwargs(cls, mapping, where)
    try:
        return cls(**kwargs)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None


def _checked_kwargs(cls: type, mapping: dict[str, Any], where: str) -> dict[str, Any]:
    """The constructor keywords of ``mapping``: known keys of the right type, nested tables built."""
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(mapping) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r} (known keys: {', '.join(sorted(fields))})"
        )
    missing = [
        name
        for name, field in fields.items()
        if field.default is dataclasses.MISSING
        and field.default_factory is dataclasses.MISSING
        and name not in mapping
    ]
    if missing:  # the configs' fields all have defaults; the files' descriptions need some
        raise ConfigError(f"{where}: missing key {missing[0]!r}")
    kwargs: dict[str, Any] = {}
    for key, value in mapping.items():
        annotation = hints[key]
        if dataclasses.is_dataclass(annotation):
            kwargs[key] = from_mapping(annotation, value, f"{where}.{key}")  # type: ignore[arg-type]
            continue
        if not _accepts(annotation, value):
            raise ConfigError(f"{where}.{key}: expected {_type_name(annotation)}, got {value!r}")
        try:
            if annotation is float:
                value = float(value)
            elif typing.get_origin(annotation) is tuple:
                value = tuple(value)
        except OverflowError:  # an integer of hundreds of digits
            raise ConfigError(f"{where}.{key}: {str(value)[:20]}... is too large") from None
        kwargs[key] = value
    return kwargs


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file, turning syntax errors and missing files into :class:`ConfigError`."""
    path = Path(path)
    try:
        return tomllib.loads(read_utf8(path))
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}") from None


def read_utf8(path: str | Path) -> str:
    """The text of a UTF-8 file, with or without a BOM (spreadsheets and Windows editors write one).

    Other encodings raise :class:`ConfigError` naming the file: guessing one could misread values.
    """
    data = Path(path).read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte {err.start}: {err.reason}); save it as UTF-8"
        ) from None


@dataclasses.dataclass(frozen=True)
class FitQuality:
    """How well a ``siege-mj calibrate`` fit explains its log: the ``[calibration]`` table it writes
    beside ``[physics]`` (a record for the reader; the other commands use only the physics)."""

    log: str = ""
    params: tuple[str, ...] = ()  # the parameters fitted
    identified: tuple[str, ...] = ()  # of those, the ones the log pins down (written to [physics])
    not_identifiable: tuple[str, ...] = ()  # kept at their initial values
    vehicles: tuple[str, ...] = ()
    horizon_s: float = 0.0
    segments: int = 0
    noise_position_std_m: float = 0.0  # estimated from the log itself
    noise_yaw_std_rad: float = 0.0
    position_rmse_m: float = 0.0  # the fit's multiple-shooting residual
    noise_rmse_m: float = 0.0  # what the pose noise alone would leave
    fit_to_noise: float = 0.0  # position_rmse_m / noise_rmse_m
    heading_to_noise: float = 0.0  # heading RMSE / what the yaw noise alone leaves
    # Reference "noise": fit_to_noise or heading_to_noise above the calibrator's threshold;
    # "twin": the fitted model predicts worse than the nominal kinematic twin.
    poor_fit: bool = False
    poor_fit_accepted: bool = False  # written anyway, with --accept-poor-fit
    # How the fit was made and judged ("" in files written before they were recorded): the
    # residual ("aligned" or "open_loop"), the poor-fit verdict's reference ("noise" or "twin")
    # and the horizon of the segments it was judged on.
    objective: str = ""
    reference: str = ""
    judged_horizon_s: float = 0.0
    # The model fitted: "mujoco" or "kinematic" (the twin: only the parameters acting in it)
    backend: str = ""


@dataclasses.dataclass(frozen=True)
class ParamsFile:
    """A parameter file (``--params``): its ``[physics]`` table, its optional ``[vehicle]`` table,
    and the ``[calibration]`` record of the fit that wrote it, if any."""

    physics: PhysicsParams
    vehicle: VehicleSpec | None  # None: the file has no [vehicle] table, keep the task's vehicle
    calibration: FitQuality | None = None

    def apply(self, task: TaskConfig) -> TaskConfig:
        """``task`` with this file's physics and, when the file gives one, its vehicle."""
        if self.vehicle is None:
            return dataclasses.replace(task, physics=self.physics)
        return dataclasses.replace(task, physics=self.physics, vehicle=self.vehicle)


def load_params_file(path: str | Path) -> ParamsFile:
    """Read the ``[physics]`` and ``[vehicle]`` tables of a TOML file (both optional; every key
    optional, unknown tables and keys rejected; a missing ``[physics]`` means the defaults)."""
    data = read_toml(path)
    unknown = sorted(set(data) - {"physics", "vehicle", "calibration"})
    if unknown:
        raise ConfigError(
            f"{path}: unknown table {unknown[0]!r} (expected [physics], [vehicle] and "
            "[calibration])"
        )
    calibration = None
    if "calibration" in data:
        calibration = from_mapping(FitQuality, data["calibration"], f"{path}: [calibration]")
    physics = from_mapping(PhysicsParams, data.get("physics", {}), f"{path}: [physics]")
    vehicle = None
    if "vehicle" in data:
        vehicle = from_mapping(VehicleSpec, data["vehicle"], f"{path}: [vehicle]")
    try:
        check_vehicle_mass([physics.vehicle_mass_kg], vehicle or VehicleSpec())
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    return ParamsFile(physics, vehicle, calibration)


def load_physics_params(path: str | Path) -> PhysicsParams:
    """The ``[physics]`` table of a parameter file (see :func:`load_params_file`, which also returns
    its ``[vehicle]`` table)."""
    return load_params_file(path).physics


def physics_to_toml(
    params: PhysicsParams,
    vehicle: VehicleSpec | None = None,
    calibration: FitQuality | None = None,
) -> str:
    """Serialize ``params`` as a ``[physics]`` TOML table, and ``vehicle`` and ``calibration`` (if
    given) as ``[vehicle]`` and ``[calibration]`` tables, that :func:`load_params_file` reads back."""
    tables: dict[str, Any] = {"physics": params}
    if vehicle is not None:
        tables["vehicle"] = vehicle
    if calibration is not None:
        tables["calibration"] = calibration
    return to_toml(tables)


CAPTURE_BOUNDS = {
    "d_min_m": Bound(0.0, 10.0, "a distance from the target within the arena", "m"),
    "d_max_m": _length(10.0, "a distance from the target within the arena"),
    "angle_tol_deg": Bound(0.0, 180.0, "a tolerance on angles between neighbours", "deg"),
    "hold_steps": Bound(1, 100_000, "control steps of an episode"),
}


@dataclasses.dataclass(frozen=True)
class CaptureConfig:
    """Capture condition, eq. (2): every pursuer in the band, neighbour angles 360°/n ± tolerance."""

    d_min_m: float = 0.232
    d_max_m: float = 0.3
    angle_tol_deg: float = 10.0
    hold_steps: int = 1  # consecutive control steps the condition must hold

    def __post_init__(self) -> None:
        check_fields(self, "capture", CAPTURE_BOUNDS)
        if not self.d_min_m < self.d_max_m:
            raise ConfigError(
                f"capture needs d_min_m < d_max_m, got {self.d_min_m}, {self.d_max_m}"
            )


EVADER_BOUNDS = {
    "cruise_speed_mps": Bound(0.0, 0.5, "below the pursuers' 0.5 m/s", "m/s"),
    "evade_speed_mps": Bound(0.0, 0.5, "below the pursuers' 0.5 m/s", "m/s"),
    "detection_radius_m": Bound(0.0, 100.0, "a distance within the arena", "m"),
    "endpoint_distance_m": _length(100.0, "a distance within the arena"),
    "endpoint_reached_m": _length(10.0, "a distance within the arena"),
    "goal_weight": Bound(0.0, 1e3, "a finite weight"),
    "flee_weight": Bound(0.0, 1e3, "a finite weight"),
    "heading_gain": Bound(0.0, 1e3, "a finite gain", "1/s", low_open=True),
    "max_yaw_rate_radps": Bound(0.0, 50.0, "a ground robot's turn rate", "rad/s", low_open=True),
}


@dataclasses.dataclass(frozen=True)
class EvaderConfig:
    """The target's escape strategy (paper section 2.2) and its parameters.

    Defaults (docs/design.md section 1): cruise 0.15 m/s toward an endpoint 2.5 m from the start on the side
    away from the pursuers; within 0.5 m of a pursuer it flees at up to 0.3 m/s. Both stay below the
    pursuers' 0.5 m/s (V_T < V_i); a slower evader makes the task trivial.
    """

    strategy: str = (
        "paper"  # a registered evader (siege_mj/task/evaders), checked as a task is built
    )
    cruise_speed_mps: float = 0.15
    evade_speed_mps: float = 0.3
    detection_radius_m: float = 0.5  # the paper's 0.5 m
    endpoint_distance_m: float = 2.5
    endpoint_reached_m: float = 0.1  # within this of the endpoint = escaped
    goal_weight: float = 1.0  # pull toward the endpoint while evading
    flee_weight: float = 1.0  # push away from each close pursuer, scaled by closeness
    heading_gain: float = 2.0  # ω = gain · heading error, clipped to the yaw-rate limit
    max_yaw_rate_radps: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self, "evader", EVADER_BOUNDS)
        check_component_name("evader", "strategy", self.strategy, "evader")
        if not self.endpoint_reached_m < self.endpoint_distance_m:
            # otherwise the target starts within reach of its endpoint: "escaped" at step 1
            raise ConfigError(
                "evader.endpoint_reached_m must be < evader.endpoint_distance_m "
                f"({self.endpoint_distance_m!r}), got {self.endpoint_reached_m!r}"
            )
        if not 0 <= self.cruise_speed_mps <= self.evade_speed_mps < 0.5:
            raise ConfigError(
                "evader speeds need 0 <= cruise_speed_mps <= evade_speed_mps < 0.5 (V_T < V_i); "
                f"got {self.cruise_speed_mps}, {self.evade_speed_mps}"
            )


ANGLE_UNITS = ("radians", "degrees")
# Who of a team bears the collision penalty in the per-agent rewards (docs/decisions.md).
COLLISION_CREDITS = ("team", "involved")


# A NaN or infinite weight makes every return NaN or infinite: learning stops without an error.
_FINITE = Bound(-1e6, 1e6, "a finite reward weight")
REWARD_BOUNDS = {
    **dict.fromkeys(
        (
            "distance_weight",
            "angle_weight",
            "capture_reward",
            "collision_penalty",
            "too_far_penalty",
            "time_penalty",
        ),
        _FINITE,
    ),
    "shaping_gamma": Bound(0.0, 1.0, "a discount factor", low_open=True),
}


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """Reward (eqs. 13-18, typos fixed as in docs/design.md) as weights on named terms.

    ``paper``: Re = 0.6 Σ R_Pi + 0.4 Σ R_angle_i + R_circle + P_collision + P_longdistance − 0.1.
    ``shaped``: the paper's dense terms as a potential Φ, reward γΦ(s') − Φ(s) plus the sparse terms,
    so that ending an episode early is never attractive (docs/design.md, "Two traps").
    ``traditional``: −Σ d_Pi per step, +30 on capture, −10 on collision or too far (our definition).

    ``collision_credit`` splits the collision penalty in the per-agent rewards (PettingZoo, the
    team algorithms): ``team`` puts it in the cooperative term that every pursuer receives;
    ``involved`` shares it in equal parts among the pursuers within the collision distance of a
    teammate or the target, in their individual terms. The single-agent reward is the same either
    way.
    """

    kind: str = "paper"  # a registered reward (siege_mj/task/rewards), checked as a task is built
    angle_unit: str = "radians"
    distance_weight: float = 0.6
    angle_weight: float = 0.4
    capture_reward: float = 30.0
    collision_penalty: float = -10.0
    too_far_penalty: float = -10.0
    time_penalty: float = -0.1
    shaping_gamma: float = 0.99
    collision_credit: str = "team"

    def __post_init__(self) -> None:
        check_fields(self, "reward", REWARD_BOUNDS)
        check_component_name("reward", "kind", self.kind, "reward")
        check_choice("reward", "angle_unit", self.angle_unit, ANGLE_UNITS)
        check_choice("reward", "collision_credit", self.collision_credit, COLLISION_CREDITS)


RANDOMIZATION_BOUNDS = {
    **{
        name: PHYSICS_BOUNDS[name]
        for name in (
            "wheel_friction",
            "wheel_rolling_friction",
            "actuator_kv",
            "wheel_torque_limit_nm",
            "vehicle_mass_kg",
            "actuation_latency_s",
        )
    },
    "position_noise_m": Bound(0.0, 1.0, "a positioning system's error", "m"),
    "yaw_noise_rad": Bound(0.0, math.pi, "a heading error", "rad"),
}


@dataclasses.dataclass(frozen=True)
class RandomizationConfig:
    """Per-episode domain randomization (sim-to-real), drawn from its own seeded generator.

    Each vehicle gets its own draw of the physical parameters (robots differ); the latency is one
    draw per episode. Ranges are [low, high], uniform (log-uniform for the rolling friction).
    Pose measurement noise is added to what policies and controllers observe, never to the state
    that decides capture, collisions or the reward.
    """

    enabled: bool = False
    wheel_friction: tuple[float, float] = (0.3, 1.2)
    wheel_rolling_friction: tuple[float, float] = (1e-4, 1e-3)
    actuator_kv: tuple[float, float] = (0.05, 0.2)
    wheel_torque_limit_nm: tuple[float, float] = (0.07, 0.13)
    vehicle_mass_kg: tuple[float, float] = (0.4, 0.65)
    actuation_latency_s: tuple[float, float] = (0.0, 0.05)
    position_noise_m: float = 0.005  # std of the measured x, y (a motion-capture/camera system)
    yaw_noise_rad: float = 0.01

    def __post_init__(self) -> None:
        # A drawn value must be a valid PhysicsParams value, so the ranges are its ranges.
        check_fields(self, "randomization", RANDOMIZATION_BOUNDS)
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, tuple) and not value[0] <= value[1]:
                raise ConfigError(
                    f"randomization.{field.name} must be [low, high] with low <= high, got {value}"
                )


TASK_BOUNDS = {
    # at n = 3 the paper's layout; beyond a few dozen the arena holds no collision-free start
    "n_pursuers": Bound(3, 32, "pursuers of one group"),
    # 0.01 s is 100 Hz control; a finer step leaves an episode of max_steps without motion, and
    # beyond 1 s a held command spans a whole manoeuvre
    "control_dt_s": Bound(0.01, 1.0, "a control period from 100 Hz to 1 Hz", "s"),
    "max_steps": Bound(1, 1_000_000, "control steps of an episode"),
    "collision_distance_m": _length(10.0, "a distance between vehicle centres"),
    "too_far_distance_m": _length(1000.0, "a distance between vehicle centres"),
}


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """One siege task: vehicles, episode, termination distances, evader, reward and observation."""

    n_pursuers: int = 3
    control_dt_s: float = 0.1
    max_steps: int = 300  # 300 control steps of 0.1 s = the paper's 30 s round
    collision_distance_m: float = 0.232
    too_far_distance_m: float = 2.0
    scenarios: str = "random"  # "paper", "random", "wide" or a path to a JSON scenario file
    # Give the pursuers the start slots in a random order per episode (seeded by the episode), so
    # that pursuer i is not always near slot i and shared-parameter agents are interchangeable.
    shuffle_pursuers: bool = False
    observation: str = "paper"  # a registered observation (siege_mj/task/observations)
    capture: CaptureConfig = CaptureConfig()
    evader: EvaderConfig = EvaderConfig()
    reward: RewardConfig = RewardConfig()
    physics: PhysicsParams = PhysicsParams()
    randomization: RandomizationConfig = RandomizationConfig()
    vehicle: VehicleSpec = VehicleSpec()  # every vehicle of the scene: pursuers and target

    def __post_init__(self) -> None:
        check_fields(self, "task", TASK_BOUNDS)
        check_component_name("task", "observation", self.observation, "observation")
        check_vehicle_mass([self.physics.vehicle_mass_kg], self.vehicle)
        if self.randomization.enabled:
            check_vehicle_mass(
                self.randomization.vehicle_mass_kg[:1],
                self.vehicle,
                "randomization.vehicle_mass_kg",
            )
            rolling = self.randomization.wheel_rolling_friction
            if self.physics.wheel_condim < 6 and tuple(rolling) != (0.0, 0.0):
                raise ConfigError(
                    f"randomization.wheel_rolling_friction = {list(rolling)}: physics.wheel_condim "
                    f"{self.physics.wheel_condim} (the fast profile's) models no rolling friction; "
                    "set it to [0, 0], or use the reference profile"
                )
        # Whole substeps: every control step then runs the same physics, and the kinematic twin's
        # step equals the MuJoCo one (a fractional remainder would alternate between step counts).
        substeps = self.control_dt_s / self.physics.timestep_s
        if abs(substeps - round(substeps)) > 1e-6 * substeps:
            raise ConfigError(
                f"task.control_dt_s must be a whole multiple of physics.timestep_s "
                f"({self.physics.timestep_s!r} s), got {self.control_dt_s!r} s"
            )


def load_task_config(path: str | Path) -> TaskConfig:
    """Read a TaskConfig from the ``[task]`` table of a TOML file (sub-tables capture, evader, ...)."""
    data = read_toml(path)
    unknown = sorted(set(data) - {"task"})
    if unknown:
        raise ConfigError(f"{path}: unknown table {unknown[0]!r} (expected [task])")
    return from_mapping(TaskConfig, data.get("task", {}), f"{path}: [task]")


def task_overrides(task: TaskConfig, overrides: dict[str, Any]) -> TaskConfig:
    """``task`` with top-level fields replaced; nested configs may be given as dicts of their fields.

    As strict as a TOML file: unknown keys, wrong types and values out of range raise
    :class:`ConfigError` naming the key (``gym.make(..., reward={"kind": "shaped"})``).
    """
    if not isinstance(overrides, dict):
        raise ConfigError(f"task options: expected a dict, got {type(overrides).__name__}")
    fields = {f.name for f in dataclasses.fields(task)}
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if key not in fields:
            raise UnknownOptionError(
                f"unknown task option {key!r} (unexpected keyword argument {key!r}; known: "
                f"{', '.join(sorted(fields))})"
            )
        current = getattr(task, key)
        if dataclasses.is_dataclass(current) and not isinstance(value, type(current)):
            if not isinstance(value, dict):
                raise ConfigError(
                    f"task option {key!r}: expected a dict of {type(current).__name__} fields "
                    f"or a {type(current).__name__}, got {value!r}"
                )
            kwargs = _checked_kwargs(type(current), value, f"task option {key!r}")
            try:
                value = dataclasses.replace(current, **kwargs)
            except ConfigError as err:
                raise ConfigError(f"task option {key!r}: {err}") from None
        changes[key] = value
    try:
        return dataclasses.replace(task, **changes)
    except ConfigError as err:
        raise ConfigError(f"task options: {err}") from None


_STEPS = Bound(0, MANY, "environment steps")
_AT_LEAST_ONE = Bound(1, MANY, "a count >= 1")


@dataclasses.dataclass(frozen=True)
class AlgorithmConfig:
    """Base of an algorithm's own ``[train]`` settings: each algorithm module declares a frozen
    subclass with its fields and their ``BOUNDS`` (``siege_mj/algorithms/``), and registers it
    under its name (:data:`ALGORITHM_CONFIGS`); :class:`TrainConfig` holds one as ``hp``.
    Bounds are collected along the class's bases, so a shared group declares its own once."""

    BOUNDS: typing.ClassVar[dict[str, Bound]] = {}

    def __post_init__(self) -> None:
        bounds: dict[str, Bound] = {}
        for cls in reversed(type(self).__mro__):
            bounds.update(vars(cls).get("BOUNDS", {}))
        check_fields(self, "train", bounds)
        self.check()

    def check(self) -> None:
        """Rules beyond types and bounds; a group that has some overrides this and calls super."""


# Filled by siege_mj.algorithms.register: an algorithm's name -> its AlgorithmConfig subclass (the
# config layer never imports the algorithms, which sit above it).
ALGORITHM_CONFIGS: dict[str, type[AlgorithmConfig]] = {}


def algorithm_config_class(algo: str) -> type[AlgorithmConfig]:
    """The registered config class of ``algo``; a :class:`ConfigError` on ``train.algo`` lists
    the registered names."""
    try:
        return ALGORITHM_CONFIGS[algo]
    except KeyError:
        known = ", ".join(ALGORITHM_CONFIGS) or "none (import siege_mj.algorithms first)"
        raise ConfigError(
            f"train.algo: unknown algorithm {algo!r}: expected one of {known}"
        ) from None


RUN_BOUNDS = {
    "total_steps": _AT_LEAST_ONE,
    "n_envs": Bound(1, 1024, "parallel environments"),
    # eval_every_steps <= 0 used to evaluate after every step
    "eval_every_steps": _AT_LEAST_ONE,
    "eval_episodes": Bound(1, 1_000_000, "episodes per evaluation"),
    "eval_seed": Bound(0, 2**63 - 1, "numpy seeds are >= 0"),
    "checkpoint_every_steps": _AT_LEAST_ONE,
    "torch_threads": Bound(1, 1024, "CPU threads"),
}


@dataclasses.dataclass(frozen=True, init=False)
class TrainConfig:
    """A training run (the ``[train]`` table; the task is the ``[task]`` table): the settings
    every run loop shares, and ``hp``, the algorithm's own (its module's ``Config``).

    It reads and builds like the flat ``[train]`` table: ``TrainConfig(algo="sac",
    buffer_size=10_000)``, ``dataclasses.replace(train, batch_size=64)`` and ``train.batch_size``
    all reach ``hp``; a setting the algorithm does not take is an error naming it and the
    algorithm's keys. A setting another algorithm takes is accepted, and dropped, at its default
    there: every ``config.toml`` written while one table held all settings lists them all
    (docs/decisions.md, "Algorithms own their settings").
    """

    algo: str = "attn_sac"
    total_steps: int = 300_000
    backend: str = "mujoco"
    n_envs: int = 1  # > 1: one SiegeVecEnv of batched worlds (1: a single env, the shipped runs)
    eval_every_steps: int = 20_000
    eval_episodes: int = 50
    eval_seed: int = 1_000_000
    checkpoint_every_steps: int = 10_000
    torch_threads: int = 1
    hp: AlgorithmConfig | None = None  # set by __init__: the algorithm's config, never None

    def __init__(self, hp: AlgorithmConfig | None = None, **settings: Any) -> None:
        for name in self.run_fields():
            default = self.__dataclass_fields__[name].default
            object.__setattr__(self, name, settings.pop(name, default))
        if not isinstance(self.algo, str):
            raise ConfigError(f"train.algo: expected str, got {self.algo!r}")
        config_class = algorithm_config_class(self.algo)
        if hp is not None and type(hp) is not config_class:  # a new algo: carry what it takes
            carried = {f.name: getattr(hp, f.name) for f in dataclasses.fields(hp)}
            settings, hp = {**carried, **settings}, None
        own = {f.name for f in dataclasses.fields(config_class)}
        for key in sorted(set(settings) - own):
            if not _default_elsewhere(key, settings.pop(key)):
                raise UnknownOptionError(
                    f"train.{key}: {self.algo} does not take it (unexpected keyword argument "
                    f"{key!r}; its keys: {', '.join((*self.run_fields(), *sorted(own)))})"
                )
        if hp is None:
            hp = config_class(**settings)
        elif settings:
            hp = dataclasses.replace(hp, **settings)
        object.__setattr__(self, "hp", hp)
        check_fields(self, "train", RUN_BOUNDS)
        check_choice("train", "backend", self.backend, BACKENDS)

    def __getattr__(self, name: str) -> Any:
        # train.batch_size is train.hp.batch_size, where the algorithm takes it (called only when
        # normal lookup fails)
        hp = self.__dict__.get("hp")
        if name.startswith("__") or hp is None:
            raise AttributeError(name)
        if name in {f.name for f in dataclasses.fields(hp)}:
            return getattr(hp, name)
        raise AttributeError(f"{self.algo} takes no [train] setting {name!r}")

    @classmethod
    def run_fields(cls) -> tuple[str, ...]:
        """The keys every algorithm's ``[train]`` takes (the run's own)."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.name != "hp")

    @classmethod
    def from_table(cls, mapping: dict[str, Any], where: str = "[train]") -> TrainConfig:
        """A run from a flat ``[train]`` table (types checked as every config file's are)."""
        run = {k: v for k, v in mapping.items() if k in cls.run_fields()}
        kwargs = _checked_kwargs(cls, run, where)
        algo = kwargs.get("algo", cls.algo)
        try:
            own = {f.name for f in dataclasses.fields(algorithm_config_class(algo))}
            rest = {k: v for k, v in mapping.items() if k not in run}
            kwargs |= _checked_kwargs(
                algorithm_config_class(algo), {k: v for k, v in rest.items() if k in own}, where
            )
            foreign = {k: tuple(v) if isinstance(v, list) else v for k, v in rest.items()}
            return cls(**kwargs, **{k: v for k, v in foreign.items() if k not in own})
        except ConfigError as err:
            raise ConfigError(f"{where}: {err}") from None

    def flat(self) -> dict[str, Any]:
        """The flat ``[train]`` table: the run's fields, then the algorithm's."""
        table = {name: getattr(self, name) for name in self.run_fields()}
        table.update((f.name, getattr(self.hp, f.name)) for f in dataclasses.fields(self.hp))
        return table


def _default_elsewhere(key: str, value: Any) -> bool:
    """Whether ``key`` is a setting of a registered algorithm that has ``value`` by default
    (what a config.toml of the one-table days carries for the settings its algorithm ignored)."""
    return any(
        field.name == key and field.default == value
        for config_class in ALGORITHM_CONFIGS.values()
        for field in dataclasses.fields(config_class)
    )


def load_train_config(path: str | Path) -> tuple[TrainConfig, TaskConfig]:
    """Read ``[train]`` and ``[task]`` from a TOML file (unknown tables or keys are errors)."""
    data = read_toml(path)
    unknown = sorted(set(data) - {"train", "task"})
    if unknown:
        raise ConfigError(f"{path}: unknown table {unknown[0]!r} (expected [train] and [task])")
    train = from_mapping(TrainConfig, data.get("train", {}), f"{path}: [train]")
    task = from_mapping(TaskConfig, data.get("task", {}), f"{path}: [task]")
    try:
        check_train_task(train, task)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    return train, task


def check_train_task(train: TrainConfig, task: TaskConfig) -> None:
    """What ``[train]`` needs of ``[task]``: a safety layer that keeps more than the collision
    distance (whether the starts hold ``team_sizes`` is the start distribution's to say:
    ``siege_mj.task.scenarios.check_team_sizes``)."""
    keep = getattr(train.hp, "safety_keep_distance_m", 0.0)
    if keep and keep <= task.collision_distance_m:
        raise ConfigError(
            f"train.safety_keep_distance_m = {keep} must exceed task.collision_distance_m = "
            f"{task.collision_distance_m}: the layer keeps pursuers that far apart"
        )


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def _toml_table(name: str, obj: Any) -> list[str]:
    lines = [f"[{name}]"]
    nested = []
    items = (
        obj.items()
        if isinstance(obj, dict)
        else ((field.name, getattr(obj, field.name)) for field in dataclasses.fields(obj))
    )
    for key, value in items:
        if dataclasses.is_dataclass(value):
            nested.append((f"{name}.{key}", value))
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    for sub_name, sub in nested:
        lines += ["", *_toml_table(sub_name, sub)]
    return lines


def to_toml(tables: dict[str, Any]) -> str:
    """Frozen configs (or flat dicts of values) as TOML tables (``{"physics": params}`` ->
    ``[physics]``), nested configs as sub-tables; the loaders of this module read the text back to equal configs."""
    blocks = ["\n".join(_toml_table(name, obj)) for name, obj in tables.items()]
    return "\n\n".join(blocks) + "\n"


def config_to_toml(train: TrainConfig, task: TaskConfig) -> str:
    """The resolved training configuration as TOML that :func:`load_train_config` reads back."""
    return to_toml({"train": train.flat(), "task": task})
