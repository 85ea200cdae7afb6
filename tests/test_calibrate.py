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
