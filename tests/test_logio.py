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
        VehicleTrack("target", np.zeros(1), np.full((1, 3), np.nan), np.zeros((1, 2)))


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


@pytest.mark.parametrize("column", ["t", "x", "y", "yaw", "cmd_v", "cmd_w"])
def test_empty_value_is_not_a_number(tmp_path, column):
    values = dict(zip(COLUMNS, ["0", "target", "1", "2", "3", "4", "5"], strict=True))
    values[column] = ""
    path = write_text(tmp_path, f"{HEADER}\n{','.join(values.values())}\n")
    msg = read_error(path)
    assert_where(msg, path, 2, column)
    assert "not a number" in msg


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
