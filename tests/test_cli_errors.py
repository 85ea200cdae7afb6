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


# -- round three (issue 25): caps, own inputs, locks, whole reports -----------------------------


@pytest.mark.parametrize(
    ("argv", "flag", "reason"),
    [
        (["eval", "traditional", "--episodes", "1000000000"], "--episodes", "kept in memory"),
        (["bench", "--episodes", "1000001"], "--episodes", "kept in memory"),
        (["gap", "traditional", "--episodes", "10000000"], "--episodes", "kept in memory"),
        (["eval", "traditional", "--worlds", "5000"], "--worlds", "n_envs"),
        (["eval", "traditional", "--threads", str(2**70)], "--threads", "torch_threads"),
        (["eval", "traditional", "--seed", str(2**128)], "--seed", "SeedSequence"),
        (["train", "sac", "--seed", "4294967296"], "--seed", "set_random_seed"),
        (["perf", "--repeats", "1000"], "--repeats", "timed windows"),
        (["perf", "--repeats", "0"], "--repeats", "timed windows"),
        (["bench", "--runs", "x", "--reps", "50"], "--reps", "bootstrap resamples"),
    ],
)
def test_sizes_are_capped_with_their_reason(capsys, argv, flag, reason):
    from siege_mj.cli import build_parser

    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and f"error: argument {flag}: must be in" in err and reason in err


def test_eval_runs_seeds_beyond_64_bits(capsys):
    assert main([*QUICK_EVAL, "--episodes", "2", "--seed", str(2**70)]) == 0
    assert main([*QUICK_EVAL, "--episodes", "2", "--seed", str(2**63 - 1)]) == 0
    assert main([*QUICK_EVAL, "--seed", str(2**128 - 1)]) == 0


def test_train_seed_beyond_32_bits_leaves_no_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    with pytest.raises(SystemExit):
        main(["train", "sac", "--seed", "4294967296", "--out", str(out)])
    assert not out.exists()


def test_bench_reps_needs_runs(capsys):
    assert main(["bench", "--reps", "500"]) == 2
    assert (
        "--reps sets the resamples of --runs' intervals: it needs --runs" in capsys.readouterr().err
    )


def test_perf_only_empty_is_refused(capsys):
    assert main(["perf", "--only", ","]) == 2
    assert "--only: name at least one part" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["calibrate", "{f}", "--out", "{f}"], "LOG.csv"),
        (["calibrate", "{f}", "--out", "{d}/fit.toml", "--plot", "{f}"], "LOG.csv"),
        (["calibrate", "{d}/other.csv", "--initial", "{f}", "--out", "{f}"], "--initial"),
        (["replay", "{f}", "--out", "{d}/./{n}"], "COMMANDS.csv"),
        (["excite", "--params", "wheel_friction", "--initial", "{f}", "--out", "{f}"], "--initial"),
        ([*QUICK_EVAL, "--config", "{f}", "--json", "{f}"], "--config"),
    ],
)
def test_no_command_writes_over_its_own_input(tmp_path, capsys, argv, name):
    path = tmp_path / "input.txt"
    path.write_text(LOG)
    (tmp_path / "other.csv").write_text(LOG)
    argv = [a.format(f=path, d=tmp_path, n=path.name) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "would write over its own input" in err and name in err and str(path) in err
    assert path.read_text() == LOG


def test_a_symlinked_output_onto_the_input_is_caught(tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_text(LOG)
    (tmp_path / "link.csv").symlink_to(log)
    assert main(["replay", str(log), "--out", str(tmp_path / "link.csv")]) == 2
    assert "would write over its own input" in capsys.readouterr().err


def test_a_live_lock_refuses_a_second_run_and_a_dead_ones_is_taken_over(tmp_path):
    import socket
    import subprocess
    import sys

    from siege_mj.files import LOCK_NAME, FolderLockedError, folder_lock

    with folder_lock(tmp_path, "a test") as lock:
        assert lock.read_text().split()[0] == str(os.getpid())
        with (
            pytest.raises(FolderLockedError, match=rf"a test \(pid {os.getpid()}, still") as error,
            folder_lock(tmp_path, "a test"),
        ):
            pass
        assert error.value.filename == str(tmp_path / LOCK_NAME)
    assert not lock.exists()  # released
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], check=True,
                          capture_output=True, text=True).stdout.strip()  # fmt: skip
    lock.write_text(f"{dead} {socket.gethostname()}\n")
    lines: list[str] = []
    with folder_lock(tmp_path, "a test", lines.append):
        assert lock.read_text().split()[0] == str(os.getpid())
    assert len(lines) == 1 and f"stale lock of pid {dead}" in lines[0]


def test_train_into_a_locked_folder_is_refused_by_name(tmp_path, capsys):
    import socket

    out = tmp_path / "run"
    out.mkdir()
    (out / "run.lock").write_text(f"{os.getpid()} {socket.gethostname()}\n")
    argv = ["train", "sac", "--steps", "10", "--out", str(out)]
    _one_line_error(capsys, argv, out / "run.lock", "locked by another siege-mj train")
    assert sorted(p.name for p in out.iterdir()) == ["run.lock"]


def test_an_interrupted_report_leaves_the_old_one_whole(tmp_path):
    from siege_mj.files import replace_folder

    out = tmp_path / "report"
    out.mkdir()
    for name in ("results.json", "index.html", "mine.txt"):
        (out / name).write_text("old")

    def interrupted(folder: Path) -> None:
        (folder / "bench.png").write_text("new")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        replace_folder(interrupted, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]  # no staging left
    assert {p.name: p.read_text() for p in out.iterdir()} == dict.fromkeys(
        ("results.json", "index.html", "mine.txt"), "old"
    )

    def whole(folder: Path) -> None:
        (folder / "results.json").write_text("new")

    replace_folder(whole, out, own=lambda name: name == "index.html")
    # the old report's index.html is not kept beside the new results; the user's file is
    assert {p.name: p.read_text() for p in out.iterdir()} == {
        "results.json": "new",
        "mine.txt": "old",
    }
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]
