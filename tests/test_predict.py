"""Tests for siege_mj.sim2real.predict and ``siege-mj predict``: open-loop prediction error of the
kinematic twin and MuJoCo, nominal and fitted, after each horizon."""

from __future__ import annotations

import json

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.config import ParamsFile, PhysicsParams, physics_to_toml
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, write_log
from siege_mj.sim2real.predict import prediction_benchmark, prediction_segments
from siege_mj.sim2real.replay import replay_log

RATE_HZ = 20


def command_log(seconds: float = 12.0, seed: int = 0) -> TrajectoryLog:
    """Commands changing every second (forward speed and turn rate), at rest until 0.5 s, rows at
    20 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(seconds * RATE_HZ)) / RATE_HZ
    blocks = np.column_stack([rng.uniform(0.1, 0.4, 13), rng.uniform(-0.8, 0.8, 13)])
    blocks[0] = 0.0  # at rest for the first anchor, whose start speed is then known exactly
    cmd = blocks[((t + 0.5) // 1.0).astype(int)]  # changes at half seconds, between anchors
    pose = np.full((len(t), 3), np.nan)
    pose[0] = 0.0
    return TrajectoryLog.from_tracks([VehicleTrack("pursuer0", t, pose, cmd)])


@pytest.fixture(scope="module")
def latency_log() -> TrajectoryLog:
    """What MuJoCo makes of the commands with a 0.2 s actuation latency."""
    return replay_log(command_log(), "mujoco", PhysicsParams(actuation_latency_s=0.2))


def test_the_twin_predicts_its_own_log_exactly():
    log = replay_log(command_log(), "kinematic")
    nominal = ParamsFile(PhysicsParams(), None)
    result = prediction_benchmark(log, nominal, nominal, (1, 2, 5), models=("kinematic_nominal",))
    for err in result.errors["kinematic_nominal"].values():
        assert err.position_rmse_m < 1e-9 and err.heading_rmse_rad < 1e-9
    assert [e.segments for e in result.errors["kinematic_nominal"].values()] == [11, 10, 7]


@pytest.mark.parametrize(
    "hidden",
    [{"actuation_latency_s": 0.2}, {"speed_scale": 0.8, "yaw_rate_scale": 1.15}],
    ids=["latency", "scales"],
)
def test_the_fitted_physics_predicts_better_in_both_models(hidden, latency_log):
    truth = PhysicsParams(**hidden)
    log = (
        latency_log
        if "actuation_latency_s" in hidden
        else replay_log(command_log(), "mujoco", truth)
    )
    nominal = ParamsFile(PhysicsParams(), None)
    fitted = ParamsFile(truth, None)
    result = prediction_benchmark(log, nominal, fitted, (1, 2, 5))
    for key in ("1", "2", "5"):
        e = {model: result.errors[model][key].position_rmse_m for model in result.errors}
        # MuJoCo with the log's own physics leaves only the start-speed estimate's error.
        assert e["mujoco_fitted"] < 0.2 * e["mujoco_nominal"], (key, e)
        assert e["kinematic_fitted"] < e["kinematic_nominal"], (key, e)
        assert e["mujoco_fitted"] < 0.005


def test_horizons_past_the_log_and_dropouts_are_not_scored():
    log = replay_log(command_log(6.0), "kinematic")
    found = prediction_segments(log, (1, 10), stride_s=1.0)
    assert found.scored[:, 0].all() and not found.scored[:, 1].any()
    track = log.track("pursuer0")
    pose = track.pose.copy()
    pose[(track.t > 2.9) & (track.t < 3.3)] = np.nan  # a tracker dropout around t = 3
    dropped = TrajectoryLog.from_tracks([VehicleTrack("pursuer0", track.t, pose, track.cmd)])
    found = prediction_segments(dropped, (1,), stride_s=1.0)
    anchors = [s.times_s[0] for s in found.segments]
    assert 2.0 not in anchors or not found.scored[anchors.index(2.0), 0]


def test_predict_cli_json(tmp_path, capsys, latency_log):
    log, fitted, out = tmp_path / "log.csv", tmp_path / "fit.toml", tmp_path / "p.json"
    write_log(log, latency_log)
    fitted.write_text(physics_to_toml(PhysicsParams(actuation_latency_s=0.2)))
    argv = ["predict", str(log), "--params", str(fitted), "--horizons", "1,2,20"]
    assert main([*argv, "--json", str(out)]) == 0
    assert "| mujoco_fitted |" in capsys.readouterr().out
    result = json.loads(out.read_text())
    models = result["models"]
    assert set(models) == {
        "kinematic_nominal",
        "kinematic_fitted",
        "mujoco_nominal",
        "mujoco_fitted",
    }
    assert models["mujoco_fitted"]["1"]["segments"] == 11
    assert result["per_vehicle"]["pursuer0"]["mujoco_fitted"]["1"] == models["mujoco_fitted"]["1"]
    assert models["mujoco_fitted"]["2"]["position_rmse_m"] < 0.005
    assert models["kinematic_nominal"]["20"] == {
        "position_rmse_m": None,
        "heading_rmse_rad": None,
        "segments": 0,
        "position_median_m": None,
    }
    assert main(["predict", str(log), "--horizons", "0,1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--horizons" in err


def test_twin_params_give_the_fitted_twin_its_own_fit(tmp_path, capsys):
    """--twin-params: kinematic_fitted runs that file's physics, mujoco_fitted --params'."""
    truth = PhysicsParams(actuation_latency_s=0.15, speed_scale=0.9, yaw_rate_scale=1.1)
    log, twin, out = tmp_path / "log.csv", tmp_path / "twin.toml", tmp_path / "p.json"
    write_log(log, replay_log(command_log(), "kinematic", truth))
    twin.write_text(physics_to_toml(truth))
    argv = ["predict", str(log), "--twin-params", str(twin), "--horizons", "1,2"]
    assert main([*argv, "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    models = result["models"]
    assert result["twin_params"] == str(twin)
    for horizon in ("1", "2"):
        assert models["kinematic_fitted"][horizon]["position_rmse_m"] < 1e-9
        # without --params the MuJoCo "fitted" model is the nominal one
        assert models["mujoco_fitted"][horizon] == models["mujoco_nominal"][horizon]
    assert main(["predict", str(log), "--twin-params", str(tmp_path / "none.toml")]) == 2
    assert "none.toml" in capsys.readouterr().err
