"""Composes the arena with n pursuers and one target; the only module that edits MJCF and models.

Each vehicle is ``assets/mjcf/ugv.xml`` (structure only) with the geometry of a :class:`VehicleSpec`
written in (:func:`vehicle_mjspec`), attached with ``mujoco.MjSpec.attach`` under the prefix
``"<vehicle>/"`` (``pursuer0/``, ..., ``target/``). Every :class:`PhysicsParams` field that lives in the
model is applied here, at build time.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence

import mujoco
import mujoco.batch
import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec, check_vehicle_mass
from siege_mj.resources import asset_path
from siege_mj.sim.dynamics import DifferentialDrive, vehicle_dynamics

TARGET = "target"
_PURSUER_RE = re.compile(r"pursuer(0|[1-9][0-9]*)")

# MJCF names inside one vehicle (before the prefix); every consumer goes through these constants.
BASE_BODY = "base"
ROOT_JOINT = "root"
CHASSIS_GEOM = "chassis"
CASTER_GEOMS = ("front_caster", "rear_caster")
HEADING_MARKER_GEOM = "heading_marker"
WHEEL_BODIES = ("left_wheel", "right_wheel")
WHEEL_CONTACT_GEOMS = ("left_wheel_contact", "right_wheel_contact")
WHEEL_VISUAL_GEOMS = ("left_wheel_visual", "right_wheel_visual")
WHEEL_JOINTS = ("left_wheel", "right_wheel")
MOTORS = DifferentialDrive.motors  # the MJCF's actuators, named by the drive they belong to

# Where the casters and the heading marker sit on the paper's chassis (VehicleSpec() defaults).
# Another chassis carries them along in proportion (x with its length, the marker's z with its top),
# so they stay under and on it; on the paper's chassis the factor is exactly 1.
_PAPER = VehicleSpec()
_PAPER_CASTER_X_M = 0.045  # front caster at +x, rear at -x
_PAPER_MARKER_POS_M = (0.04, 0.0, 0.0871)

# Distinct, colour-blind-friendly chassis colours (Okabe-Ito); the target is always red.
PURSUER_COLOURS = (
    (0.0, 0.45, 0.70),
    (0.0, 0.62, 0.45),
    (0.90, 0.62, 0.0),
    (0.80, 0.47, 0.65),
    (0.34, 0.71, 0.91),
    (0.94, 0.89, 0.26),
    (0.35, 0.35, 0.35),
)
TARGET_COLOUR = (0.84, 0.15, 0.16)

_INTEGRATOR = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
_CONE = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}


def pursuer_name(index: int) -> str:
    """Vehicle name of pursuer ``index``."""
    return f"pursuer{index}"


def vehicle_names(n_pursuers: int) -> tuple[str, ...]:
    """Names of the siege scene's vehicles: ``pursuer0..n-1`` then ``target``."""
    if n_pursuers < 1:
        raise ValueError(f"n_pursuers must be >= 1, got {n_pursuers}")
    return (*(pursuer_name(i) for i in range(n_pursuers)), TARGET)


def validate_vehicle_name(name: str) -> None:
    """Raise ValueError unless ``name`` is ``target`` or ``pursuer<k>``."""
    if name != TARGET and not _PURSUER_RE.fullmatch(name):
        raise ValueError(
            f"unknown vehicle name {name!r}: expected 'target' or 'pursuer0', 'pursuer1', ..."
        )


def vehicle_colour(name: str) -> tuple[float, float, float]:
    """RGB colour of a vehicle's chassis."""
    if name == TARGET:
        return TARGET_COLOUR
    return PURSUER_COLOURS[int(name.removeprefix("pursuer")) % len(PURSUER_COLOURS)]


def _chassis_top_m(vehicle: VehicleSpec) -> float:
    return vehicle.caster_radius_m + vehicle.chassis_height_m


