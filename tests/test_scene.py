"""The composed MJCF scene: names, sizes, VehicleSpec geometry and PhysicsParams applied at build time."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from siege_mj.config import (
    ConfigError,
    ParamsFile,
    PhysicsParams,
    RandomizationConfig,
    TaskConfig,
    VehicleSpec,
    load_params_file,
    load_physics_params,
    load_task_config,
    physics_to_toml,
)
from siege_mj.resources import asset_path
from siege_mj.sim.scene import build_model, vehicle_mjspec, vehicle_names
from siege_mj.sim2real.replay import drive_from_rest
from siege_mj.task.task import SiegeTask

OBJECTS = {
    "body": lambda m: m.nbody,
    "geom": lambda m: m.ngeom,
    "joint": lambda m: m.njnt,
    "actuator": lambda m: m.nu,
    "sensor": lambda m: m.nsensor,
    "camera": lambda m: m.ncam,
    "light": lambda m: m.nlight,
    "site": lambda m: m.nsite,
}


@pytest.mark.parametrize("n_pursuers", [3, 5])
def test_every_object_is_named(n_pursuers):
    model = build_model(vehicle_names(n_pursuers))
    for kind, count in OBJECTS.items():
        getter = getattr(model, kind)
        first = 1 if kind == "body" else 0  # body 0 is the world
        names = [getter(i).name for i in range(first, count(model))]
        assert all(names), f"unnamed {kind}"
        assert len(set(names)) == len(names), f"duplicate {kind} names"


@pytest.mark.parametrize(("n_pursuers", "nq", "nv", "nu"), [(3, 36, 32, 8), (5, 54, 48, 12)])
def test_model_sizes_are_pinned(n_pursuers, nq, nv, nu):
    model = build_model(vehicle_names(n_pursuers))
    assert (model.nq, model.nv, model.nu) == (nq, nv, nu)
    assert model.nsensor == 6 * (n_pursuers + 1)


def test_prefixes_and_colours_are_per_vehicle():
    model = build_model(vehicle_names(3))
    assert model.body("target/base").id > 0 and model.actuator("pursuer2/left_motor").id >= 0
    colours = {tuple(model.geom(f"{v}/chassis").rgba) for v in vehicle_names(3)}
    assert len(colours) == 4


def test_default_vehicle_gives_the_paper_geometry_exactly():
    """VehicleSpec() must reproduce, bit for bit, the model of the paper's UGV (Table 3)."""
    model = build_model(["pursuer0"])

    def geom(name):
        g = model.geom(f"pursuer0/{name}")
        return [*g.size, *g.pos]

    np.testing.assert_array_equal(
        geom("chassis"), [0.059875, 0.052505, 0.039535, 0.0, 0.0, 0.047535]
    )
    np.testing.assert_array_equal(geom("front_caster"), [0.008, 0, 0, 0.045, 0, 0.008])
    np.testing.assert_array_equal(geom("rear_caster"), [0.008, 0, 0, -0.045, 0, 0.008])
    np.testing.assert_array_equal(geom("heading_marker"), [0.02, 0.01, 0.002, 0.04, 0, 0.0871])
    for side, y in (("left", 0.042335), ("right", -0.042335)):
        np.testing.assert_array_equal(model.body(f"pursuer0/{side}_wheel").pos, [0, y, 0.03025])
        np.testing.assert_array_equal(geom(f"{side}_wheel_contact")[:3], [0.03025, 0, 0])
        np.testing.assert_array_equal(geom(f"{side}_wheel_visual")[:3], [0.03025, 0.01, 0])
        assert model.body(f"pursuer0/{side}_wheel").mass[0] == 0.03
    base = model.body("pursuer0/base")
    assert base.mass[0] == 0.44 and base.subtreemass[0] == pytest.approx(0.5)
    # A uniform 0.44 kg box of the chassis size.
    np.testing.assert_allclose(
        base.inertia, [6.33569383e-04, 7.55044671e-04, 9.30129295e-04], rtol=1e-8
    )


SMALL_WHEELS = VehicleSpec(wheel_radius_m=0.035, track_m=0.1)


