"""Frozen configuration dataclasses and their strict TOML loading.

Every config is a frozen dataclass; a variant is ``dataclasses.replace(cfg, ...)``. Loading from a
mapping (TOML) rejects unknown keys and wrong types with a message that names the file, table and key.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration file or mapping is invalid; the message names the file, table and key."""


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
        positive = (
            "chassis_length_m",
            "chassis_width_m",
            "chassis_height_m",
            "wheel_radius_m",
            "track_m",
            "wheel_width_m",
            "wheel_mass_kg",
            "caster_radius_m",
            "max_speed_mps",
            "max_yaw_rate_radps",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"vehicle.{name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.min_speed_mps) and self.min_speed_mps < self.max_speed_mps):
            raise ConfigError(
                "vehicle.min_speed_mps must be a finite number < vehicle.max_speed_mps "
                f"({self.max_speed_mps!r}), got {self.min_speed_mps!r}"
            )

    @property
    def wheels_mass_kg(self) -> float:
        """Mass of both wheels; the chassis carries the rest of ``PhysicsParams.vehicle_mass_kg``."""
        return 2 * self.wheel_mass_kg


# The simulators behind siege_mj.sim.backends.make_backend: contact physics and eq. (1).
BACKENDS = ("mujoco", "kinematic")
INTEGRATORS = ("euler", "implicit", "implicitfast", "rk4")
CONES = ("pyramidal", "elliptic")


@dataclasses.dataclass(frozen=True)
class PhysicsParams:
    """Physics parameters users calibrate and randomize (docs/design.md section 2).

    The defaults equal the values written in the MJCF (which holds no masses); ``scene.build_model``
    applies every field at build time, so a field is the single source of its value.
    """

    wheel_friction: float = 1.0  # sliding friction coefficient, wheel-ground
    wheel_torsional_friction_m: float = 0.001  # torsional (spin) friction length
    wheel_rolling_friction: float = 0.0003  # rolling friction length, m
    actuator_kv: float = 0.1  # wheel velocity-servo gain, N*m*s/rad
    wheel_torque_limit_nm: float = 0.1  # stall torque of an N20 6 V 1:100 gear motor
    vehicle_mass_kg: float = 0.5  # one vehicle, chassis + wheels
    actuation_latency_s: float = 0.0  # command -> wheels delay
    timestep_s: float = 0.005  # physics timestep: 20 substeps per 0.1 s control step
    integrator: str = "implicitfast"  # velocity servos are only stable with implicit(fast)
    cone: str = "elliptic"  # elliptic: isotropic friction, fewer constraint rows than pyramidal
    # impratio 10 costs 19% more per step (benchmarks/bench_physics.py) and moves no check of
    # benchmarks/physics_checks.py by more than 0.4 points; raise it to stiffen friction.
    impratio: float = 1.0
    noslip_iterations: int = 0

    def __post_init__(self) -> None:
        positive = ("actuator_kv", "wheel_torque_limit_nm", "vehicle_mass_kg", "timestep_s")
        non_negative = (
            "wheel_friction",
            "wheel_torsional_friction_m",
            "wheel_rolling_friction",
            "actuation_latency_s",
            "noslip_iterations",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"physics.{name} must be a finite number > 0, got {value!r}")
        for name in non_negative:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"physics.{name} must be a finite number >= 0, got {value!r}")
        if self.impratio < 1:
            raise ConfigError(f"physics.impratio must be >= 1, got {self.impratio!r}")
        if self.integrator not in INTEGRATORS:
            raise ConfigError(
                f"physics.integrator must be one of {INTEGRATORS}, got {self.integrator!r}"
            )
        if self.cone not in CONES:
            raise ConfigError(f"physics.cone must be one of {CONES}, got {self.cone!r}")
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
    if annotation is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if origin is tuple:
        return isinstance(value, list | tuple)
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
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(mapping) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r} (known keys: {', '.join(sorted(fields))})"
        )
    kwargs: dict[str, Any] = {}
    for key, value in mapping.items():
        annotation = hints[key]
        if dataclasses.is_dataclass(annotation):
            kwargs[key] = from_mapping(annotation, value, f"{where}.{key}")  # type: ignore[arg-type]
            continue
        if not _accepts(annotation, value):
            raise ConfigError(f"{where}.{key}: expected {annotation}, got {value!r}")
        if annotation is float:
            value = float(value)
        elif typing.get_origin(annotation) is tuple:
            value = tuple(value)
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file, turning syntax errors and missing files into :class:`ConfigError`."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}") from None