def vehicle_mjspec(vehicle: VehicleSpec | None = None) -> mujoco.MjSpec:
    """One UGV: ``ugv.xml`` with ``vehicle``'s geometry and wheel masses written in (no physics).

    The body origin is the ground point midway between the wheel contacts: the wheels stand at
    y = ±track/2 with their centres one radius up, and the chassis rests on the casters' centres.
    """
    vehicle = vehicle or VehicleSpec()
    ugv = mujoco.MjSpec.from_file(str(asset_path("ugv.xml")))
    chassis = ugv.geom(CHASSIS_GEOM)
    chassis.size = [
        0.5 * vehicle.chassis_length_m,
        0.5 * vehicle.chassis_width_m,
        0.5 * vehicle.chassis_height_m,
    ]
    chassis.pos = [0.0, 0.0, vehicle.caster_radius_m + 0.5 * vehicle.chassis_height_m]
    length_scale = vehicle.chassis_length_m / _PAPER.chassis_length_m
    for geom, sign in zip(CASTER_GEOMS, (1.0, -1.0), strict=True):
        caster = ugv.geom(geom)
        caster.size = [vehicle.caster_radius_m, 0.0, 0.0]
        caster.pos = [sign * _PAPER_CASTER_X_M * length_scale, 0.0, vehicle.caster_radius_m]
    marker_x, marker_y, marker_z = _PAPER_MARKER_POS_M
    ugv.geom(HEADING_MARKER_GEOM).pos = [
        marker_x * length_scale,
        marker_y,
        marker_z * (_chassis_top_m(vehicle) / _chassis_top_m(_PAPER)),
    ]
    for body, contact, visual, sign in zip(
        WHEEL_BODIES, WHEEL_CONTACT_GEOMS, WHEEL_VISUAL_GEOMS, (1.0, -1.0), strict=True
    ):
        ugv.body(body).pos = [0.0, sign * 0.5 * vehicle.track_m, vehicle.wheel_radius_m]
        ugv.geom(contact).size = [vehicle.wheel_radius_m, 0.0, 0.0]
        ugv.geom(contact).mass = vehicle.wheel_mass_kg
        ugv.geom(visual).size = [vehicle.wheel_radius_m, 0.5 * vehicle.wheel_width_m, 0.0]
    return ugv


def build_spec(
    vehicles: Sequence[str],
    physics: PhysicsParams | None = None,
    vehicle: VehicleSpec | None = None,
) -> mujoco.MjSpec:
    """The arena with one attached UGV of geometry ``vehicle`` per name in ``vehicles``, ``physics``
    applied."""
    physics = physics or PhysicsParams()
    vehicle = vehicle or VehicleSpec()
    if len(set(vehicles)) != len(vehicles) or not vehicles:
        raise ValueError(f"vehicle names must be unique and non-empty, got {list(vehicles)}")
    spec = mujoco.MjSpec.from_file(str(asset_path("arena.xml")))
    for name in vehicles:
        validate_vehicle_name(name)
        spec.attach(vehicle_mjspec(vehicle), prefix=f"{name}/", frame=spec.worldbody.add_frame())
        spec.geom(f"{name}/{CHASSIS_GEOM}").rgba = [*vehicle_colour(name), 1.0]
    apply_physics(spec, vehicles, physics, vehicle)
    return spec


def apply_physics(
    spec: mujoco.MjSpec,
    vehicles: Sequence[str],
    physics: PhysicsParams,
    vehicle: VehicleSpec | None = None,
) -> None:
    """Write every model-level PhysicsParams field into ``spec`` (latency is the backend's).

    ``vehicle`` must be the one the spec was built with: the chassis gets the mass its wheels leave.
    """
    vehicle = vehicle or VehicleSpec()
    check_vehicle_mass([physics.vehicle_mass_kg], vehicle)
    spec.option.timestep = physics.timestep_s
    spec.option.integrator = _INTEGRATOR[physics.integrator]
    spec.option.cone = _CONE[physics.cone]
    spec.option.impratio = physics.impratio
    spec.option.noslip_iterations = physics.noslip_iterations
    spec.option.tolerance = physics.solver_tolerance
    if not physics.sensors:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    friction = [
        physics.wheel_friction,
        physics.wheel_torsional_friction_m,
        physics.wheel_rolling_friction,
    ]
    servo = vehicle_dynamics(vehicle).servo_settings(physics)
    for name in vehicles:
        for geom in WHEEL_CONTACT_GEOMS:
            spec.geom(f"{name}/{geom}").friction = friction
            spec.geom(f"{name}/{geom}").condim = physics.wheel_condim
        spec.geom(f"{name}/{CHASSIS_GEOM}").mass = physics.vehicle_mass_kg - vehicle.wheels_mass_kg
        for motor in MOTORS:
            actuator = spec.actuator(f"{name}/{motor}")
            actuator.gainprm[0] = servo.gain
            actuator.biasprm[2] = servo.bias_velocity
            actuator.forcerange = list(servo.force_range)


