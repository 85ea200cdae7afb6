"""`siege-mj calibrate`: recovers hidden physics from replayed logs, flags what a log cannot identify,
and turns every kind of malformed log into a one-line error."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.config import PhysicsParams, load_physics_params
from siege_mj.sim2real.calibrate import calibrate
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, read_log, write_log
from siege_mj.sim2real.replay import replay_log

RATE_HZ = 10


def logged(cmd: np.ndarray, truth: PhysicsParams, seed: int = 0) -> TrajectoryLog:
    """A log as a positioning system would record it: replayed with ``truth``, plus pose noise."""
    t = np.arange(len(cmd)) / RATE_HZ
    track = VehicleTrack(name="pursuer0", t=t, pose=np.zeros((len(t), 3)), cmd=cmd)
    clean = replay_log(TrajectoryLog({"pursuer0": track}), "mujoco", truth).track("pursuer0")
    noisy = clean.pose + np.random.default_rng(seed).normal(size=clean.pose.shape) * [
        0.005,
        0.005,
        0.01,
    ]
    noisy[0] = clean.pose[0]
    return TrajectoryLog({"pursuer0": VehicleTrack(name="pursuer0", t=t, pose=noisy, cmd=cmd)})


def bang_bang(seconds: float) -> np.ndarray:
    t = np.arange(0, seconds, 1 / RATE_HZ)
    return np.c_[
        np.where((t % 3) < 1.5, 0.5, 0.0),
        np.select([(t % 4) < 1, (t % 4) < 2, (t % 4) < 3], [1.0, 0.0, -1.0], 0.0),
    ]


@pytest.mark.slow
def test_torque_limit_is_recovered_from_saturating_accelerations():
    truth = dataclasses.replace(PhysicsParams(), wheel_torque_limit_nm=0.05)
    result = calibrate(logged(bang_bang(6.0), truth), ["wheel_torque_limit_nm"])
    (fit,) = result.fits
    assert fit.identifiable and abs(fit.value - 0.05) / 0.05 < 0.1
    assert result.position_rmse_after_m * 5 < result.position_rmse_before_m


@pytest.mark.slow
def test_friction_is_recovered_from_a_slipping_log():
    truth = dataclasses.replace(PhysicsParams(), wheel_friction=0.15)
    result = calibrate(logged(bang_bang(6.0), truth), ["wheel_friction"])
    (fit,) = result.fits
    assert fit.identifiable and abs(fit.value - 0.15) / 0.15 < 0.1
    assert result.position_rmse_after_m * 5 < result.position_rmse_before_m


@pytest.mark.slow
def test_friction_of_a_log_that_never_slips_is_not_identifiable():
    t = np.arange(0, 6, 1 / RATE_HZ)
    gentle = np.c_[np.full_like(t, 0.1), 0.2 * np.sin(0.5 * t)]
    result = calibrate(
        logged(gentle, dataclasses.replace(PhysicsParams(), wheel_friction=0.6)), ["wheel_friction"]
    )
    (fit,) = result.fits
    assert not fit.identifiable and "not identifiable" in fit.note
    assert (
        result.physics.wheel_friction == PhysicsParams().wheel_friction
    )  # not written as a fitted number


def test_cli_writes_params_that_replay_accepts(tmp_path, capsys):
    truth = dataclasses.replace(PhysicsParams(), wheel_torque_limit_nm=0.05)
    log_path = tmp_path / "robot.csv"
    write_log(log_path, logged(bang_bang(3.0), truth))
    out = tmp_path / "fitted.toml"
    assert (
        main(["calibrate", str(log_path), "--params", "wheel_torque_limit_nm", "--out", str(out)])
        == 0
    )
    printed = capsys.readouterr().out
    assert "position RMSE" in printed and "wheel_torque_limit_nm" in printed
    assert abs(load_physics_params(out).wheel_torque_limit_nm - 0.05) < 0.01
    assert (tmp_path / "fitted_fit.png").stat().st_size > 1000
    assert (
        main(["replay", str(log_path), "--params", str(out), "--out", str(tmp_path / "r.csv")]) == 0
    )


HEADER = "t,vehicle,x,y,yaw,cmd_v,cmd_w\n"


def rows(n: int, vehicle: str = "pursuer0") -> str:
    return "".join(f"{k / 10},{vehicle},0,0,0,0.1,0\n" for k in range(n))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,vehicle,x,y,cmd_v,cmd_w\n" + "0,pursuer0,0,0,0,0\n" * 12, "yaw"),
        (
            HEADER + rows(12).replace("0.5,pursuer0", "0.3,pursuer0"),
            "line 7",
        ),  # time goes backwards
        (
            HEADER + rows(5) + rows(12)[len("0.0,pursuer0,0,0,0,0.1,0\n") * 4 :],
            "line",
        ),  # duplicated t
        (
            HEADER + rows(12).replace("0.3,pursuer0,0,0,0,0.1", "0.3,pursuer0,0,nan,0,0.1"),
            "column 'y'",
        ),
        (
            HEADER + rows(12).replace("0.3,pursuer0,0,0,0,0.1", "0.3,pursuer0,0,0,inf,0.1"),
            "column 'yaw'",
        ),
        (HEADER + rows(12, "robot7"), "robot7"),
        (HEADER + rows(4), "pursuer0"),  # too short to fit
    ],
    ids=[
        "missing-column",
        "non-monotonic",
        "duplicated",
        "nan",
        "inf",
        "unknown-vehicle",
        "too-short",
    ],
)
def test_malformed_logs_give_one_line_errors(tmp_path, capsys, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    assert main(["calibrate", str(path), "--out", str(tmp_path / "f.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.csv" in err and message in err and "Traceback" not in err


def test_unknown_parameter_is_named(tmp_path, capsys):
    path = tmp_path / "log.csv"
    path.write_text(HEADER + rows(12))
    assert (
        main(["calibrate", str(path), "--params", "wheel_grip", "--out", str(tmp_path / "f.toml")])
        == 2
    )
    assert "'wheel_grip'" in capsys.readouterr().err
    assert read_log(path).vehicles == ("pursuer0",)


@pytest.mark.parametrize(
    "params",
    [
        ["wheel_torque_limit_nm"],
        ["wheel_friction", "wheel_torque_limit_nm", "actuation_latency_s"],
    ],
)
def test_batched_calibration_equals_the_single_world_one(params):
    """Each batched world replays bit-identically, so the optimizer takes the same path: the same
    fits, physics, errors, rollout count and printed summary as one replay per evaluation."""
    truth = dataclasses.replace(
        PhysicsParams(), wheel_torque_limit_nm=0.05, wheel_friction=0.3, actuation_latency_s=0.02
    )
    log = logged(bang_bang(2.0), truth)
    single = calibrate(log, params, max_iter=5, batched=False)
    batched = calibrate(log, params, max_iter=5, batched=True, nthread=2)
    assert batched.fits == single.fits and batched.physics == single.physics
    assert batched.position_rmse_after_m == single.position_rmse_after_m
    assert batched.heading_rmse_after_rad == single.heading_rmse_after_rad
    assert batched.evaluations == single.evaluations
    assert batched.summary() == single.summary()
    for name in log.vehicles:
        assert np.array_equal(batched.after.track(name).pose, single.after.track(name).pose)


def test_batched_mass_fit_equals_the_single_world_one_to_rounding():
    """A fitted mass is written into the batch's model, not compiled in as replay_log does; the
    inertias then differ in the last bits (~1e-16 relative), and the optimizer may stop an
    iteration earlier or later (171 vs 173 rollouts here, fits 3e-11 apart). 1e-6 is above the
    solver's own stopping step (xtol = 1e-8 relative) and far below the 10 % a fit is trusted to."""
    log = logged(bang_bang(2.0), dataclasses.replace(PhysicsParams(), vehicle_mass_kg=0.9))
    single = calibrate(log, ["vehicle_mass_kg"], max_iter=5, batched=False)
    batched = calibrate(log, ["vehicle_mass_kg"], max_iter=5, batched=True, nthread=2)
    (fit_single,), (fit_batched,) = single.fits, batched.fits
    assert fit_batched.value == pytest.approx(fit_single.value, rel=1e-6)
    assert fit_batched.std == pytest.approx(fit_single.std, rel=1e-6)
    assert fit_batched.identifiable == fit_single.identifiable
    assert batched.position_rmse_after_m == pytest.approx(single.position_rmse_after_m, rel=1e-6)
