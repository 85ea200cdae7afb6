"""``siege-mj excite``: excitation command logs (siege_mj/sim2real/excite.py)."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.sim2real.calibrate import CALIBRATABLE
from siege_mj.sim2real.excite import (
    REQUIRED,
    ExcitationSettingError,
    excitation_log,
    farthest_distance_m,
    min_space_m,
    plan_excitation,
)
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, read_log
from siege_mj.sim2real.replay import replay_log

FRICTION_LATENCY = ["wheel_friction", "actuation_latency_s"]
V_MAX, W_MAX = 0.5, 1.0  # VehicleSpec()'s envelope


def _cmd(log: TrajectoryLog) -> np.ndarray:
    return log.track("pursuer0").cmd


@pytest.fixture(scope="module")
def friction_latency_log() -> TrajectoryLog:
    return excitation_log(FRICTION_LATENCY)


def test_rows_start_pose_and_duration(friction_latency_log):
    track = friction_latency_log.track("pursuer0")
    assert friction_latency_log.vehicles == ("pursuer0",)
    assert len(track) == 201 and track.t[-1] == pytest.approx(20.0)
    np.testing.assert_allclose(np.diff(track.t), 0.1)
    assert not track.pose.any()  # every row holds the start pose (0, 0, 0)


def test_deterministic_per_seed_and_different_across_seeds():
    for params in (FRICTION_LATENCY, ["wheel_torque_limit_nm"], ["actuator_kv"]):
        first = _cmd(excitation_log(params, seed=3))
        np.testing.assert_array_equal(first, _cmd(excitation_log(params, seed=3)))
        assert not np.array_equal(first, _cmd(excitation_log(params, seed=4))), params


@pytest.mark.parametrize(
    "vehicle",
    [
        VehicleSpec(),
        VehicleSpec(max_speed_mps=0.3, max_yaw_rate_radps=2.0),
        VehicleSpec(min_speed_mps=0.05),  # cannot stop: its "rest" is the slowest speed
    ],
)
def test_commands_stay_in_the_envelope(vehicle):
    cmd = _cmd(excitation_log(list(CALIBRATABLE), seed=1, vehicle=vehicle))
    assert cmd[:, 0].min() >= vehicle.min_speed_mps and cmd[:, 0].max() <= vehicle.max_speed_mps
    assert np.abs(cmd[:, 1]).max() <= vehicle.max_yaw_rate_radps
    assert cmd[:, 0].max() == vehicle.max_speed_mps  # full-speed blocks use the whole envelope


@pytest.mark.parametrize(
    ("params", "space_m", "seed"),
    [
        (FRICTION_LATENCY, 1.5, 0),
        (FRICTION_LATENCY, 1.5, 1),
        (list(CALIBRATABLE), 1.5, 2),
        (list(CALIBRATABLE), 0.8, 0),
        (["wheel_torque_limit_nm"], 0.5, 0),
    ],
)
def test_mujoco_replay_stays_in_the_space(params, space_m, seed):
    log = excitation_log(params, duration_s=30.0, seed=seed, space_m=space_m)
    assert farthest_distance_m(log) <= space_m
    # The plan uses the space: it is not trivially small.
    assert farthest_distance_m(log) > 0.5 * space_m


def _runs(cmd: np.ndarray) -> list[tuple[float, float, int]]:
    """(v, w, rows) of each run of equal consecutive commands."""
    runs: list[tuple[float, float, int]] = []
    for v, w in cmd[:-1]:  # the last row's command is never held
        if runs and runs[-1][:2] == (v, w):
            runs[-1] = (v, w, runs[-1][2] + 1)
        else:
            runs.append((v, w, 1))
    return runs


def test_latency_blocks_are_steps_from_rest():
    runs = _runs(_cmd(excitation_log(["actuation_latency_s"])))
    steps = [
        after
        for before, after in itertools.pairwise(runs)
        if before[:2] == (0.0, 0.0) and before[2] >= 5 and after[0] == V_MAX  # >= 0.5 s at rest
    ]
    assert len(steps) >= 5, runs


def test_friction_blocks_are_full_rate_spins_and_reversals_at_speed():
    runs = _runs(_cmd(excitation_log(["wheel_friction"])))
    pairs = list(itertools.pairwise(runs))
    spins = [a for a, b in pairs if a[0] == b[0] == 0.0 and a[1] == -b[1] and abs(a[1]) == W_MAX]
    reversals = [
        a for a, b in pairs if a[0] == b[0] == V_MAX and a[1] == -b[1] and abs(a[1]) == W_MAX
    ]
    assert len(spins) >= 4 and len(reversals) >= 4, runs


@pytest.mark.parametrize("param", CALIBRATABLE)
def test_every_required_kind_is_repeated(param):
    counts = plan_excitation([param]).counts()
    for kind in REQUIRED[param]:
        assert counts.get(kind, 0) >= 3, counts


def test_small_steps_stay_small():
    runs = _runs(_cmd(excitation_log(["actuator_kv"])))
    speeds = {v for v, _, _ in runs}
    assert sorted(speeds) == pytest.approx([0.0, 0.1]), speeds


def _segment_end_shift_m(
    log: TrajectoryLog, truth: PhysicsParams, changed: PhysicsParams, segment_s: float = 1.0
) -> np.ndarray:
    """How far the end of each ~1 s segment moves when ``truth`` becomes ``changed``.

    Each segment is replayed as the calibrator will cut it: from rest at the truth's pose at the
    segment's start, under the segment's commands.
    """
    track = log.track("pursuer0")
    poses = replay_log(log, "mujoco", truth).track("pursuer0").pose
    rows = round(segment_s / (track.t[1] - track.t[0]))
    shifts = []
    for first in range(0, len(track) - rows, rows):
        part = slice(first, first + rows + 1)
        segment = TrajectoryLog(
            {
                "pursuer0": VehicleTrack(
                    "pursuer0",
                    track.t[part] - track.t[first],
                    np.tile(poses[first], (rows + 1, 1)),
                    track.cmd[part],
                )
            }
        )
        ends = [
            replay_log(segment, "mujoco", p).track("pursuer0").pose[-1] for p in (truth, changed)
        ]
        shifts.append(float(np.hypot(*(ends[0][:2] - ends[1][:2]))))
    return np.array(shifts)


def test_log_excites_wheel_friction(friction_latency_log):
    truth = PhysicsParams(wheel_friction=0.3)
    shifts = _segment_end_shift_m(
        friction_latency_log, truth, dataclasses.replace(truth, wheel_friction=0.33)
    )
    assert shifts.max() > 0.008, shifts  # +10 % friction: clearly more than 5 mm somewhere
    assert (shifts > 0.005).sum() >= 3, shifts  # and in several segments, not one


def test_log_excites_actuation_latency(friction_latency_log):
    truth = PhysicsParams(actuation_latency_s=0.05)
    # A latency change only shifts the trajectory in time, so a pose moves by at most
    # max_speed x the change: 0.5 m/s x 10 ms = 5 mm for 2 physics steps. The log must come close
    # to that ceiling in several segments (full-speed steps from rest), and past 8 mm at 4 steps.
    shifts = _segment_end_shift_m(
        friction_latency_log, truth, dataclasses.replace(truth, actuation_latency_s=0.06)
    )
    assert shifts.max() <= V_MAX * 0.01 + 1e-4
    assert (shifts > 0.9 * V_MAX * 0.01).sum() >= 3, shifts
    shifts = _segment_end_shift_m(
        friction_latency_log, truth, dataclasses.replace(truth, actuation_latency_s=0.07)
    )
    assert shifts.max() > 0.008, shifts


def test_a_gentle_log_would_not_excite_friction():
    # The check above means something: a slow log barely moves with the same friction change.
    t = np.arange(201) * 0.1
    cmd = np.c_[np.full_like(t, 0.1), 0.2 * np.sin(0.5 * t)]
    gentle = TrajectoryLog({"pursuer0": VehicleTrack("pursuer0", t, np.zeros((201, 3)), cmd)})
    truth = PhysicsParams(wheel_friction=0.3)
    shifts = _segment_end_shift_m(gentle, truth, dataclasses.replace(truth, wheel_friction=0.33))
    assert shifts.max() < 0.002, shifts


def test_bad_names_and_settings():
    with pytest.raises(
        ValueError, match="unknown parameter 'friction'; valid parameters: wheel_fr"
    ):
        excitation_log(["friction"])
    with pytest.raises(ValueError, match="name at least one parameter"):
        excitation_log([])
    bad = [
        ("duration_s", 0.0),
        ("duration_s", -1.0),
        ("duration_s", float("nan")),
        ("duration_s", 601.0),
        ("rate_hz", 201.0),
        ("rate_hz", float("inf")),
        ("space_m", 0.0),
        ("space_m", float("nan")),
    ]
    for name, value in bad:
        with pytest.raises(ExcitationSettingError, match="must be a finite number") as err:
            excitation_log(FRICTION_LATENCY, **{name: value})
        assert err.value.setting == name
    with pytest.raises(ExcitationSettingError, match=r"too small .* at least 0\.\d\d m"):
        excitation_log(FRICTION_LATENCY, space_m=0.3)
    assert min_space_m(FRICTION_LATENCY) < 1.5


def test_too_short_a_duration_says_the_minimum():
    with pytest.raises(ExcitationSettingError, match="too short") as err:
        excitation_log(list(CALIBRATABLE), duration_s=3.0)
    message = str(err.value)
    minimum = float(message.split("at least ")[1].split(" s")[0])
    assert minimum > 3.0 and "wheel_friction" in message and "spin" in message
    plan = plan_excitation(list(CALIBRATABLE), duration_s=minimum)  # the minimum is enough
    counts = plan.counts()
    assert all(counts.get(kind, 0) >= 1 for kinds in REQUIRED.values() for kind in kinds)
    with pytest.raises(ExcitationSettingError, match="too short"):
        plan_excitation(list(CALIBRATABLE), duration_s=minimum - 0.1)


# -- the command line ----------------------------------------------------------------------------


def test_cli_writes_a_readable_log(tmp_path, capsys):
    out = tmp_path / "cmds.csv"
    argv = ["excite", "--params", "wheel_friction, actuation_latency_s", "--out", str(out)]
    assert main([*argv, "--duration-s", "12", "--seed", "2", "--space-m", "1.2"]) == 0
    log = read_log(out)
    expected = excitation_log(FRICTION_LATENCY, duration_s=12.0, seed=2, space_m=1.2)
    np.testing.assert_array_equal(_cmd(log), _cmd(expected))
    text = capsys.readouterr().out
    assert "12 s at 10 Hz, 121 rows" in text and "rest_step x" in text and "spin x" in text
    assert "farthest from the start in the MuJoCo replay (nominal physics)" in text
    assert "siege-mj calibrate LOGGED.csv --params wheel_friction,actuation_latency_s" in text


def test_cli_initial_sets_the_envelope(tmp_path, capsys):
    params = tmp_path / "robot.toml"
    params.write_text("[physics]\nwheel_friction = 0.5\n[vehicle]\nmax_speed_mps = 0.3\n")
    out = tmp_path / "cmds.csv"
    argv = ["excite", "--params", "wheel_torque_limit_nm", "--out", str(out)]
    assert main([*argv, "--initial", str(params)]) == 0
    assert _cmd(read_log(out))[:, 0].max() == 0.3
    text = capsys.readouterr().out
    assert f"the physics of {params}" in text and f"--initial {params}" in text


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--params", "friction"], "--params: unknown parameter 'friction'; valid parameters: "),
        (["--params", ","], "--params: name at least one parameter of: wheel_friction"),
        (["--duration-s", "abc"], "--duration-s: expected a number, got 'abc'"),
        (["--duration-s", "nan"], "--duration-s: expected a finite number, got 'nan'"),
        (["--duration-s", "601"], "--duration-s: must be a finite number in (0, 600], got 601.0"),
        (["--duration-s", "1"], "--duration-s: 1 s is too short to hold one block of each kind"),
        (["--rate-hz", "0"], "--rate-hz: must be a finite number in (0, 200], got 0.0"),
        (["--rate-hz", "500"], "--rate-hz: must be a finite number in (0, 200], got 500.0"),
        (["--space-m", "-1"], "--space-m: must be a finite number > 0, got -1.0"),
        (["--space-m", "0.2"], "--space-m: 0.2 m is too small for full-speed blocks"),
        (["--seed", "-1"], "--seed: expected a whole number >= 0, got '-1'"),
        (["--seed", "1.5"], "--seed: expected a whole number >= 0, got '1.5'"),
    ],
)
def test_cli_bad_flags_are_one_line_errors(tmp_path, capsys, flags, message):
    out = tmp_path / "cmds.csv"
    params = [] if flags[0] == "--params" else ["--params", "wheel_friction"]
    assert main(["excite", *params, *flags, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("siege-mj excite: error: "), err
    assert message in err and "Traceback" not in err, err
    assert not out.exists()


def test_cli_initial_that_is_a_directory(tmp_path, capsys):
    argv = ["excite", "--params", "wheel_friction", "--out", str(tmp_path / "c.csv")]
    assert main([*argv, "--initial", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(tmp_path) in err and "directory" in err, err