# The MjModel fields that apply_vehicle_physics writes (mj_setConst then derives the rest from them).
VEHICLE_PHYSICS_FIELDS = (
    "geom_friction",
    "actuator_gainprm",
    "actuator_biasprm",
    "actuator_forcerange",
    "body_mass",
    "body_inertia",
)


def _write_vehicle_physics(
    model: mujoco.MjModel,
    fields: Mapping[str, np.ndarray],
    vehicles: Sequence[str],
    physics: Sequence[PhysicsParams],
    vehicle: VehicleSpec,
    nominal: tuple[np.ndarray, np.ndarray],
) -> None:
    """Write each vehicle's physics into ``fields``, arrays shaped like ``model``'s fields of those
    names: the model's own arrays or one simulation's row of a batch's per-simulation fields.

    One writer for both, so that a batch world and a single model given the same draws hold
    bit-identical values (``model`` only resolves names to ids). ``nominal`` is (body_mass,
    body_inertia) of the model as compiled: the inertia is scaled from it, not from the last draw,
    so the values written never depend on the draws before (an episode's physics is its seed's).
    """
    check_vehicle_mass([p.vehicle_mass_kg for p in physics], vehicle)
    friction, gain, bias = (
        fields["geom_friction"],
        fields["actuator_gainprm"],
        fields["actuator_biasprm"],
    )
    forcerange, mass, inertia = (
        fields["actuator_forcerange"],
        fields["body_mass"],
        fields["body_inertia"],
    )
    for name, params in zip(vehicles, physics, strict=True):
        for geom in WHEEL_CONTACT_GEOMS:
            friction[model.geom(f"{name}/{geom}").id] = [
                params.wheel_friction,
                params.wheel_torsional_friction_m,
                params.wheel_rolling_friction,
            ]
        servo = vehicle_dynamics(vehicle).servo_settings(params)
        for motor in MOTORS:
            actuator = model.actuator(f"{name}/{motor}").id
            gain[actuator, 0] = servo.gain
            bias[actuator, 2] = servo.bias_velocity
            forcerange[actuator] = servo.force_range
        body = model.body(f"{name}/{BASE_BODY}").id
        chassis_mass = params.vehicle_mass_kg - vehicle.wheels_mass_kg
        # A uniform box: inertia scales with mass.
        inertia[body] = nominal[1][body] * (chassis_mass / nominal[0][body])
        mass[body] = chassis_mass


def apply_vehicle_physics(
    model: mujoco.MjModel,
    vehicles: Sequence[str],
    physics: Sequence[PhysicsParams],
    vehicle: VehicleSpec | None = None,
    nominal: tuple[np.ndarray, np.ndarray] | None = None,
) -> None:
    """Write each vehicle's friction, servo gain, torque limit and mass into a compiled model.

    The per-episode path of domain randomization (no recompilation). It writes the same fields as
    :func:`apply_physics` does in the spec; ``tests/test_randomization.py`` checks the two agree.
    Option-level fields (timestep, integrator, cone) are not per vehicle and are left alone.
    ``vehicle`` must be the one the model was built with; ``nominal`` its (body_mass, body_inertia)
    as compiled (default: the model's now, right for a model not written to before).
    """
    fields = {name: getattr(model, name) for name in VEHICLE_PHYSICS_FIELDS}
    if nominal is None:
        nominal = (model.body_mass.copy(), model.body_inertia.copy())
    _write_vehicle_physics(model, fields, vehicles, physics, vehicle or VehicleSpec(), nominal)
    mujoco.mj_setConst(model, mujoco.MjData(model))  # derived quantities (subtree masses, ...)


