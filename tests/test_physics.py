"""Physics acceptance tests of the MuJoCo vehicle against the paper's kinematic model (issue 2).

Each bound is the value measured by ``benchmarks/physics_checks.py`` (results/physics/) with a
stated margin: wide enough for another x86 machine's last bits (the simulation is deterministic),
tight enough that a several-fold regression of the error fails; the issue's own tolerances are
looser still. Measured values are in the comments.
"""

from __future__ import annotations

import numpy as np
import pytest

from siege_mj.config import PhysicsParams
from siege_mj.sim.backends import KinematicBackend, MujocoBackend, PhysicsDivergenceError
from siege_mj.sim2real.replay import drive_from_rest, fit_circle_radius, kinematic_vs_physics_gap

DT = 0.1


def drive(command, seconds, physics=None, step_s=DT, backend="mujoco"):
    """Drive one vehicle from rest at the origin; returns poses, body velocities and rim speeds."""
    run = drive_from_rest(tuple(command), seconds, physics, step_s, backend)
    return run.poses, run.velocities, run.rim_speeds


def test_straight_line_speed_and_drift():
    poses, velocities, _ = drive([0.3, 0.0], 5.0)
    steady = velocities[-10:, 0].mean()
    assert abs(steady - 0.3) / 0.3 < 0.005  # -0.25 %, margin 2x (the tolerance: 3 %)
    # a symmetric vehicle driven straight: drift is rounding only (1e-15 m, 1e-13 deg)
    assert abs(poses[-1, 1]) < 1e-9  # lateral drift, m
    assert abs(np.degrees(poses[-1, 2])) < 1e-7  # yaw drift, deg


def test_turn_in_place_rate_and_centre_drift():
    poses, velocities, _ = drive([0.0, 1.0], 5.0)
    assert abs(velocities[-10:, 1].mean() - 1.0) < 0.01  # 0.9956 rad/s: -0.44 %, margin 2x
    assert np.hypot(*poses[-1, :2]) < 1e-6  # centre drift 3.5e-10 m


def test_turn_radius_at_full_speed():
    poses, _, _ = drive([0.5, 1.0], 8.0)
    radius = fit_circle_radius(poses[20:, :2])  # after the start transient
    assert abs(radius - 0.5) / 0.5 < 0.0125  # 0.5031 m: +0.62 %, margin 2x (issue: 5 %)


def test_low_friction_step_slips_then_reaches_steady_state():
    physics = PhysicsParams(wheel_friction=0.1)
    _, velocities, rims = drive([0.5, 0.0], 2.0, physics, step_s=0.01)
    body_speed = velocities[:, 0]
    rim_speed = rims.mean(axis=1)
    transient = slice(0, 30)
    # slip: the rim outruns the body by 0.437 m/s (margin 25 %)
    assert np.max(rim_speed[transient] - body_speed[transient]) > 0.33
    assert abs(body_speed[-10:].mean() - 0.5) / 0.5 < 0.003  # 0.4993 m/s: -0.14 %, margin 2x
    # The kinematic twin has no slip by construction: rims equal body speed at every step.
    _, kin_velocities, kin_rims = drive([0.5, 0.0], 2.0, step_s=0.01, backend="kinematic")
    np.testing.assert_allclose(kin_rims.mean(axis=1), kin_velocities[:, 0], atol=1e-12)


def test_nominal_friction_grips_better_than_low_friction():
    _, v_nominal, r_nominal = drive([0.5, 0.0], 0.5, step_s=0.01)
    _, v_low, r_low = drive([0.5, 0.0], 0.5, PhysicsParams(wheel_friction=0.1), step_s=0.01)
    slip_nominal = np.max(r_nominal.mean(axis=1) - v_nominal[:, 0])
    slip_low = np.max(r_low.mean(axis=1) - v_low[:, 0])
    assert slip_nominal < 0.013  # 0.0065 m/s, margin 2x
    assert slip_low > 30 * slip_nominal  # 0.437 / 0.0065 = 67


