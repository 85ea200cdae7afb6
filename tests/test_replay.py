"""`siege-mj replay`: open-loop replay of command files, and the installed wheel carrying its assets."""

from __future__ import annotations

import dataclasses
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
from siege_mj.config import PhysicsParams
from siege_mj.resources import example_path
from siege_mj.sim.backends import MujocoBackend
from siege_mj.sim.errors import PhysicsDivergenceError
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, read_log
from siege_mj.sim2real.replay import BatchedReplay, replay_log, replay_log_batched, replay_on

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


def _bang_bang_log(
    vehicles: tuple[str, ...] = ("pursuer0",), seconds: float = 3.0
) -> TrajectoryLog:
    """Full-speed steps and turns (wheels slip and saturate), vehicles 1 m apart on y."""
    t = np.arange(0, seconds, 0.1)
    cmd = np.c_[
        np.where((t % 3) < 1.5, 0.5, 0.0),
        np.select([(t % 4) < 1, (t % 4) < 2, (t % 4) < 3], [1.0, 0.0, -1.0], 0.0),
    ]
    return TrajectoryLog(
        {
            name: VehicleTrack(
                name=name,
                t=t,
                pose=np.tile([0.0, float(i), 0.0], (len(t), 1)),
                cmd=cmd * (1 - i / 4),
            )
            for i, name in enumerate(vehicles)
        }
    )


NOMINAL = PhysicsParams()
# Three differing sets: friction, torque limit and servo gain, and three latencies (0, 3, 8 steps).
THREE = [
    dataclasses.replace(NOMINAL, wheel_friction=0.15),
    dataclasses.replace(NOMINAL, wheel_torque_limit_nm=0.05, actuation_latency_s=0.015),
    dataclasses.replace(
        NOMINAL, actuator_kv=0.3, wheel_rolling_friction=1e-3, actuation_latency_s=0.04
    ),
]


def _poses(log: TrajectoryLog) -> list[np.ndarray]:
    return [log.track(name).pose for name in log.vehicles]


def _assert_logs_equal(a: TrajectoryLog, b: TrajectoryLog) -> None:
    assert a.vehicles == b.vehicles
    for pose_a, pose_b in zip(_poses(a), _poses(b), strict=True):
        assert np.array_equal(pose_a, pose_b)  # exact, bit for bit


@pytest.mark.parametrize("nthread", [1, 2])
def test_batched_replay_worlds_are_bit_identical_to_single_replays(nthread):
    log = _bang_bang_log(("pursuer0", "target"))
    batch = BatchedReplay(log, NOMINAL, nthread=nthread)
    singles = [replay_log(log, "mujoco", params) for params in THREE]
    assert len({_poses(s)[0][-1].tobytes() for s in singles}) == 3  # the sets do differ
    for simulated, single in zip(batch.replay(THREE), singles, strict=True):
        _assert_logs_equal(simulated, single)
    # The batch is reused: another order (other worlds, other physics history) gives the same bits.
    for simulated, single in zip(batch.replay(THREE[::-1]), singles[::-1], strict=True):
        _assert_logs_equal(simulated, single)
    assert batch.replay(THREE[1:2])[0].track("target").pose.tobytes() == (
        singles[1].track("target").pose.tobytes()
    )
    for simulated, single in zip(
        replay_log_batched(log, THREE, nthread=nthread), singles, strict=True
    ):
        _assert_logs_equal(simulated, single)


def test_a_batched_mass_is_the_written_mass_of_a_single_backend():
    """A mass other than the batch's base is written into the model, not compiled in: its world
    equals a MujocoBackend with that mass set by set_vehicle_physics, bit for bit."""
    log = _bang_bang_log()
    heavy = dataclasses.replace(NOMINAL, vehicle_mass_kg=0.9, actuation_latency_s=0.01)
    single = MujocoBackend(log.vehicles, NOMINAL)
    single.set_vehicle_physics([heavy], heavy.actuation_latency_s)
    batch = BatchedReplay(log, NOMINAL, nthread=2)
    (simulated,) = batch.replay([heavy])
    _assert_logs_equal(simulated, replay_on(single, log))
    # Other masses written into the same worlds before leave no trace in the bits.
    light = dataclasses.replace(NOMINAL, vehicle_mass_kg=0.3)
    for simulated in batch.replay([light, heavy])[1:] + batch.replay([heavy, light])[:1]:
        _assert_logs_equal(simulated, replay_on(single, log))
    np.testing.assert_allclose(
        simulated.track("pursuer0").pose,
        replay_log(log, "mujoco", heavy).track("pursuer0").pose,
        atol=1e-6,
    )


def test_batched_replay_chunks_beyond_max_worlds():
    log = _bang_bang_log(seconds=1.0)
    chunked = BatchedReplay(log, NOMINAL, nthread=1, max_worlds=2).replay(THREE)
    for simulated, params in zip(chunked, THREE, strict=True):
        _assert_logs_equal(simulated, replay_log(log, "mujoco", params))


def _unchecked(params: PhysicsParams, **values: float) -> PhysicsParams:
    """``params`` with ``values`` written past the range check."""
    params = dataclasses.replace(params)
    for name, value in values.items():
        object.__setattr__(params, name, value)
    return params