def apply_world_vehicle_physics(
    batch: mujoco.batch.Batch,
    world: int,
    vehicles: Sequence[str],
    physics: Sequence[PhysicsParams],
    vehicle: VehicleSpec | None = None,
) -> None:
    """:func:`apply_vehicle_physics` for simulation ``world`` of ``batch`` only.

    The fields become per-simulation (``Batch.expand``) and the constants derived from them are
    recomputed for that simulation alone (``Batch.set_const``); the other simulations keep theirs.
    """
    if not 0 <= world < batch.nsim:
        raise ValueError(f"world must be in [0, {batch.nsim}), got {world}")
    fields = {name: batch.expand(name)[world] for name in VEHICLE_PHYSICS_FIELDS}
    base = batch.model  # the batch's own fields are never written: they stay as compiled
    _write_vehicle_physics(
        base,
        fields,
        vehicles,
        physics,
        vehicle or VehicleSpec(),
        (base.body_mass, base.body_inertia),
    )
    batch.set_const([world])


def build_model(
    vehicles: Sequence[str],
    physics: PhysicsParams | None = None,
    vehicle: VehicleSpec | None = None,
) -> mujoco.MjModel:
    """Compile the scene for ``vehicles`` (each of geometry ``vehicle``) with ``physics`` applied."""
    return build_spec(vehicles, physics, vehicle).compile()


def fit_offscreen_buffer(model: mujoco.MjModel, width: int, height: int) -> None:
    """Grow ``model``'s off-screen framebuffer to at least ``width`` x ``height`` pixels.

    ``mujoco.Renderer`` draws into that buffer and refuses sizes above it (``arena.xml`` sets
    1280 x 960).
    """
    vis = model.vis.global_
    vis.offwidth, vis.offheight = max(vis.offwidth, width), max(vis.offheight, height)


@dataclasses.dataclass(frozen=True)
class VehicleIndex:
    """Addresses of every vehicle's state in MjModel/MjData arrays, in ``vehicles`` order.

    Named accessors so that no other module indexes ``qpos``/``qvel``/``ctrl`` by hand.
    """

    vehicles: tuple[str, ...]
    qpos_adr: np.ndarray  # (m,) start of each freejoint's 7 qpos
    qvel_adr: np.ndarray  # (m,) start of each freejoint's 6 dofs
    wheel_qpos_adr: np.ndarray  # (m, 2) left/right wheel hinge qpos
    wheel_qvel_adr: np.ndarray  # (m, 2) left/right wheel hinge qvel
    actuator_ids: np.ndarray  # (m, 2) left/right motor
    base_body_ids: np.ndarray  # (m,)
    chassis_geom_ids: np.ndarray  # (m,)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, vehicles: Sequence[str]) -> VehicleIndex:
        """Look every address up by name."""

        joint = model.joint
        return cls(
            vehicles=tuple(vehicles),
            qpos_adr=np.array([joint(f"{v}/{ROOT_JOINT}").qposadr[0] for v in vehicles]),
            qvel_adr=np.array([joint(f"{v}/{ROOT_JOINT}").dofadr[0] for v in vehicles]),
            wheel_qpos_adr=np.array(
                [[joint(f"{v}/{j}").qposadr[0] for j in WHEEL_JOINTS] for v in vehicles]
            ),
            wheel_qvel_adr=np.array(
                [[joint(f"{v}/{j}").dofadr[0] for j in WHEEL_JOINTS] for v in vehicles]
            ),
            actuator_ids=np.array(
                [[model.actuator(f"{v}/{a}").id for a in MOTORS] for v in vehicles]
            ),
            base_body_ids=np.array([model.body(f"{v}/{BASE_BODY}").id for v in vehicles]),
            chassis_geom_ids=np.array([model.geom(f"{v}/{CHASSIS_GEOM}").id for v in vehicles]),
        )

    def set_poses(self, data: mujoco.MjData, poses: np.ndarray) -> None:
        """Place every vehicle's free joint at its (x, y, yaw) row of ``poses`` (m, 3), on the floor
        and upright (z = 0, quaternion = rotation by yaw about z); the wheels are left alone."""
        self.set_poses_qpos(data.qpos, poses)

    def set_poses_qpos(self, qpos: np.ndarray, poses: np.ndarray) -> None:
        """:meth:`set_poses` into one simulation's qpos vector (``data.qpos`` or a batch's row)."""
        poses = np.asarray(poses, dtype=float)
        half_yaw = 0.5 * poses[:, 2]
        rows = np.zeros((len(self.vehicles), 7))
        rows[:, 0:2] = poses[:, 0:2]
        rows[:, 3] = np.cos(half_yaw)
        rows[:, 6] = np.sin(half_yaw)
        qpos[self.qpos_adr[:, None] + np.arange(7)] = rows
