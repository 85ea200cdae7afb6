"""`siege-mj replay`: open-loop replay of command files, and the installed wheel carrying its assets."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.resources import example_path
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, read_log
from siege_mj.sim2real.replay import replay_log

EXAMPLE = example_path("commands.csv")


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


@pytest.mark.parametrize("backend", ["mujoco", "kinematic"])
def test_replay_params_file_vehicle_table_sets_the_robot(tmp_path, backend):
    """A [vehicle] table in --params is the replayed robot: its speed envelope clips commands."""
    params = tmp_path / "robot.toml"
    params.write_text("[physics]\nwheel_friction = 0.9\n\n[vehicle]\nmax_speed_mps = 0.2\n")
    out = tmp_path / "traj.csv"
    assert (
        main(
            [
                "replay",
                str(EXAMPLE),
                "--backend",
                backend,
                "--params",
                str(params),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    # pursuer0 is commanded 0.3 m/s for 9.9 s; this robot tops out at 0.2 m/s.
    assert read_log(out).track("pursuer0").pose[-1, 0] == pytest.approx(1.98, abs=0.03)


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


def _copy_sources(repo: Path, dest: Path) -> None:
    """The repository's files (tracked, or untracked and not ignored) copied to ``dest``, so that the
    wheel is built from them alone and not from whatever an earlier build left in ``build/``."""
    listed = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"],
        cwd=repo,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    for name in filter(None, listed.split("\0")):
        source = repo / name
        if source.is_file():  # a tracked file deleted in the work tree is not listed as a file
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)


def test_packages_list_names_every_package():
    """pyproject.toml lists the packages by hand (find cannot see the mapped data folders)."""
    repo = Path(__file__).resolve().parents[1]
    listed = set(
        tomllib.loads((repo / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    on_disk = {
        ".".join(init.parent.relative_to(repo).parts)
        for init in repo.glob("siege_mj/**/__init__.py")
    }
    assert on_disk <= listed, f"add to [tool.setuptools] packages: {sorted(on_disk - listed)}"
    assert {"siege_mj.assets", "siege_mj.checkpoints"} <= listed


@pytest.mark.slow
def test_built_wheel_ships_the_assets_and_replays_outside_the_repo(tmp_path):
    repo = Path(__file__).resolve().parents[1]
    source, wheel_dir, target = tmp_path / "src", tmp_path / "wheel", tmp_path / "site"
    _copy_sources(repo, source)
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
            str(source),
        ],
        check=True,
    )
    wheel = next(wheel_dir.glob("siege_mj-*.whl"))
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    for name in ("ugv.xml", "arena.xml"):
        assert f"siege_mj/assets/mjcf/{name}" in names
    assert "siege_mj/assets/examples/commands.csv" in names
    shipped = {
        p.name
        for p in (repo / "baselines" / "checkpoints").iterdir()
        if p.is_file() and p.suffix != ".zip"
    }
    assert "attn_sac.toml" in shipped
    assert {f"siege_mj/checkpoints/{n}" for n in shipped} <= names
    assert not [n for n in names if n.endswith(".zip")], "SB3 archives must stay out of the wheel"
    modules = {p.relative_to(source).as_posix() for p in (source / "siege_mj").rglob("*.py")}
    modules |= {"siege_mj/assets/__init__.py", "siege_mj/checkpoints/__init__.py"}
    assert {n for n in names if n.endswith(".py")} == modules
    assert wheel.stat().st_size < 2_000_000, f"wheel grew to {wheel.stat().st_size} bytes"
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
    env.pop("SIEGE_MJ_CHECKPOINTS", None)
    script = (
        "import siege_mj, sys; from siege_mj.cli import main; "
        "from siege_mj.resources import asset_path, checkpoint_dir; "
        f"assert siege_mj.__file__.startswith({str(target)!r}), siege_mj.__file__; "
        f"assert str(asset_path('ugv.xml')).startswith({str(target)!r}), asset_path('ugv.xml'); "
        f"assert str(checkpoint_dir()).startswith({str(target)!r}), checkpoint_dir(); "
        "assert (checkpoint_dir() / 'attn_sac.toml').is_file(); "
        "sys.exit(main(['replay', 'commands.csv', '--out', 'traj.csv']))"
    )
    subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env, check=True)
    assert len(read_log(tmp_path / "traj.csv").track("target").t) == 100
    if (repo / "baselines" / "checkpoints" / "attn_sac.policy.pt").is_file():
        # A shipped policy runs from the wheel alone (the .zip archives are not in it).
        evaluation = subprocess.run(
            [
                sys.executable,
                "-c",
                "import sys; from siege_mj.cli import main; "
                "sys.exit(main(['eval', 'attn_sac', '--episodes', '2', '--no-progress']))",
            ],
            cwd=target,
            env=env,
            check=True,
            capture_output=True,
            text=True,
        )
        assert "attn_sac: 2 episode(s)" in evaluation.stdout