def test_gap_is_small_for_gentle_commands_and_grows_with_slip():
    commands = np.tile([0.3, 0.5], (30, 1))
    nominal = kinematic_vs_physics_gap(commands)
    slippery = kinematic_vs_physics_gap(commands, physics=PhysicsParams(wheel_friction=0.05))
    assert nominal.position_rmse_m < 0.03  # 19.6 mm, margin 1.5x
    assert slippery.position_rmse_m > 5 * nominal.position_rmse_m  # 209 mm: 10.6x


def test_head_on_collision_pushes_without_interpenetration():
    backend = MujocoBackend(["pursuer0", "pursuer1"])
    backend.reset(np.array([[0.0, 0.0, 0.0], [0.4, 0.0, np.pi]]))
    gid = backend.index.chassis_geom_ids
    deepest = 0.0
    touched = False
    for _ in range(60):
        backend.step(np.array([[0.5, 0.0], [0.2, 0.0]]), DT)
        for contact in backend.data.contact[: backend.data.ncon]:
            if {contact.geom1, contact.geom2} == set(gid.tolist()):
                touched = True
                deepest = min(deepest, contact.dist)
    assert touched
    assert deepest > -0.0035  # interpenetration 2.6 mm, margin 35 % (issue: 5 mm)
    # The faster vehicle wins the push: both end up on the +x side of the meeting point.
    poses = backend.poses()
    assert poses[1, 0] > 0.7  # pursuer1 was pushed back from 0.40 m to 0.81 m


@pytest.mark.slow
def test_ten_minutes_of_random_driving_four_vehicles_is_clean():
    rng = np.random.default_rng(0)
    backend = MujocoBackend(["pursuer0", "pursuer1", "pursuer2", "target"])
    backend.reset(np.array([[0, 0, 0], [0.3, 0, 1], [0, 0.3, 2], [0.3, 0.3, 3.0]]))
    for _ in range(6000):  # 600 s of 0.1 s control steps
        commands = np.c_[rng.uniform(0, 0.5, 4), rng.uniform(-1, 1, 4)]
        backend.step(commands, DT)  # raises PhysicsDivergenceError on any MuJoCo warning
    assert np.all(np.isfinite(backend.data.qpos)) and np.all(np.isfinite(backend.data.qvel))


def test_nan_command_is_rejected_before_it_reaches_mujoco():
    backend = MujocoBackend(["pursuer0"])
    backend.reset(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="vehicle 0"):
        backend.step(np.array([[np.nan, 0.0]]), DT)


def test_mujoco_warning_surfaces_as_error_not_silent_reset():
    backend = MujocoBackend(["pursuer0"])
    backend.reset(np.zeros((1, 3)))
    backend.data.qvel[0] = np.inf  # what a diverging simulation looks like
    with pytest.raises(PhysicsDivergenceError, match="mjWARN_BADQVEL"):
        backend.step(np.array([[0.1, 0.0]]), DT)


def test_latency_delays_the_response():
    _, fast, _ = drive([0.3, 0.0], 0.2, step_s=0.01)
    _, late, _ = drive([0.3, 0.0], 0.2, PhysicsParams(actuation_latency_s=0.05), step_s=0.01)
    # 40 ms after the command only the prompt one moves (0 against 0.160 m/s)
    assert abs(late[3, 0]) < 1e-9 and fast[3, 0] > 0.12
    assert late[-1, 0] > 0.25  # and the delayed command does arrive (0.299 m/s at 0.2 s)


def test_durations_that_are_not_timestep_multiples_do_not_drift():
    backend = MujocoBackend(["pursuer0"])
    backend.reset(np.zeros((1, 3)))
    for _ in range(90):
        backend.step(np.array([[0.3, 0.0]]), 1 / 30)
    assert backend.time_s == pytest.approx(3.0)
    assert round(backend.data.time / backend.substep_s) == 600


def test_kinematic_arc_is_exact():
    backend = KinematicBackend(["pursuer0"])
    backend.reset(np.zeros((1, 3)))
    for _ in range(10):
        backend.step(np.array([[0.5, 1.0]]), 0.1)
    # After 1 s on a circle of radius 0.5 m turning left: angle 1 rad.
    np.testing.assert_allclose(
        backend.poses()[0], [0.5 * np.sin(1.0), 0.5 * (1 - np.cos(1.0)), 1.0]
    )
