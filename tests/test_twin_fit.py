"""``calibrate --backend kinematic``: the twin fitted on its own, by the same calibrator."""

from __future__ import annotations

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.config import PhysicsParams, load_params_file
from siege_mj.sim2real.calibrate import calibrate
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, write_log
from siege_mj.sim2real.replay import replay_log

TRUTH = PhysicsParams(actuation_latency_s=0.13, speed_scale=0.85, yaw_rate_scale=1.2)
TWIN_PARAMS = ["speed_scale", "yaw_rate_scale", "actuation_latency_s"]


@pytest.fixture(scope="module")
def twin_log() -> TrajectoryLog:
    """What the twin makes of 16 s of commands changing every second under TRUTH (20 Hz rows):
    moves between rests, whose starts show the delay apart from the scales (without the rests
    the search's latency scan, made at the scales' first fit, settles a step off)."""
    rate_hz = 20
    t = np.arange(16 * rate_hz) / rate_hz
    rng = np.random.default_rng(0)
    blocks = np.column_stack([rng.uniform(0.1, 0.4, 17), rng.uniform(-0.8, 0.8, 17)])
    blocks[::2] = 0.0
    pose = np.full((len(t), 3), np.nan)
    pose[0] = 0.0
    commands = blocks[(t // 1.0).astype(int)]
    log = TrajectoryLog.from_tracks([VehicleTrack("pursuer0", t, pose, commands)])
    return replay_log(log, "kinematic", TRUTH)


def test_the_twin_fit_recovers_the_scales_and_the_latency(twin_log) -> None:
    result = calibrate(
        twin_log, TWIN_PARAMS, backend="kinematic", horizon_s=2.0, objective="open_loop"
    )
    fitted = {f.name: f for f in result.fits}
    for name in TWIN_PARAMS:
        assert fitted[name].identifiable, result.summary()
        assert fitted[name].value == pytest.approx(getattr(TRUTH, name), rel=0.005)
    assert result.fitted_model == "twin_fitted" and result.quality().backend == "kinematic"
    # the fitted twin predicts its own log; MuJoCo under the same values does not as well
    twin_error = result.prediction["twin_fitted"][0]
    assert twin_error < 0.002 < result.prediction["twin_nominal"][0]


def test_the_cli_fits_the_twin_and_records_it(tmp_path, twin_log, capsys) -> None:
    log_path = tmp_path / "twin.csv"
    write_log(log_path, twin_log)
    out = tmp_path / "twin_fit.toml"
    argv = ["calibrate", str(log_path), "--backend", "kinematic", "--horizon-s", "2"]
    assert main([*argv, "--objective", "open-loop", "--out", str(out)]) == 0
    written = load_params_file(out)
    assert written.calibration.backend == "kinematic"
    assert set(written.calibration.params) == set(TWIN_PARAMS)  # the default for the twin
    assert written.physics.speed_scale == pytest.approx(0.85, rel=0.01)
    assert "twin_fitted" in capsys.readouterr().out


def test_a_parameter_the_twin_lacks_is_refused_by_name(tmp_path, twin_log, capsys) -> None:
    log_path = tmp_path / "twin.csv"
    write_log(log_path, twin_log)
    argv = ["calibrate", str(log_path), "--backend", "kinematic", "--params", "wheel_friction"]
    assert main([*argv, "--out", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err
    assert "'wheel_friction' does not act in the kinematic twin" in err
    assert not (tmp_path / "x.toml").exists()
