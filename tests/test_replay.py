"""`siege-mj replay`: open-loop replay of command files, and the installed wheel carrying its assets."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, read_log
from siege_mj.sim2real.replay import replay_log

EXAMPLE = Path(__file__).resolve().parents[1] / "siege_mj" / "assets" / "examples" / "commands.csv"


@pytest.mark.parametrize("backend", ["mujoco", "kinematic"])
def test_replay_cli_writes_a_trajectory_in_the_log_format(tmp_path, backend, capsys):
    out = tmp_path / "traj.csv"
    assert main(["replay", str(EXAMPLE), "--backend", backend, "--out", str(out)]) == 0
    commands, trajectory = read_log(EXAMPLE), read_log(out)
    assert trajectory.vehicles == commands.vehicles
    for name in commands.vehicles:
        np.testing.assert_array_equal(trajectory.track(name).t, commands.track(name).t)
        np.testing.assert_array_equal(trajectory.track(name).cmd, commands.track(name).cmd)
        np.testing.assert_allclose(
            trajectory.track(name).pose[0], commands.track(name).pose[0], atol=1e-3
        )
    # pursuer0 drives straight at 0.3 m/s for 9.9 s.
    assert trajectory.track("pursuer0").pose[-1, 0] == pytest.approx(2.97, abs=0.03)
    assert "4 vehicle(s)" in capsys.readouterr().out


def test_kinematic_replay_ignores_later_poses_and_holds_commands():
    t = np.array([0.0, 0.5, 1.0])
    track = VehicleTrack(
        name="pursuer3",
        t=t,
        pose=np.array([[1.0, 2.0, 0.0], [9.0, 9.0, 9.0], [9.0, 9.0, 9.0]]),
        cmd=np.array([[0.2, 0.0], [0.0, 0.0], [0.0, 0.0]]),
    )
    result = replay_log(TrajectoryLog({"pursuer3": track}), backend="kinematic")
    np.testing.assert_allclose(result.track("pursuer3").pose[:, 0], [1.0, 1.1, 1.1])


def test_vehicles_on_different_time_grids(tmp_path):
    a = VehicleTrack(
        name="pursuer0",
        t=np.array([0.0, 0.3, 0.6]),
        pose=np.zeros((3, 3)),
        cmd=np.tile([0.1, 0.0], (3, 1)),
    )
    b = VehicleTrack(
        name="target",
        t=np.array([0.0, 0.25, 0.5]),
        pose=np.tile([0.0, 1.0, 0.0], (3, 1)),
        cmd=np.tile([0.2, 0.0], (3, 1)),
    )
    result = replay_log(TrajectoryLog({"pursuer0": a, "target": b}), backend="kinematic")
    np.testing.assert_allclose(result.track("pursuer0").pose[:, 0], [0.0, 0.03, 0.06])
    np.testing.assert_allclose(result.track("target").pose[:, 0], [0.0, 0.05, 0.1])


def test_malformed_command_file_exits_2_naming_row_and_column(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text(
        "t,vehicle,x,y,yaw,cmd_v,cmd_w\n0,pursuer0,0,0,0,0.3,0\n0.1,pursuer0,0,0,0,nan,0\n"
    )
    assert main(["replay", str(bad), "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert "bad.csv line 3" in err and "cmd_v" in err


def test_unknown_physics_key_exits_2_naming_it(tmp_path, capsys):
    params = tmp_path / "p.toml"
    params.write_text("[physics]\nwheel_grip = 0.5\n")
    assert (
        main(["replay", str(EXAMPLE), "--params", str(params), "--out", str(tmp_path / "o.csv")])
        == 2
    )
    assert "'wheel_grip'" in capsys.readouterr().err


def test_params_change_the_simulation(tmp_path):
    params = tmp_path / "slippery.toml"
    params.write_text("[physics]\nwheel_friction = 0.02\n")
    nominal, slippery = tmp_path / "n.csv", tmp_path / "s.csv"
    assert main(["replay", str(EXAMPLE), "--out", str(nominal)]) == 0
    assert main(["replay", str(EXAMPLE), "--params", str(params), "--out", str(slippery)]) == 0
    end_nominal = read_log(nominal).track("pursuer2").pose[-1]
    end_slippery = read_log(slippery).track("pursuer2").pose[-1]
    assert np.linalg.norm(end_nominal[:2] - end_slippery[:2]) > 0.05


@pytest.mark.slow
def test_built_wheel_ships_the_assets_and_replays_outside_the_repo(tmp_path):
    repo = Path(__file__).resolve().parents[1]
    wheel_dir, target = tmp_path / "wheel", tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(wheel_dir),
            str(repo),
        ],
        check=True,
    )
    wheel = next(wheel_dir.glob("siege_mj-*.whl"))
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
    )
    commands = tmp_path / "commands.csv"
    commands.write_text(EXAMPLE.read_text())
    env = {**os.environ, "PYTHONPATH": str(target)}
    script = (
        "import siege_mj, sys; from siege_mj.cli import main; "
        f"assert siege_mj.__file__.startswith({str(target)!r}), siege_mj.__file__; "
        "sys.exit(main(['replay', 'commands.csv', '--out', 'traj.csv']))"
    )
    subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env, check=True)
    assert len(read_log(tmp_path / "traj.csv").track("target").t) == 100