def test_non_default_vehicle_is_built_with_its_geometry():
    spec = dataclasses.replace(SMALL_WHEELS, chassis_length_m=0.2, wheel_mass_kg=0.05)
    model = build_model(vehicle_names(3), PhysicsParams(), spec)
    for name in vehicle_names(3):
        for side, sign in (("left", 1), ("right", -1)):
            np.testing.assert_allclose(
                model.body(f"{name}/{side}_wheel").pos, [0, sign * 0.05, 0.035]
            )
            assert model.geom(f"{name}/{side}_wheel_contact").size[0] == pytest.approx(0.035)
            assert model.geom(f"{name}/{side}_wheel_visual").size[0] == pytest.approx(0.035)
            assert model.body(f"{name}/{side}_wheel").mass[0] == pytest.approx(0.05)
        assert 2 * model.geom(f"{name}/chassis").size[0] == pytest.approx(0.2)
        # The casters follow the chassis' length, staying under it.
        assert model.geom(f"{name}/front_caster").pos[0] == pytest.approx(0.045 * 0.2 / 0.11975)
        base = model.body(f"{name}/base")
        assert base.mass[0] == pytest.approx(0.4) and base.subtreemass[0] == pytest.approx(0.5)


def test_non_default_vehicle_drives_at_the_commanded_speed_and_yaw_rate():
    straight = drive_from_rest((0.3, 0.0), 5.0, vehicle=SMALL_WHEELS)
    assert abs(straight.velocities[-10:, 0].mean() - 0.3) / 0.3 < 0.03
    assert abs(straight.poses[-1, 1]) < 0.01 and abs(np.degrees(straight.poses[-1, 2])) < 1.0
    turn = drive_from_rest((0.0, 1.0), 5.0, vehicle=SMALL_WHEELS)
    assert abs(turn.velocities[-10:, 1].mean() - 1.0) < 0.05
    # A task builds its backend from its vehicle.
    task = SiegeTask(TaskConfig(vehicle=SMALL_WHEELS), "mujoco")
    assert task.backend.vehicle_spec == SMALL_WHEELS
    assert task.backend.model.geom("target/left_wheel_contact").size[0] == pytest.approx(0.035)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("wheel_radius_m", 0.0, r"vehicle.wheel_radius_m must be in \(0, 2\] m"),
        ("track_m", float("nan"), "vehicle.track_m must be"),
        ("chassis_height_m", float("inf"), "vehicle.chassis_height_m must be"),
        ("min_speed_mps", 0.6, "vehicle.min_speed_mps must be < "),
    ],
)
def test_bad_vehicle_values_name_the_key(field, value, message):
    with pytest.raises(ConfigError, match=message):
        VehicleSpec(**{field: value})


def test_vehicle_mass_must_exceed_the_wheels_naming_the_keys():
    heavy_wheels = VehicleSpec(wheel_mass_kg=0.3)
    with pytest.raises(ConfigError, match=r"physics.vehicle_mass_kg must exceed .* 0.6 kg"):
        TaskConfig(vehicle=heavy_wheels)
    with pytest.raises(ConfigError, match=r"physics\.vehicle_mass_kg"):
        build_model(["pursuer0"], PhysicsParams(), heavy_wheels)
    light = dataclasses.replace(RandomizationConfig(), enabled=True, vehicle_mass_kg=(0.05, 0.6))
    with pytest.raises(ConfigError, match=r"randomization\.vehicle_mass_kg"):
        TaskConfig(randomization=light)
    assert TaskConfig(physics=PhysicsParams(vehicle_mass_kg=0.1)).physics.vehicle_mass_kg == 0.1