@dataclasses.dataclass(frozen=True)
class ParamsFile:
    """A parameter file (``--params``): its ``[physics]`` table and its optional ``[vehicle]`` table."""

    physics: PhysicsParams
    vehicle: VehicleSpec | None  # None: the file has no [vehicle] table, keep the task's vehicle

    def apply(self, task: TaskConfig) -> TaskConfig:
        """``task`` with this file's physics and, when the file gives one, its vehicle."""
        if self.vehicle is None:
            return dataclasses.replace(task, physics=self.physics)
        return dataclasses.replace(task, physics=self.physics, vehicle=self.vehicle)


def load_params_file(path: str | Path) -> ParamsFile:
    """Read the ``[physics]`` and ``[vehicle]`` tables of a TOML file (both optional; every key
    optional, unknown tables and keys rejected; a missing ``[physics]`` means the defaults)."""
    data = read_toml(path)
    unknown = sorted(set(data) - {"physics", "vehicle"})
    if unknown:
        raise ConfigError(
            f"{path}: unknown table {unknown[0]!r} (expected [physics] and [vehicle])"
        )
    physics = from_mapping(PhysicsParams, data.get("physics", {}), f"{path}: [physics]")
    vehicle = None
    if "vehicle" in data:
        vehicle = from_mapping(VehicleSpec, data["vehicle"], f"{path}: [vehicle]")
    try:
        check_vehicle_mass([physics.vehicle_mass_kg], vehicle or VehicleSpec())
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    return ParamsFile(physics, vehicle)


def load_physics_params(path: str | Path) -> PhysicsParams:
    """The ``[physics]`` table of a parameter file (see :func:`load_params_file`, which also returns
    its ``[vehicle]`` table)."""
    return load_params_file(path).physics


def physics_to_toml(params: PhysicsParams, vehicle: VehicleSpec | None = None) -> str:
    """Serialize ``params`` as a ``[physics]`` TOML table, and ``vehicle`` (if given) as a
    ``[vehicle]`` table, that :func:`load_params_file` reads back."""
    tables: dict[str, Any] = {"physics": params}
    if vehicle is not None:
        tables["vehicle"] = vehicle
    return to_toml(tables)


@dataclasses.dataclass(frozen=True)
class CaptureConfig:
    """Capture condition, eq. (2): every pursuer in the band, neighbour angles 360°/n ± tolerance."""

    d_min_m: float = 0.232
    d_max_m: float = 0.3
    angle_tol_deg: float = 10.0
    hold_steps: int = 1  # consecutive control steps the condition must hold

    def __post_init__(self) -> None:
        if not 0 <= self.d_min_m < self.d_max_m:
            raise ConfigError(
                f"capture needs 0 <= d_min_m < d_max_m, got {self.d_min_m}, {self.d_max_m}"
            )
        if self.hold_steps < 1 or self.angle_tol_deg < 0:
            raise ConfigError("capture.hold_steps must be >= 1 and capture.angle_tol_deg >= 0")


EVADER_STRATEGIES = ("paper", "straight", "static")


@dataclasses.dataclass(frozen=True)
class EvaderConfig:
    """The target's escape strategy (paper section 2.2) and its parameters.

    Defaults (docs/design.md section 1): cruise 0.15 m/s toward an endpoint 2.5 m from the start on the side
    away from the pursuers; within 0.5 m of a pursuer it flees at up to 0.3 m/s. Both stay below the
    pursuers' 0.5 m/s (V_T < V_i); a slower evader makes the task trivial.
    """

    strategy: str = "paper"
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
        if self.strategy not in EVADER_STRATEGIES:
            raise ConfigError(
                f"evader.strategy must be one of {EVADER_STRATEGIES}, got {self.strategy!r}"
            )
        if not 0 <= self.cruise_speed_mps <= self.evade_speed_mps < 0.5:
            raise ConfigError(
                "evader speeds need 0 <= cruise_speed_mps <= evade_speed_mps < 0.5 (V_T < V_i); "
                f"got {self.cruise_speed_mps}, {self.evade_speed_mps}"
            )


