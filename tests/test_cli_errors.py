"""File-system errors in the CLI are one line naming the path, exit 2; ``--debug`` shows the traceback."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from siege_mj.cli import main

LOG = "t,vehicle,x,y,yaw,cmd_v,cmd_w\n0.0,p0,0,0,0,0.2,0\n0.1,p0,0.02,0,0,0.2,0\n"
QUICK_EVAL = ["eval", "traditional", "--episodes", "1", "--backend", "kinematic", "--no-progress"]


def _one_line_error(capsys, argv: list[str], path: Path, reason: str) -> str:
    """Run ``argv``; it must exit 2 with one stderr line naming ``path`` and ``reason``."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"siege-mj {argv[0]}: error: "), err
    assert str(path) in err and reason in err, err
    assert "Traceback" not in err
    return err


def test_eval_json_into_a_directory(tmp_path, capsys):
    err = _one_line_error(capsys, [*QUICK_EVAL, "--json", str(tmp_path)], tmp_path, "directory")
    assert err == f"siege-mj eval: error: {tmp_path}: Is a directory\n"
    assert list(tmp_path.iterdir()) == []  # no temporary file left behind


def test_replay_of_a_directory(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    _one_line_error(capsys, ["replay", str(tmp_path), "--out", str(out)], tmp_path, "directory")


@pytest.mark.parametrize("option", ["--params", "--config"])
def test_eval_with_a_directory_as_a_toml_file(tmp_path, capsys, option):
    _one_line_error(capsys, [*QUICK_EVAL, option, str(tmp_path)], tmp_path, "directory")


def test_render_out_under_a_regular_file(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    out = blocker / "x.mp4"
    argv = ["render", "traditional", "--backend", "kinematic", "--out", str(out)]
    _one_line_error(capsys, [*argv, "--max-frames", "2"], out, "Not a directory")
    assert blocker.read_text() == "not a folder"


def test_calibrate_an_unreadable_log(tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_text(LOG)
    log.chmod(0)
    try:
        if os.access(log, os.R_OK):
            pytest.skip("this user (root?) reads a file with mode 000")
        argv = ["calibrate", str(log), "--out", str(tmp_path / "fit.toml")]
        _one_line_error(capsys, argv, log, "Permission denied")
    finally:
        log.chmod(0o644)


def test_a_permission_error_names_the_file(tmp_path, capsys, monkeypatch):
    # What opening an unreadable log raises, simulated: it runs as root too.
    from siege_mj.sim2real import logio

    def refuse(path, *args, **kwargs):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), path)

    log = tmp_path / "log.csv"
    log.write_text(LOG)
    monkeypatch.setattr(logio, "open", refuse, raising=False)
    argv = ["calibrate", str(log), "--out", str(tmp_path / "fit.toml")]
    err = _one_line_error(capsys, argv, log, "Permission denied")
    assert err == f"siege-mj calibrate: error: {log}: Permission denied\n"


def test_bench_out_that_is_a_regular_file(tmp_path, capsys):
    out = tmp_path / "file"
    out.write_text("not a folder")
    argv = ["bench", "--algos", "traditional", "--episodes", "1", "--backend", "kinematic"]
    argv += ["--no-video", "--no-progress", "--out", str(out)]
    _one_line_error(capsys, argv, out, "Not a directory")


def test_debug_shows_the_traceback(tmp_path):
    with pytest.raises(IsADirectoryError):
        main(["--debug", "replay", str(tmp_path), "--out", str(tmp_path / "traj.csv")])
    with pytest.raises(IsADirectoryError):
        main(["--debug", *QUICK_EVAL, "--json", str(tmp_path)])