def test_task_vehicle_table_and_params_file_vehicle_table(tmp_path):
    path = tmp_path / "task.toml"
    path.write_text("[task.vehicle]\nwheel_radius_m = 0.035\ntrack_m = 0.1\n")
    assert load_task_config(path).vehicle == SMALL_WHEELS
    path.write_text("[task.vehicle]\nwheel_radius_m = -1\n")
    with pytest.raises(ConfigError, match=r"task.toml.*vehicle.wheel_radius_m must be"):
        load_task_config(path)
    params = tmp_path / "robot.toml"
    params.write_text(physics_to_toml(PhysicsParams(wheel_friction=0.7), SMALL_WHEELS))
    loaded = load_params_file(params)
    assert loaded == ParamsFile(PhysicsParams(wheel_friction=0.7), SMALL_WHEELS)
    assert load_physics_params(params) == PhysicsParams(wheel_friction=0.7)
    task = loaded.apply(TaskConfig(n_pursuers=4))
    assert task.vehicle == SMALL_WHEELS and task.n_pursuers == 4
    # Without a [vehicle] table the task keeps its own vehicle.
    params.write_text("[physics]\nwheel_friction = 0.7\n")
    assert load_params_file(params).apply(TaskConfig(vehicle=SMALL_WHEELS)).vehicle == SMALL_WHEELS
    params.write_text("[vehicle]\ntrack_mm = 100\n")
    with pytest.raises(ConfigError, match=r"robot.toml: \[vehicle\].*'track_mm'"):
        load_params_file(params)
    params.write_text("[robot]\n")
    with pytest.raises(ConfigError, match="unknown table 'robot'"):
        load_params_file(params)


def test_default_physics_params_equal_the_mjcf_values():
    """PhysicsParams() must not silently change the model written in ugv.xml / arena.xml."""
    raw = mujoco.MjSpec.from_file(str(asset_path("arena.xml")))
    raw.attach(vehicle_mjspec(VehicleSpec()), prefix="pursuer0/", frame=raw.worldbody.add_frame())
    raw_model = raw.compile()
    built = build_model(["pursuer0"], PhysicsParams())
    # Masses are not in the MJCF: PhysicsParams.vehicle_mass_kg and VehicleSpec.wheel_mass_kg.
    for field in ("geom_friction", "actuator_gainprm", "actuator_biasprm", "actuator_forcerange"):
        np.testing.assert_allclose(getattr(built, field), getattr(raw_model, field), err_msg=field)
    for option in ("timestep", "integrator", "cone", "impratio", "noslip_iterations"):
        assert getattr(built.opt, option) == getattr(raw_model.opt, option), option


def test_physics_params_are_applied():
    params = PhysicsParams(
        wheel_friction=0.4,
        wheel_rolling_friction=0.001,
        actuator_kv=0.2,
        wheel_torque_limit_nm=0.05,
        vehicle_mass_kg=0.8,
        timestep_s=0.002,
        integrator="implicit",
        cone="pyramidal",
    )
    model = build_model(vehicle_names(3), params)
    wheel = model.geom("target/right_wheel_contact")
    assert wheel.friction[0] == 0.4 and wheel.friction[2] == 0.001
    motor = model.actuator("pursuer1/left_motor")
    assert motor.gainprm[0] == 0.2 and motor.biasprm[2] == -0.2
    np.testing.assert_allclose(motor.forcerange, [-0.05, 0.05])
    assert model.body_subtreemass[model.body("pursuer2/base").id] == pytest.approx(0.8)
    assert model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICIT
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL


def test_physics_toml_round_trip_and_unknown_key(tmp_path):
    params = dataclasses.replace(PhysicsParams(), wheel_friction=0.37, actuation_latency_s=0.03)
    path = tmp_path / "fitted.toml"
    path.write_text(physics_to_toml(params))
    assert load_physics_params(path) == params
    path.write_text("[physics]\nwheel_frictoin = 0.5\n")
    with pytest.raises(ConfigError, match=r"fitted.toml.*'wheel_frictoin'"):
        load_physics_params(path)
    path.write_text('[physics]\nwheel_friction = "high"\n')
    with pytest.raises(ConfigError, match="wheel_friction"):
        load_physics_params(path)
    path.write_text("[physics]\nvehicle_mass_kg = -1\n")
    with pytest.raises(ConfigError, match="vehicle_mass_kg"):
        load_physics_params(path)


def test_bad_vehicle_names_are_rejected():
    with pytest.raises(ValueError, match="pursuer01"):
        build_model(["pursuer01"])
    with pytest.raises(ValueError, match="unique"):
        build_model(["target", "target"])


def test_mujoco_version_is_in_the_tested_range():
    major, minor = (int(x) for x in mujoco.__version__.split(".")[:2])
    assert (4, 0) <= (major, minor) < (4, 1)
