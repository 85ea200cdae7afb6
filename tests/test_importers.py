"""Tests for siege_mj.sim2real.importers and ``siege-mj import``, on small files written here in
each source format (and, where ../shared/realdata exists, on the real logs)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from siege_mj.cli import main
from siege_mj.sim2real.importers import (
    SourceFormatError,
    import_mrclam,
    import_robotarium,
    read_columns,
)
from siege_mj.sim2real.logio import read_log

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
UNIX = 1248444175.103
MRCLAM_HEADER = "# UTIAS Multi-Robot Cooperative Localization and Mapping Dataset\n# Time [s] ...\n"


def write_mrclam(folder: Path, robot: int = 1) -> None:
    """Poses at 0, 0.02, 0.04, then a 0.5 s dropout, yaw crossing +-pi; commands at 0.02 steps,
    twice at one stamp (the second wins), first stamp 0.01 s after the first pose."""
    folder.mkdir(parents=True, exist_ok=True)
    truth = [
        (UNIX + 0.000, 1.0, 2.0, 3.13),
        (UNIX + 0.020, 1.001, 2.0, 3.141),
        (UNIX + 0.040, 1.002, 2.0, -3.14),
        (UNIX + 0.540, 1.05, 2.0, -3.10),
        (UNIX + 0.560, 1.052, 2.0, -3.09),
    ]
    odometry = [
        (UNIX + 0.010, 0.05, 0.1),
        (UNIX + 0.020, 0.06, 0.1),
        (UNIX + 0.020, 0.07, 0.2),
        (UNIX + 0.300, 0.08, 0.0),
        (UNIX + 0.560, 0.0, 0.0),
    ]
    (folder / f"Robot{robot}_Groundtruth.dat").write_text(
        MRCLAM_HEADER
        + "".join(f"{t:.3f} \t {x:.8f} \t {y:.8f} \t {a:.4f}\n" for t, x, y, a in truth)
    )
    (folder / f"Robot{robot}_Odometry.dat").write_text(
        MRCLAM_HEADER + "".join(f"{t:.3f} \t  {v:.3f} \t {w:.3f}\n" for t, v, w in odometry)
    )


def test_mrclam_merges_streams_keeps_dropouts_and_wraps_yaw(tmp_path):
    write_mrclam(tmp_path)
    log, summary = import_mrclam(tmp_path, 1)
    track = log.track("pursuer0")
    np.testing.assert_allclose(track.t, [0.0, 0.01, 0.02, 0.04, 0.3, 0.54, 0.56], atol=1e-9)
    # The shared stamps 0.02 and 0.56 are one row each, with a pose and a command.
    assert track.has_pose.tolist() == [True, False, True, True, False, True, True]
    assert track.has_cmd.tolist() == [False, True, True, False, True, False, True]
    np.testing.assert_array_equal(track.cmd[2], [0.07, 0.2])  # the later of the repeated stamp
    assert summary.repeats == 1 and summary.poses == 5 and summary.commands == 4
    assert summary.longest_pose_gap_s == pytest.approx(0.5)
    assert (track.pose[track.has_pose, 2] < math.pi).all()
    assert track.pose[2, 2] == pytest.approx(3.141)
    assert summary.origin_s == pytest.approx(UNIX)


def test_mrclam_window_starts_with_the_command_in_effect(tmp_path):
    write_mrclam(tmp_path)
    log, summary = import_mrclam(tmp_path, 1, start_s=0.03, duration_s=0.3)
    track = log.track("pursuer0")
    np.testing.assert_allclose(track.t, [0.0, 0.01, 0.27], atol=1e-9)
    np.testing.assert_array_equal(track.cmd[0], [0.07, 0.2])  # given at 0.02, held at 0.03
    assert track.has_pose.tolist() == [False, True, False]
    assert summary.origin_s == pytest.approx(UNIX + 0.03)


def test_mrclam_cli_round_trip_and_one_line_errors(tmp_path, capsys):
    write_mrclam(tmp_path / "data", robot=2)
    out = tmp_path / "log.csv"
    assert (
        main(["import", "mrclam", str(tmp_path / "data"), "--robot", "2", "--out", str(out)]) == 0
    )
    assert "5 poses and 4 commands" in capsys.readouterr().out
    assert len(read_log(out).track("pursuer0")) == 7
    # A robot the folder lacks names the file and what is there.
    assert (
        main(["import", "mrclam", str(tmp_path / "data"), "--robot", "3", "--out", str(out)]) == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Robot3_Odometry.dat" in err and "Robot2_Groundtruth.dat" in err


def test_mrclam_bad_field_names_line_and_column(tmp_path):
    path = tmp_path / "Robot1_Groundtruth.dat"
    path.write_text(MRCLAM_HEADER + f"{UNIX} 1 2 3\n{UNIX + 1} 1 x 3\n")
    with pytest.raises(SourceFormatError, match=r"line 4, column 'y': 'x' is not a finite number"):
        read_columns(path, ("time", "x", "y", "orientation"))
    path.write_text(MRCLAM_HEADER + f"{UNIX} 1 2\n")
    with pytest.raises(SourceFormatError, match="line 3: expected 4 fields"):
        read_columns(path, ("time", "x", "y", "orientation"))


def test_mrclam_time_going_back_is_an_error(tmp_path):
    write_mrclam(tmp_path)
    path = tmp_path / "Robot1_Odometry.dat"
    path.write_text(MRCLAM_HEADER + f"{UNIX + 1:.3f} 0.1 0\n{UNIX:.3f} 0.1 0\n")
    with pytest.raises(SourceFormatError, match=r"sample 2 .* is before sample 1"):
        import_mrclam(tmp_path, 1)


def write_robotarium(path: Path, robots: int = 2, steps: int = 6) -> np.ndarray:
    pose = np.zeros((3, robots, steps))
    for k in range(steps):
        pose[0, :, k] = 0.003 * k
        pose[2, :, k] = 3.1 + 0.02 * k  # crosses pi at k = 3
    pose[:, 1, 3] = pose[:, 1, 2]  # robot 2's tracker did not update at step 3
    command = np.zeros((2, robots, steps))
    command[0] = 0.1
    scipy.io.savemat(path, {"pose_data": pose, "input_data": command, "time": np.zeros((1, steps))})
    return pose


def test_robotarium_steps_stale_poses_and_robot_choice(tmp_path):
    path = tmp_path / "run.mat"
    write_robotarium(path)
    log, summary = import_robotarium(path)
    assert log.vehicles == ("pursuer0", "pursuer1")
    first, second = log.track("pursuer0"), log.track("pursuer1")
    np.testing.assert_allclose(first.t, np.arange(6) * 0.033)
    assert first.has_pose.all() and first.has_cmd.all()
    assert second.has_pose.tolist() == [True, True, True, False, True, True]
    assert summary.stale_poses == 1
    assert (first.pose[:, 2] < math.pi).all() and first.pose[4, 2] < 0  # wrapped past pi
    only, _ = import_robotarium(path, [2], step_s=0.05)
    assert only.vehicles == ("pursuer0",)
    np.testing.assert_array_equal(only.track("pursuer0").has_pose, second.has_pose)
    assert only.track("pursuer0").t[1] == pytest.approx(0.05)


def test_robotarium_errors_are_one_line(tmp_path, capsys):
    path = tmp_path / "run.mat"
    write_robotarium(path)
    out = str(tmp_path / "log.csv")
    assert main(["import", "robotarium", str(path), "--robot", "3", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--robot 3: run.mat holds robots 1..2" in err
    scipy.io.savemat(path, {"pose_data": np.zeros((3, 1, 4))})
    assert main(["import", "robotarium", str(path), "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no variable 'input_data'" in err and str(path) in err
    path.write_text("not a mat file")
    assert main(["import", "robotarium", str(path), "--out", out]) == 2
    assert "not a MATLAB v5 .mat file" in capsys.readouterr().err


def test_robotarium_cli_writes_a_log(tmp_path, capsys):
    path = tmp_path / "run.mat"
    write_robotarium(path, robots=3)
    out = tmp_path / "log.csv"
    assert main(["import", "robotarium", str(path), "--robot", "1,3", "--out", str(out)]) == 0
    assert "robot(s) 1,3" in capsys.readouterr().out
    assert read_log(out).vehicles == ("pursuer0", "pursuer1")


needs_realdata = pytest.mark.skipif(
    not REALDATA.is_dir(), reason=f"the real logs are not at {REALDATA} (see its README)"
)


@needs_realdata
def test_real_mrclam_window_imports():
    log, summary = import_mrclam(REALDATA / "mrclam" / "MRCLAM_Dataset6", 1, 20.0, 30.0)
    track = log.track("pursuer0")
    assert track.t[-1] <= 30.0 + 1e-6 and track.has_cmd[0]
    # Vicon at about 50-67 Hz, commands at 57-100 Hz, some stamps shared.
    assert 1200 < summary.poses < 2200 and summary.commands > 1500
    assert (track.has_pose & track.has_cmd).any()


@needs_realdata
def test_real_robotarium_line_run_imports():
    path = sorted((REALDATA / "robotarium_gritsbotx").glob("disturbanceLineData*.mat"))[0]
    log, summary = import_robotarium(path)
    assert len(log.vehicles) == 3 and summary.poses + summary.stale_poses == 1500