def test_a_diverged_world_is_an_error_naming_its_physics():
    """A world that diverges raises (as a single replay does); the batch then replays anew."""
    log = _bang_bang_log(seconds=1.0)
    blow_up = _unchecked(NOMINAL, actuator_kv=1e12, wheel_torque_limit_nm=1e12)
    batch = BatchedReplay(log, NOMINAL, nthread=2)
    with pytest.raises(
        PhysicsDivergenceError,
        match=r"set 1 \(actuator_kv=1e\+12, wheel_torque_limit_nm=1e\+12\).*mjWARN_BADQACC",
    ):
        batch.replay([THREE[0], blow_up, THREE[2]])
    with pytest.raises(PhysicsDivergenceError):
        replay_log(log, "mujoco", blow_up)
    _assert_logs_equal(batch.replay(THREE)[1], replay_log(log, "mujoco", THREE[1]))


def test_batched_replay_refuses_a_different_timestep():
    batch = BatchedReplay(_bang_bang_log(seconds=1.0), NOMINAL, nthread=1)
    with pytest.raises(ValueError, match="timestep_s"):
        batch.replay([dataclasses.replace(NOMINAL, timestep_s=0.002)])


# --- sparse command files: commands written only when they change -----------------------------


def _sparse(log: TrajectoryLog) -> TrajectoryLog:
    """``log`` with each command written only where it changes: pose-only rows in between."""
    tracks = {}
    for name in log.vehicles:
        track = log.track(name)
        cmd = track.cmd.copy()
        same = np.r_[False, (cmd[1:] == cmd[:-1]).all(axis=1)]
        cmd[same] = np.nan
        tracks[name] = VehicleTrack(name=name, t=track.t, pose=track.pose, cmd=cmd)
    return TrajectoryLog(tracks)


@pytest.mark.parametrize("backend", ["mujoco", "kinematic"])
def test_replay_of_commands_written_on_change_equals_the_dense_replay(backend):
    dense = _bang_bang_log(("pursuer0", "target"), seconds=2.0)
    sparse = _sparse(dense)
    assert 0 < sparse.track("pursuer0").has_cmd.sum() < len(dense.track("pursuer0"))
    simulated = replay_log(sparse, backend)
    _assert_logs_equal(simulated, replay_log(dense, backend))
    for name in sparse.vehicles:
        # Poses at every row; the commands as given, NaN where none was.
        assert np.isfinite(simulated.track(name).pose).all()
        assert simulated.track(name).cmd.tobytes() == sparse.track(name).cmd.tobytes()


def test_batched_replay_of_commands_written_on_change_equals_the_dense_replay():
    dense = _bang_bang_log(("pursuer0", "target"), seconds=2.0)
    sparse, dense_batch = (
        BatchedReplay(_sparse(dense), NOMINAL, nthread=1),
        BatchedReplay(dense, NOMINAL, nthread=1),
    )
    for a, b in zip(sparse.replay(THREE[:2]), dense_batch.replay(THREE[:2]), strict=True):
        _assert_logs_equal(a, b)


def test_replay_through_command_only_rows_and_a_gap(tmp_path):
    """A command-only row changes the command and gets a simulated pose; a 2 s gap between rows
    is one long step under the held command."""
    path = tmp_path / "sparse.csv"
    path.write_text(
        "t,vehicle,x,y,yaw,cmd_v,cmd_w\n"
        "0.0,pursuer0,0,0,0,,\n"  # stands still until its first command
        "0.5,pursuer0,,,,0.2,0\n"
        "1.0,pursuer0,9,9,9,,\n"
        "3.0,pursuer0,9,9,9,,\n"
        "3.5,pursuer0,,,,0,0\n"
        "4.0,pursuer0,9,9,9,,\n"
    )
    commands = read_log(path)
    track = replay_log(commands, backend="kinematic").track("pursuer0")
    np.testing.assert_allclose(track.pose[:, 0], [0.0, 0.0, 0.1, 0.5, 0.6, 0.6], atol=1e-9)
    np.testing.assert_array_equal(track.cmd, commands.track("pursuer0").cmd)


def _posed_late() -> TrajectoryLog:
    target = VehicleTrack(
        name="target", t=np.array([0.0, 0.2]), pose=np.zeros((2, 3)), cmd=np.zeros((2, 2))
    )
    late = VehicleTrack(
        name="pursuer0",
        t=np.array([0.1, 0.2]),
        pose=np.array([[np.nan] * 3, [2.0, 0.0, 0.0]]),
        cmd=np.array([[0.1, 0.0], [np.nan] * 2]),
    )
    return TrajectoryLog({"target": target, "pursuer0": late})


FIRST_ROW_WITHOUT_POSE = (
    "vehicle 'pursuer0': its first row (t=0.1 s) has no pose; a replay starts from the first "
    "row's pose"
)


@pytest.mark.parametrize("backend", ["mujoco", "kinematic"])
def test_replay_refuses_a_first_row_without_pose(backend):
    with pytest.raises(ValueError) as info:
        replay_log(_posed_late(), backend)
    assert str(info.value) == FIRST_ROW_WITHOUT_POSE
    with pytest.raises(ValueError) as info:
        replay_on(MujocoBackend(_posed_late().vehicles), _posed_late())
    assert str(info.value) == FIRST_ROW_WITHOUT_POSE
    with pytest.raises(ValueError) as info:
        BatchedReplay(_posed_late(), NOMINAL, nthread=1)
    assert str(info.value) == FIRST_ROW_WITHOUT_POSE


def test_replay_cli_refuses_a_first_row_without_pose_in_one_line(tmp_path, capsys):
    path = tmp_path / "late.csv"
    path.write_text(
        "t,vehicle,x,y,yaw,cmd_v,cmd_w\n0.0,target,0,0,0,0,0\n0.1,pursuer0,,,,0.1,0\n"
        "0.2,pursuer0,2,0,0,,\n"
    )
    assert main(["replay", str(path), "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.rstrip().endswith(FIRST_ROW_WITHOUT_POSE)
