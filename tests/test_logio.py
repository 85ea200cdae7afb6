"""Tests for siege_mj.sim2real.logio: the CSV log format of docs/design.md section 2."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from siege_mj.sim.scene import validate_vehicle_name
from siege_mj.sim2real.logio import (
    COLUMNS,
    LogFormatError,
    TrajectoryLog,
    VehicleTrack,
    read_log,
    write_log,
)

HEADER = "t,vehicle,x,y,yaw,cmd_v,cmd_w"


def write_text(tmp_path, text: str, name: str = "log.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def read_error(path, **kwargs) -> str:
    with pytest.raises(LogFormatError) as info:
        read_log(path, **kwargs)
    return str(info.value)


def assert_where(msg: str, path, line: int | None = None, column: str | None = None) -> None:
    """The message starts with exactly the file, line and column it should name."""
    where = str(path)
    if line is not None:
        where += f" line {line}"
    if column is not None:
        where += f", column {column!r}"
    assert msg.startswith(where + ": "), msg


def make_track(name: str, t, seed: int) -> VehicleTrack:
    rng = np.random.default_rng(seed)
    k = len(t)
    return VehicleTrack(name, np.asarray(t), rng.normal(size=(k, 3)) * 3.7, rng.normal(size=(k, 2)))


def assert_same_track(a: VehicleTrack, b: VehicleTrack) -> None:
    assert a.name == b.name
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.pose, b.pose)
    np.testing.assert_array_equal(a.cmd, b.cmd)


# --- round trip and layout ------------------------------------------------------------------


def test_columns_are_the_design_header():
    assert COLUMNS == ("t", "vehicle", "x", "y", "yaw", "cmd_v", "cmd_w")


def test_round_trip_multiple_vehicles_different_time_grids(tmp_path):
    tracks = [
        make_track("target", [0.05, 0.15, 0.25, 0.35], seed=1),
        make_track("pursuer0", [0.0, 0.1, 0.2], seed=2),
        make_track("pursuer10", [0.0, 1 / 3, 2 / 3, 1234.56789012345], seed=3),
        VehicleTrack(
            "pursuer2",
            np.array([1e-12, 0.1 + 0.2]),
            np.array([[math.pi, -1e-300, 1e300], [-0.0, 5e-324, 2.0**-30]]),
            np.array([[1 / 7, -2 / 3], [0.0, 1.0]]),
        ),
    ]
    path = tmp_path / "out.csv"
    write_log(path, tracks)
    log = read_log(path)
    assert set(log.vehicles) == {tr.name for tr in tracks}
    for tr in tracks:
        # repr formatting: exact, not merely close, so calibration sees the very same numbers.
        assert_same_track(log.track(tr.name), tr)


def test_round_trip_of_a_read_log_is_identical(tmp_path):
    first = tmp_path / "a.csv"
    write_log(first, [make_track("pursuer1", [0.0, 0.5], 4), make_track("target", [0.2, 0.3], 5)])
    log = read_log(first)
    second = tmp_path / "b.csv"
    write_log(second, log)
    assert second.read_text() == first.read_text()


def test_write_sorts_by_time_then_pursuer_index_then_target(tmp_path):
    tracks = [
        make_track("target", [0.0, 0.2], 1),
        make_track("pursuer10", [0.0, 0.1], 2),
        make_track("pursuer2", [0.0, 0.1, 0.2], 3),
        make_track("pursuer0", [0.1, 0.2], 4),
    ]
    path = tmp_path / "sorted.csv"
    write_log(path, tracks)
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER
    rows = [(line.split(",")[0], line.split(",")[1]) for line in lines[1:]]
    assert rows == [
        ("0.0", "pursuer2"),
        ("0.0", "pursuer10"),
        ("0.0", "target"),
        ("0.1", "pursuer0"),
        ("0.1", "pursuer2"),
        ("0.1", "pursuer10"),
        ("0.2", "pursuer0"),
        ("0.2", "pursuer2"),
        ("0.2", "target"),
    ]
    # Reading keeps first appearance in the file.
    assert read_log(path).vehicles == ("pursuer2", "pursuer10", "target", "pursuer0")


def test_read_interleaved_rows_groups_per_vehicle_in_order_of_appearance(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n"
        "0.5,target,5,6,0.5,0,0\n"
        "0.0,pursuer1,1,2,0.1,0.2,0.3\n"
        "0.7,target,7,8,0.7,1,1\n"
        "0.3,pursuer1,3,4,0.4,0.5,0.6\n"
        "0.9,target,9,10,0.9,2,2\n",
    )
    log = read_log(path)
    assert log.vehicles == ("target", "pursuer1")
    target = log.track("target")
    np.testing.assert_array_equal(target.t, [0.5, 0.7, 0.9])
    np.testing.assert_array_equal(target.pose, [[5, 6, 0.5], [7, 8, 0.7], [9, 10, 0.9]])
    np.testing.assert_array_equal(target.cmd, [[0, 0], [1, 1], [2, 2]])
    p1 = log.track("pursuer1")
    np.testing.assert_array_equal(p1.t, [0.0, 0.3])
    np.testing.assert_array_equal(p1.pose, [[1, 2, 0.1], [3, 4, 0.4]])
    np.testing.assert_array_equal(p1.cmd, [[0.2, 0.3], [0.5, 0.6]])
    assert p1.t.dtype == np.float64 and p1.pose.shape == (2, 3) and p1.cmd.shape == (2, 2)


def test_column_order_does_not_matter(tmp_path):
    canonical = write_text(
        tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n1,target,6,7,8,9,10\n", name="canonical.csv"
    )
    shuffled = write_text(
        tmp_path,
        "cmd_w,yaw,vehicle,y,t,cmd_v,x\n5,3,target,2,0,4,1\n10,8,target,7,1,9,6\n",
        name="shuffled.csv",
    )
    assert_same_track(read_log(shuffled).track("target"), read_log(canonical).track("target"))


def test_header_whitespace_bom_and_trailing_blank_lines_are_accepted(tmp_path):
    path = tmp_path / "excel.csv"
    text = (
        "t, vehicle, x, y, yaw, cmd_v, cmd_w\r\n"
        "0,target,1,2,3,4,5\r\n"
        "1, target ,1,2,3,4,5\r\n"
        "\r\n\n"
    )
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    np.testing.assert_array_equal(read_log(path).track("target").t, [0.0, 1.0])


def test_read_arrays_are_read_only(tmp_path):
    path = write_text(tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n1,target,6,7,8,9,10\n")
    track = read_log(path).track("target")
    for a in (track.t, track.pose, track.cmd):
        assert not a.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 99.0


def test_track_copies_its_inputs():
    t = np.array([0.0, 1.0])
    pose = np.zeros((2, 3))
    track = VehicleTrack("target", t, pose, np.zeros((2, 2)))
    t[1] = 5.0
    pose[0, 0] = 5.0
    assert track.t[1] == 1.0 and track.pose[0, 0] == 0.0
    assert t.flags.writeable  # the caller's array is left alone


def test_track_rejects_bad_shapes_names_and_times():
    with pytest.raises(ValueError, match="pose"):
        VehicleTrack("target", np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="unknown vehicle name"):
        VehicleTrack("pursuer01", np.zeros(1), np.zeros((1, 3)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="strictly increasing"):
        VehicleTrack("target", np.array([0.0, 0.0]), np.zeros((2, 3)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        VehicleTrack("target", np.array([np.nan]), np.zeros((1, 3)), np.zeros((1, 2)))


def test_track_lookup_error_lists_known_vehicles(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n0,target,1,2,3,4,5\n1,target,6,7,8,9,10\n0,pursuer0,0,0,0,0,0\n"
        "1,pursuer0,0,0,0,0,0\n",
    )
    with pytest.raises(KeyError, match=r"pursuer3.*target, pursuer0"):
        read_log(path).track("pursuer3")


def test_log_is_a_snapshot_of_the_given_dict():
    track = make_track("target", [0.0, 1.0], 0)
    tracks = {"target": track}
    log = TrajectoryLog(tracks)
    tracks["pursuer0"] = make_track("pursuer0", [0.0, 1.0], 1)
    assert log.vehicles == ("target",)
    with pytest.raises(ValueError, match="named"):
        TrajectoryLog({"pursuer0": track})


# --- writing ----------------------------------------------------------------------------------


def test_write_accepts_a_generator_and_creates_parent_directories(tmp_path):
    path = tmp_path / "deep" / "er" / "log.csv"
    write_log(path, (make_track(n, [0.0, 1.0], i) for i, n in enumerate(["pursuer0", "target"])))
    assert read_log(path).vehicles == ("pursuer0", "target")
    assert os.listdir(path.parent) == ["log.csv"]  # no temp file left behind


def test_write_rejects_duplicate_and_missing_tracks(tmp_path):
    track = make_track("target", [0.0, 1.0], 0)
    with pytest.raises(ValueError, match="duplicate"):
        write_log(tmp_path / "dup.csv", [track, track])
    with pytest.raises(ValueError, match="no tracks"):
        write_log(tmp_path / "none.csv", [])
    assert not list(tmp_path.iterdir())


def test_write_is_atomic_when_the_final_rename_fails(tmp_path, monkeypatch):
    path = tmp_path / "log.csv"
    write_log(path, [make_track("target", [0.0, 1.0], 0)])
    before = path.read_bytes()

    def broken_replace(src, dst):
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk on fire"):
        write_log(path, [make_track("pursuer0", [0.0, 2.0], 1)])
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["log.csv"]


# --- errors: one per kind, each naming file, line and column ----------------------------------


def test_error_is_a_value_error():
    assert issubclass(LogFormatError, ValueError)


def test_not_a_number_message_matches_the_documented_example(tmp_path):
    rows = "".join(f"{i},target,0,0,0,0,0\n" for i in range(5))
    path = write_text(tmp_path, f"{HEADER}\n{rows}5,target,0,0,abc,0,0\n", name="commands.csv")
    assert read_error(path) == f"{path} line 7, column 'yaw': 'abc' is not a number"


def test_empty_time_is_not_a_number(tmp_path):
    path = write_text(tmp_path, f"{HEADER}\n,target,1,2,3,4,5\n")
    assert read_error(path) == f"{path} line 2, column 't': '' is not a number"


@pytest.mark.parametrize("bad", ["nan", "NaN", "inf", "-inf", "Infinity", "1e999"])
@pytest.mark.parametrize("column", ["t", "x", "y", "yaw", "cmd_v", "cmd_w"])
def test_nan_and_inf_are_rejected_naming_the_column(tmp_path, column, bad):
    values = dict(zip(COLUMNS, ["1", "target", "1", "2", "3", "4", "5"], strict=True))
    values[column] = bad
    path = write_text(tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n{','.join(values.values())}\n")
    msg = read_error(path)
    assert_where(msg, path, 3, column)
    assert "not finite" in msg


def test_empty_file(tmp_path):
    path = write_text(tmp_path, "")
    msg = read_error(path)
    assert_where(msg, path)
    assert "empty file" in msg


@pytest.mark.parametrize("first_line", ["", "0,target,1,2,3,4,5"])
def test_no_header(tmp_path, first_line):
    path = write_text(tmp_path, f"{first_line}\n0,target,1,2,3,4,5\n1,target,1,2,3,4,5\n")
    msg = read_error(path)
    assert_where(msg, path, 1)
    assert "no header" in msg


def test_missing_columns_are_all_named(tmp_path):
    path = write_text(tmp_path, "t,vehicle,x,y,cmd_v\n0,target,1,2,3\n")
    msg = read_error(path)
    assert_where(msg, path, 1)
    assert "missing required columns ['yaw', 'cmd_w']" in msg
    assert "unknown" not in msg


def test_unknown_extra_columns_are_named(tmp_path):
    path = write_text(tmp_path, f"{HEADER},note,speed\n0,target,1,2,3,4,5,hi,3\n")
    msg = read_error(path)
    assert_where(msg, path, 1)
    assert "unknown extra columns ['note', 'speed']" in msg
    assert "missing" not in msg


def test_typo_in_column_name_reports_both_missing_and_unknown(tmp_path):
    path = write_text(tmp_path, "t,vehicle,x,y,yaw,cmd_v,cmd_W\n0,target,1,2,3,4,5\n")
    msg = read_error(path)
    assert_where(msg, path, 1)
    assert "missing required columns ['cmd_w']" in msg
    assert "unknown extra columns ['cmd_W']" in msg


def test_duplicate_column(tmp_path):
    path = write_text(tmp_path, f"{HEADER},x\n0,target,1,2,3,4,5,6\n")
    msg = read_error(path)
    assert_where(msg, path, 1)
    assert "duplicate columns ['x']" in msg


@pytest.mark.parametrize("row", ["1,target,1,2,3,4", "1,target,1,2,3,4,5,6"])
def test_wrong_number_of_fields(tmp_path, row):
    path = write_text(tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n{row}\n")
    msg = read_error(path)
    assert_where(msg, path, 3)
    assert f"expected 7 fields, got {len(row.split(','))}" in msg


@pytest.mark.parametrize("name", ["pursuer01", "Target", "pursuer", "pursuer-1", "evader", ""])
def test_unknown_vehicle_uses_the_scene_message(tmp_path, name):
    path = write_text(tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n0,{name},1,2,3,4,5\n")
    msg = read_error(path)
    assert_where(msg, path, 3, "vehicle")
    with pytest.raises(ValueError) as expected:
        validate_vehicle_name(name)
    assert msg.endswith(str(expected.value))


def test_time_going_backwards_names_the_line_and_the_previous_time(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n"
        "0.0,target,0,0,0,0,0\n"
        "0.2,pursuer0,0,0,0,0,0\n"  # line 3: pursuer0's previous row
        "0.5,target,0,0,0,0,0\n"
        "0.1,pursuer0,0,0,0,0,0\n",  # line 5: goes back in time
    )
    msg = read_error(path)
    assert_where(msg, path, 5, "t")
    assert "t=0.1 of vehicle 'pursuer0' is before its previous t=0.2 (line 3)" in msg


def test_duplicated_time_is_rejected(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n0.0,target,0,0,0,0,0\n0.25,target,0,0,0,0,0\n0.25,target,1,1,1,1,1\n",
    )
    msg = read_error(path)
    assert_where(msg, path, 4, "t")
    assert "t=0.25 of vehicle 'target' duplicates its previous t=0.25 (line 3)" in msg


def test_same_time_pose_and_command_rows_merge(tmp_path):
    # A tracker's pose row and a command logger's row of one instant, in either order.
    path = write_text(
        tmp_path,
        f"{HEADER}\n0.0,pursuer0,0,0,0,,\n0.0,pursuer0,,,,0.3,0.1\n"
        "0.5,pursuer0,,,,0.2,0.0\n0.5,pursuer0,0.1,0.0,0.05,,\n1.0,pursuer0,0.2,0.0,0.05,,\n",
    )
    track = read_log(path).track("pursuer0")
    np.testing.assert_array_equal(track.t, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(track.pose[:2], [[0, 0, 0], [0.1, 0.0, 0.05]])
    np.testing.assert_array_equal(track.cmd[:2], [[0.3, 0.1], [0.2, 0.0]])
    assert not track.has_cmd[2]


def test_same_time_rows_giving_one_group_twice_are_rejected(tmp_path):
    path = write_text(
        tmp_path, f"{HEADER}\n0.0,pursuer0,0,0,0,,\n0.0,pursuer0,,,,0.3,0.1\n0.0,pursuer0,1,1,1,,\n"
    )
    msg = read_error(path)
    assert_where(msg, path, 4, "t")
    assert "duplicates its previous t=0.0 (line 3)" in msg
    assert "may only split the pose and the command" in msg


def test_same_time_for_different_vehicles_is_fine(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n0,target,0,0,0,0,0\n0,pursuer0,0,0,0,0,0\n"
        "1,pursuer0,0,0,0,0,0\n1,target,0,0,0,0,0\n",
    )
    assert read_log(path).vehicles == ("target", "pursuer0")


def test_negative_time(tmp_path):
    path = write_text(tmp_path, f"{HEADER}\n-0.5,target,0,0,0,0,0\n0,target,0,0,0,0,0\n")
    msg = read_error(path)
    assert_where(msg, path, 2, "t")
    assert "negative time -0.5" in msg


def test_vehicle_with_too_few_rows(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n0,target,0,0,0,0,0\n0,pursuer1,0,0,0,0,0\n1,target,0,0,0,0,0\n",
    )
    msg = read_error(path)
    assert_where(msg, path, 3, "vehicle")
    assert "'pursuer1' has 1 row(s): too short" in msg
    assert read_log(path, min_rows_per_vehicle=1).vehicles == ("target", "pursuer1")
    msg3 = read_error(path, min_rows_per_vehicle=3)
    assert_where(msg3, path, 2, "vehicle")
    assert "'target' has 2 row(s): too short" in msg3 and "at least 3" in msg3


def test_min_rows_must_be_positive(tmp_path):
    path = write_text(tmp_path, f"{HEADER}\n0,target,0,0,0,0,0\n")
    with pytest.raises(ValueError, match="min_rows_per_vehicle"):
        read_log(path, min_rows_per_vehicle=0)


@pytest.mark.parametrize("tail", ["", "\n", "\n\n  \n"])
def test_no_data_rows(tmp_path, tail):
    path = write_text(tmp_path, f"{HEADER}\n{tail}")
    msg = read_error(path)
    assert_where(msg, path)
    assert "no data rows" in msg


def test_blank_line_inside_the_data(tmp_path):
    path = write_text(tmp_path, f"{HEADER}\n0,target,0,0,0,0,0\n\n1,target,0,0,0,0,0\n")
    msg = read_error(path)
    assert_where(msg, path, 3)
    assert "blank line" in msg


def test_row_of_empty_fields_is_not_taken_for_a_blank_line(tmp_path):
    path = write_text(tmp_path, f"{HEADER}\n0,target,0,0,0,0,0\n1,target,0,0,0,0,0\n,,,,,,\n")
    msg = read_error(path)
    assert_where(msg, path, 4, "vehicle")


def test_line_numbers_count_physical_lines_of_quoted_fields(tmp_path):
    path = write_text(tmp_path, f'{HEADER}\n0,target,0,0,0,0,0\n1,"tar\nget",0,0,0,0,0\n')
    msg = read_error(path)
    assert_where(msg, path, 3, "vehicle")  # where the row starts


def test_not_utf8(tmp_path):
    path = tmp_path / "binary.csv"
    path.write_bytes(HEADER.encode() + b"\n0,target,\xff\xfe,0,0,0,0\n")
    msg = read_error(path)
    assert_where(msg, path)
    assert "UTF-8" in msg


def test_path_given_as_str_is_named_as_given(tmp_path):
    path = write_text(tmp_path, f"{HEADER}\n0,target,x,0,0,0,0\n")
    msg = read_error(str(path))
    assert_where(msg, str(path), 2, "x")


# --- sparse rows: poses and commands logged as separate streams ------------------------------

NAN3, NAN2 = [np.nan] * 3, [np.nan] * 2


def test_pose_only_rows_hold_the_previous_command(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n"
        "0.0,target,0,0,0,0.3,0.1\n"
        "0.1,target,0.03,0,0.01,,\n"
        "0.2,target,0.06,0,0.02, , \n"  # whitespace-only is empty too
        "0.3,target,0.09,0,0.03,0.2,0\n"
        "0.4,target,0.11,0,0.03,,\n",
    )
    track = read_log(path).track("target")
    np.testing.assert_array_equal(track.has_pose, [True] * 5)
    np.testing.assert_array_equal(track.has_cmd, [True, False, False, True, False])
    np.testing.assert_array_equal(track.pose[:, 0], [0, 0.03, 0.06, 0.09, 0.11])
    np.testing.assert_array_equal(
        track.cmd, [[0.3, 0.1], NAN2, NAN2, [0.2, 0.0], NAN2]
    )  # NaN rows compare equal here
    np.testing.assert_array_equal(
        track.held_cmd, [[0.3, 0.1], [0.3, 0.1], [0.3, 0.1], [0.2, 0.0], [0.2, 0.0]]
    )


def test_command_only_rows(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n0.0,pursuer0,1,2,0.5,0.1,0\n0.5,pursuer0,,,,0.2,0.3\n1.0,pursuer0,1.1,2,0.6,,\n",
    )
    track = read_log(path).track("pursuer0")
    np.testing.assert_array_equal(track.has_pose, [True, False, True])
    np.testing.assert_array_equal(track.has_cmd, [True, True, False])
    assert np.isnan(track.pose[1]).all()
    np.testing.assert_array_equal(track.pose[[0, 2]], [[1, 2, 0.5], [1.1, 2, 0.6]])
    np.testing.assert_array_equal(track.held_cmd, [[0.1, 0], [0.2, 0.3], [0.2, 0.3]])


def test_commands_at_5hz_and_poses_at_20hz_interleaved(tmp_path):
    """A command stream at 5 Hz starting at 0.02 s, a pose stream at 20 Hz from 0 s, merged."""
    pose_t = [round(0.05 * k, 2) for k in range(21)]
    cmd_t = [round(0.02 + 0.2 * k, 2) for k in range(5)]
    rows = [(t, f"{t},target,{t},0,0,,") for t in pose_t]
    rows += [(t, f"{t},target,,,,{k / 10},-{k / 10}") for k, t in enumerate(cmd_t)]
    path = write_text(tmp_path, HEADER + "\n" + "".join(r + "\n" for _, r in sorted(rows)))
    track = read_log(path).track("target")
    np.testing.assert_array_equal(track.t, sorted(pose_t + cmd_t))
    np.testing.assert_array_equal(track.t[track.has_pose], pose_t)
    np.testing.assert_array_equal(track.t[track.has_cmd], cmd_t)
    assert not (track.has_pose & track.has_cmd).any()
    np.testing.assert_array_equal(track.pose[track.has_pose, 0], pose_t)
    # In effect at each row: the latest command at or before it, (0, 0) before the first.
    latest = np.searchsorted(cmd_t, track.t, side="right") - 1
    expected = np.where((latest >= 0)[:, None], np.c_[latest / 10, -latest / 10], 0.0)
    np.testing.assert_array_equal(track.held_cmd, expected)
    assert track.held_cmd[0].tolist() == [0.0, 0.0]  # t=0: pose only, not yet commanded


def test_irregular_pose_times_and_a_2s_gap(tmp_path):
    pose_t = [0.0, 0.07, 0.19, 0.2, 2.2, 2.23, 2.4]  # irregular, and nothing for 2 s
    rows = [f"{t},pursuer1,{t},1,0,,\n" for t in pose_t]
    rows[0] = "0.0,pursuer1,0.0,1,0,0.4,0\n"
    path = write_text(tmp_path, HEADER + "\n" + "".join(rows))
    track = read_log(path).track("pursuer1")
    np.testing.assert_array_equal(track.t, pose_t)
    np.testing.assert_array_equal(track.pose[:, 0], pose_t)
    assert track.has_pose.all() and track.has_cmd.tolist() == [True] + [False] * 6
    np.testing.assert_array_equal(track.held_cmd, np.tile([0.4, 0.0], (7, 1)))


def test_two_vehicles_with_different_time_stamps(tmp_path):
    path = write_text(
        tmp_path,
        f"{HEADER}\n"
        "0.0,pursuer0,0,0,0,0.1,0\n"
        "0.03,target,1,1,0,,\n"  # the target is not commanded until 0.31 s
        "0.25,pursuer0,0.02,0,0,,\n"
        "0.31,target,,,,0.2,0.5\n"
        "0.5,pursuer0,,,,0.3,0\n"
        "0.62,target,1.05,1,0.1,,\n",
    )
    log = read_log(path)
    assert log.vehicles == ("pursuer0", "target")
    p0, target = log.track("pursuer0"), log.track("target")
    np.testing.assert_array_equal(p0.t, [0.0, 0.25, 0.5])
    np.testing.assert_array_equal(p0.has_pose, [True, True, False])
    np.testing.assert_array_equal(p0.held_cmd, [[0.1, 0], [0.1, 0], [0.3, 0]])
    np.testing.assert_array_equal(target.t, [0.03, 0.31, 0.62])
    np.testing.assert_array_equal(target.has_pose, [True, False, True])
    np.testing.assert_array_equal(target.held_cmd, [[0, 0], [0.2, 0.5], [0.2, 0.5]])


@pytest.mark.parametrize(
    ("cells", "column", "given"),
    [
        ("1,,3", "y", "x"),
        (",2,3", "x", "y"),
        (",,3", "x", "yaw"),
        ("1, ,", "y", "x"),
    ],
)
def test_partial_pose_cells(tmp_path, cells, column, given):
    path = write_text(tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n1,target,{cells},4,5\n")
    assert read_error(path) == (
        f"{path} line 3, column {column!r}: empty while {given!r} is given: pose cells "
        "(x, y, yaw) must be all given or all empty"
    )


@pytest.mark.parametrize(
    ("cells", "column", "given"), [("4,", "cmd_w", "cmd_v"), (" ,5", "cmd_v", "cmd_w")]
)
def test_partial_cmd_cells(tmp_path, cells, column, given):
    path = write_text(tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n1,target,,,,{cells}\n")
    assert read_error(path) == (
        f"{path} line 3, column {column!r}: empty while {given!r} is given: command cells "
        "(cmd_v, cmd_w) must be all given or all empty"
    )


def test_partial_cells_are_named_in_a_shuffled_header(tmp_path):
    path = write_text(tmp_path, "cmd_w,yaw,vehicle,y,t,cmd_v,x\n5,,target,,0,4,1\n")
    assert read_error(path) == (
        f"{path} line 2, column 'y': empty while 'x' is given: pose cells (x, y, yaw) must be "
        "all given or all empty"
    )


@pytest.mark.parametrize("cells", [",,,,", " , ,\t, ,  "])
def test_row_with_neither_pose_nor_command(tmp_path, cells):
    path = write_text(tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n1,target,{cells}\n")
    assert read_error(path) == f"{path} line 3: row has neither a pose nor a command"


def test_a_given_cell_of_a_sparse_row_is_still_checked(tmp_path):
    path = write_text(tmp_path, f"{HEADER}\n0,target,1,2,3,4,5\n1,target,,,,nan,0\n")
    assert read_error(path) == f"{path} line 3, column 'cmd_v': 'nan' is not finite"


def test_round_trip_of_a_sparse_log_is_bit_for_bit(tmp_path):
    tracks = [
        VehicleTrack(
            "pursuer0",
            np.array([0.0, 0.1, 1 / 3, 2.5]),
            np.array([[0.1, -0.0, math.pi], NAN3, [1e-300, 2.0, -1.0], [5e-324, 0.0, 7.0]]),
            np.array([[1 / 7, 0.0], [0.2, -0.3], NAN2, NAN2]),
        ),
        VehicleTrack(
            "target",
            np.array([0.05, 0.1]),
            np.array([NAN3, [1.0, 2.0, 3.0]]),
            np.array([[0.0, 0.1], NAN2]),
        ),
    ]
    first = tmp_path / "a.csv"
    write_log(first, tracks)
    assert first.read_text().splitlines() == [
        HEADER,
        "0.0,pursuer0,0.1,-0.0,3.141592653589793,0.14285714285714285,0.0",
        "0.05,target,,,,0.0,0.1",
        "0.1,pursuer0,,,,0.2,-0.3",
        "0.1,target,1.0,2.0,3.0,,",
        "0.3333333333333333,pursuer0,1e-300,2.0,-1.0,,",
        "2.5,pursuer0,5e-324,0.0,7.0,,",
    ]
    log = read_log(first)
    for tr in tracks:
        back = log.track(tr.name)
        for a, b in ((back.t, tr.t), (back.pose, tr.pose), (back.cmd, tr.cmd)):
            assert a.tobytes() == b.tobytes()  # NaN and -0.0 bits included
        assert back.held_cmd.tobytes() == tr.held_cmd.tobytes()
    second = tmp_path / "b.csv"
    write_log(second, log)
    assert second.read_text() == first.read_text()


def test_min_rows_per_vehicle_counts_sparse_rows(tmp_path):
    path = write_text(
        tmp_path, f"{HEADER}\n0,target,1,2,3,,\n0.5,target,,,,0.1,0\n1,target,1,2,3,,\n"
    )
    assert len(read_log(path, min_rows_per_vehicle=3).track("target")) == 3
    msg = read_error(path, min_rows_per_vehicle=4)
    assert msg == (
        f"{path} line 2, column 'vehicle': vehicle 'target' has 3 row(s): too short to form a "
        "trajectory (need at least 4)"
    )


def test_dense_track_held_cmd_is_cmd_itself():
    track = make_track("target", [0.0, 0.5, 1.0], 3)
    assert track.held_cmd is track.cmd
    assert track.has_pose.all() and track.has_cmd.all()


def test_sparse_properties_are_cached_and_read_only():
    track = VehicleTrack(
        "target", np.array([0.0, 1.0]), np.array([NAN3, [1, 2, 3]]), np.array([[1, 2], NAN2])
    )
    for name in ("has_pose", "has_cmd", "held_cmd"):
        a = getattr(track, name)
        assert getattr(track, name) is a
        assert not a.flags.writeable
        with pytest.raises(AttributeError):
            setattr(track, name, a)
    assert track.has_pose.dtype == bool and track.has_pose.tolist() == [False, True]
    np.testing.assert_array_equal(track.held_cmd, [[1, 2], [1, 2]])


def test_track_before_its_first_command_holds_zero():
    track = VehicleTrack(
        "pursuer4",
        np.array([0.0, 0.1, 0.2]),
        np.array([[1, 1, 1], [2, 2, 2], NAN3]),
        np.array([NAN2, NAN2, [0.5, -0.5]]),
    )
    np.testing.assert_array_equal(track.held_cmd, [[0, 0], [0, 0], [0.5, -0.5]])


@pytest.mark.parametrize(
    ("pose", "cmd", "message"),
    [
        ([[0, 0, 0], [1, np.nan, 1]], [[0, 0], [0, 0]], "pose row 1 is partly NaN"),
        ([[0, 0, 0], [0, 0, 0]], [[0, 0], [np.nan, 1]], "cmd row 1 is partly NaN"),
        ([[0, 0, 0], [0, 0, np.inf]], [[0, 0], [0, 0]], "pose row 1 contains inf"),
        ([NAN3, NAN3], [[0, 0], [-np.inf, 0]], "cmd row 1 contains inf"),
        ([[0, 0, 0], NAN3], [[0, 0], NAN2], "row 1 has neither a pose nor a command"),
    ],
)
def test_track_accepts_only_whole_nan_rows(pose, cmd, message):
    with pytest.raises(ValueError) as info:
        VehicleTrack("pursuer2", np.array([0.0, 1.0]), np.array(pose), np.array(cmd))
    assert str(info.value).startswith(f"track 'pursuer2': {message}")