REWARD_KINDS = ("paper", "shaped", "traditional")
ANGLE_UNITS = ("radians", "degrees")


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """Reward (eqs. 13-18, typos fixed as in docs/design.md) as weights on named terms.

    ``paper``: Re = 0.6 Σ R_Pi + 0.4 Σ R_angle_i + R_circle + P_collision + P_longdistance − 0.1.
    ``shaped``: the paper's dense terms as a potential Φ, reward γΦ(s') − Φ(s) plus the sparse terms,
    so that ending an episode early is never attractive (docs/design.md, "Two traps").
    ``traditional``: −Σ d_Pi per step, +30 on capture, −10 on collision or too far (our definition).
    """

    kind: str = "paper"
    angle_unit: str = "radians"
    distance_weight: float = 0.6
    angle_weight: float = 0.4
    capture_reward: float = 30.0
    collision_penalty: float = -10.0
    too_far_penalty: float = -10.0
    time_penalty: float = -0.1
    shaping_gamma: float = 0.99

    def __post_init__(self) -> None:
        if self.kind not in REWARD_KINDS:
            raise ConfigError(f"reward.kind must be one of {REWARD_KINDS}, got {self.kind!r}")
        if self.angle_unit not in ANGLE_UNITS:
            raise ConfigError(
                f"reward.angle_unit must be one of {ANGLE_UNITS}, got {self.angle_unit!r}"
            )


OBSERVATIONS = ("paper", "paper_bearing", "relative")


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
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, tuple) and not (len(value) == 2 and 0 <= value[0] <= value[1]):
                raise ConfigError(
                    f"randomization.{field.name} must be [low, high] with 0 <= low <= high, got {value}"
                )
        if self.position_noise_m < 0 or self.yaw_noise_rad < 0:
            raise ConfigError("randomization noise levels must be >= 0")


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """One siege task: vehicles, episode, termination distances, evader, reward and observation."""

    n_pursuers: int = 3
    control_dt_s: float = 0.1
    max_steps: int = 300  # 300 control steps of 0.1 s = the paper's 30 s round
    collision_distance_m: float = 0.232
    too_far_distance_m: float = 2.0
    scenarios: str = "random"  # "paper", "random", "wide" or a path to a JSON scenario file
    observation: str = "paper"
    capture: CaptureConfig = CaptureConfig()
    evader: EvaderConfig = EvaderConfig()
    reward: RewardConfig = RewardConfig()
    physics: PhysicsParams = PhysicsParams()
    randomization: RandomizationConfig = RandomizationConfig()
    vehicle: VehicleSpec = VehicleSpec()  # every vehicle of the scene: pursuers and target

    def __post_init__(self) -> None:
        check_vehicle_mass([self.physics.vehicle_mass_kg], self.vehicle)
        if self.randomization.enabled:
            check_vehicle_mass(
                self.randomization.vehicle_mass_kg[:1],
                self.vehicle,
                "randomization.vehicle_mass_kg",
            )
        if self.n_pursuers < 3:
            raise ConfigError(f"n_pursuers must be >= 3, got {self.n_pursuers}")
        if self.observation not in OBSERVATIONS:
            raise ConfigError(
                f"observation must be one of {OBSERVATIONS}, got {self.observation!r}"
            )
        if self.control_dt_s <= 0 or self.max_steps < 1:
            raise ConfigError("control_dt_s must be > 0 and max_steps >= 1")


def load_task_config(path: str | Path) -> TaskConfig:
    """Read a TaskConfig from the ``[task]`` table of a TOML file (sub-tables capture, evader, ...)."""
    data = read_toml(path)
    unknown = sorted(set(data) - {"task"})
    if unknown:
        raise ConfigError(f"{path}: unknown table {unknown[0]!r} (expected [task])")
    return from_mapping(TaskConfig, data.get("task", {}), f"{path}: [task]")


