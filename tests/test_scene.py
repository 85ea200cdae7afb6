"""The composed MJCF scene: names, sizes, geometry, and PhysicsParams applied at build time."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from siege_mj.config import (
    ConfigError,
    PhysicsParams,
    VehicleSpec,
    load_physics_params,
    physics_to_toml,
)
from siege_mj.resources import asset_path
from siege_mj.sim.scene import build_model, vehicle_names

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


def test_mjcf_geometry_matches_the_paper_table():
    spec = VehicleSpec()
    model = build_model(["pursuer0"])
    chassis = model.geom("pursuer0/chassis")
    np.testing.assert_allclose(
        2 * chassis.size,
        [spec.chassis_length_m, spec.chassis_width_m, spec.chassis_height_m],
        atol=1e-9,
    )
    left = model.body("pursuer0/left_wheel").pos
    right = model.body("pursuer0/right_wheel").pos
    assert left[1] - right[1] == pytest.approx(spec.track_m)
    assert model.geom("pursuer0/left_wheel_contact").size[0] == pytest.approx(spec.wheel_radius_m)
    assert left[2] == pytest.approx(spec.wheel_radius_m)  # wheel centre one radius above the floor
    mass = sum(
        model.body_mass[model.body(f"pursuer0/{b}").id]
        for b in ("base", "left_wheel", "right_wheel")
    )
    assert mass == pytest.approx(PhysicsParams().vehicle_mass_kg)


def test_default_physics_params_equal_the_mjcf_values():
    """PhysicsParams() must not silently change the model written in ugv.xml / arena.xml."""
    raw = mujoco.MjSpec.from_file(str(asset_path("arena.xml")))
    raw.attach(
        mujoco.MjSpec.from_file(str(asset_path("ugv.xml"))),
        prefix="pursuer0/",
        frame=raw.worldbody.add_frame(),
    )
    raw_model = raw.compile()
    built = build_model(["pursuer0"], PhysicsParams())
    for field in (
        "geom_friction",
        "actuator_gainprm",
        "actuator_biasprm",
        "actuator_forcerange",
        "body_mass",
    ):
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