def task_overrides(task: TaskConfig, overrides: dict[str, Any]) -> TaskConfig:
    """``task`` with top-level fields replaced; nested configs may be given as dicts of their fields."""
    fields = {f.name for f in dataclasses.fields(task)}
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if key not in fields:
            raise ConfigError(f"unknown task option {key!r} (known: {', '.join(sorted(fields))})")
        current = getattr(task, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            value = dataclasses.replace(current, **value)
        changes[key] = value
    return dataclasses.replace(task, **changes)


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Learner hyperparameters (the ``[train]`` table); the task is the ``[task]`` table."""

    algo: str = "attn_sac"
    total_steps: int = 300_000
    backend: str = "mujoco"
    n_envs: int = 1
    learning_rate: float = 3e-4
    buffer_size: int = 1_000_000
    batch_size: int = 256
    gamma: float = 0.99
    tau: float = 0.005
    ent_coef: float | str = (
        "auto"  # SAC: "auto" (tuned), "auto_0.1" (tuned from 0.1) or a fixed float
    )
    train_freq: int = 2  # Table 1: update every 2 env steps
    gradient_steps: int = 1
    learning_starts: int = 5_000
    net_arch: tuple[int, ...] = (256, 128)
    actor_std_head: str = "sb3"  # attn_sac only: "sb3" or "paper"
    critic: str = (
        "paper"  # attn_sac only: the paper's attention critic, or "entity" (MAAC-style tokens)
    )
    policy_delay: int = 2  # td3
    action_noise_std: float = 0.1  # td3, in action units
    demo_transitions: int = 0  # replay-buffer seeding with Traditional-controller rollouts
    # The controller's gradual shrink (0.1 m/s) captures 99% of random starts instead of its default
    # 65% (controllers.py), so the demonstrations show mostly successes.
    demo_shrink_speed_mps: float = 0.1
    # Gaussian noise (std, action units) on the executed demonstration actions: the rollouts then
    # also visit states beside the controller's path and their outcomes (collisions included), so
    # the critic has seen what deviating costs before RL moves the actor. The noisy action is what
    # the buffer stores; cloning it still recovers the controller's (zero-mean noise).
    demo_action_noise_std: float = 0.0
    # Learning aids (issue 7), each off by default:
    bc_pretrain_steps: int = 0  # behaviour cloning of the actor on the demonstrations, before RL
    # then critic-only updates (actor frozen), so that Q fits the cloned actor before RL moves it
    critic_warmup_steps: int = 0
    # during RL, also descend bc_weight * MSE(actor, demonstrated action) (TD3+BC-style)
    bc_weight: float = 0.0
    pretrain_kinematic_steps: int = 0  # the first N steps on the kinematic twin, then `backend`
    curriculum_steps: int = 0  # capture tolerance shrinks linearly to the task's over N steps
    curriculum_start_d_max_m: float = 0.5  # capture band [d_min, this] at step 0
    curriculum_start_angle_tol_deg: float = 30.0
    eval_every_steps: int = 20_000
    eval_episodes: int = 50
    eval_seed: int = 1_000_000
    checkpoint_every_steps: int = 10_000
    torch_threads: int = 1

    def __post_init__(self) -> None:
        if self.critic not in ("paper", "entity"):
            raise ConfigError(f"train.critic must be 'paper' or 'entity', got {self.critic!r}")
        if self.backend not in BACKENDS:
            raise ConfigError(f"train.backend must be one of {BACKENDS}, got {self.backend!r}")
        for name in (
            "total_steps",
            "n_envs",
            "batch_size",
            "train_freq",
            "checkpoint_every_steps",
            "torch_threads",
        ):
            if getattr(self, name) < 1:
                raise ConfigError(f"train.{name} must be >= 1, got {getattr(self, name)}")


def load_train_config(path: str | Path) -> tuple[TrainConfig, TaskConfig]:
    """Read ``[train]`` and ``[task]`` from a TOML file (unknown tables or keys are errors)."""
    data = read_toml(path)
    unknown = sorted(set(data) - {"train", "task"})
    if unknown:
        raise ConfigError(f"{path}: unknown table {unknown[0]!r} (expected [train] and [task])")
    train = from_mapping(TrainConfig, data.get("train", {}), f"{path}: [train]")
    task = from_mapping(TaskConfig, data.get("task", {}), f"{path}: [task]")
    return train, task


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
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if dataclasses.is_dataclass(value):
            nested.append((f"{name}.{field.name}", value))
        else:
            lines.append(f"{field.name} = {_toml_value(value)}")
    for sub_name, sub in nested:
        lines += ["", *_toml_table(sub_name, sub)]
    return lines


def to_toml(tables: dict[str, Any]) -> str:
    """Frozen configs as TOML tables (``{"physics": params}`` -> ``[physics]``), nested configs as
    sub-tables; the loaders of this module read the text back to equal configs."""
    blocks = ["\n".join(_toml_table(name, obj)) for name, obj in tables.items()]
    return "\n\n".join(blocks) + "\n"


def config_to_toml(train: TrainConfig, task: TaskConfig) -> str:
    """The resolved training configuration as TOML that :func:`load_train_config` reads back."""
    return to_toml({"train": train, "task": task})
