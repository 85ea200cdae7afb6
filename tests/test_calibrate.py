"""`siege-mj calibrate`: recovers hidden physics from noisy logs by multiple shooting, says what a log
cannot identify and when a fit does not explain its log, reads logs as robots write them, and turns
every kind of malformed log into a one-line error."""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.config import PhysicsParams, load_params_file, physics_to_toml
from siege_mj.sim2real import calibrate as calibrate_module
from siege_mj.sim2real import shooting
from siege_mj.sim2real.calibrate import (
    BORDERLINE,
    IDENTIFIABLE_REL_STD,
    POOR_FIT_RATIO,
    PROFILE_REL_SPREAD,
    Fit,
)
from siege_mj.sim2real.excite import excitation_log
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, read_log, write_log
from siege_mj.sim2real.replay import replay_log

# The tests of the fit's machinery fit one 1 s stage (horizon_s=1.0): growing the horizon
# (the default) multiplies each fit's cost; the grown fit has its own tests below.
calibrate = functools.partial(calibrate_module.calibrate, horizon_s=1.0)
ONE_STAGE = ("calibrate", "--horizon-s", "1")  # the same through the CLI
RATE_HZ = 10
NOISE = (0.005, 0.005, 0.01)
# A verdict a test asserts must hold with room to spare on the statistic that decides it, the
# calibrator's own borderline margin: a statistic within 20 % of its threshold is a borderline log,
# whose verdict a slightly different log or code may flip. Issue 25: such a test passed on one
# machine only.
MARGIN = BORDERLINE


def assert_clearly_identifiable(fit: Fit) -> None:
    """Identifiable, with the 1 sigma and the profile within :data:`MARGIN` of their thresholds."""
    assert fit.identifiable and not fit.borderline, fit.note
    assert fit.relative_std <= MARGIN * IDENTIFIABLE_REL_STD, fit.note
    assert fit.profile_spread <= MARGIN * PROFILE_REL_SPREAD, fit.note


def assert_clearly_not_identifiable(fit: Fit) -> None:
    """Not identifiable, and not by a hair: at a bound, unexcited, or a statistic beyond its
    threshold over :data:`MARGIN`."""
    assert not fit.identifiable and not fit.borderline and "not identifiable" in fit.note, fit.note
    assert (
        "search bound" in fit.note
        or "does not excite" in fit.note
        or fit.relative_std >= IDENTIFIABLE_REL_STD / MARGIN
        or fit.profile_spread >= PROFILE_REL_SPREAD / MARGIN
    ), fit.note


def logged(
    cmd: np.ndarray,
    truth: PhysicsParams,
    seed: int = 0,
    noise: tuple[float, ...] = NOISE,
    command_gain: float = 1.0,
    name: str = "pursuer0",
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> TrajectoryLog:
    """A log as a positioning system would record it: replayed with ``truth`` (the robot driving
    ``command_gain`` times its logged commands), plus pose noise."""
    t = np.arange(len(cmd)) / RATE_HZ
    executed = VehicleTrack(name, t, np.tile(start, (len(t), 1)), cmd * command_gain)
    clean = replay_log(TrajectoryLog({name: executed}), "mujoco", truth).track(name)
    noisy = clean.pose + np.random.default_rng(seed).normal(size=clean.pose.shape) * noise
    return TrajectoryLog({name: VehicleTrack(name, t, noisy, cmd)})


def aggressive(seed: int, segments: int = 24) -> np.ndarray:
    """The issue's log: random 0.5-1 s holds of speed 0 or 0.5 m/s and yaw rate -1, 0 or +1."""
    rng = np.random.default_rng(seed)
    rows: list[tuple[float, float]] = []
    for _ in range(segments):
        hold = round(rng.uniform(0.5, 1.0) * RATE_HZ)
        rows += [(float(rng.choice([0.0, 0.5])), float(rng.choice([-1.0, 0.0, 1.0])))] * hold
    return np.array(rows)


def gentle(seconds: float) -> np.ndarray:
    t = np.arange(0, seconds, 1 / RATE_HZ)
    return np.c_[np.full_like(t, 0.1), 0.2 * np.sin(0.5 * t)]


def with_friction(value: float, **more: float) -> PhysicsParams:
    return dataclasses.replace(PhysicsParams(), wheel_friction=value, **more)


@pytest.mark.slow
def test_the_issues_log_is_never_confidently_wrong_and_the_excite_log_pins_it():
    """The case that was 30 % off with a formal 0.5 %: 24 aggressive segments, friction unknown in
    0.2-0.5, 5 mm / 0.01 rad noise. Its cost is flat above the truth and jitters as much as it
    rises: the fit says so instead of writing a number. An `excite` log of the same robot pins
    the friction within 5 %."""
    result = calibrate(logged(aggressive(1), with_friction(0.37), seed=3), ["wheel_friction"])
    (fit,) = result.fits
    assert not fit.identifiable or abs(fit.value - 0.37) / 0.37 < 0.05
    assert result.physics.wheel_friction in (fit.value, PhysicsParams().wheel_friction)
    assert not result.poor_fit and result.fit_to_noise < 1.5
    commands = excitation_log(["wheel_friction"], duration_s=40.0).track("pursuer0").cmd
    result = calibrate(logged(commands, with_friction(0.37), seed=3), ["wheel_friction"])
    (fit,) = result.fits
    assert_clearly_identifiable(fit)
    assert abs(fit.value - 0.37) / 0.37 < 0.05
    assert fit.bootstrap_std is not None and fit.formal_std is not None
    assert result.physics.wheel_friction == fit.value


def test_the_shooting_residual_is_smooth_and_vanishes_at_the_truth():
    """Noise-free: segments simulated at the truth reproduce the log to within a tenth of the
    tests' 5 mm pose noise (a segment starts with its wheels rolling, where the log's may slip),
    and the cost grows steadily away from it (the open-loop residual jumped by 24-35 mm within
    0.02)."""
    log = logged(aggressive(1), with_friction(0.3), noise=(0.0, 0.0, 0.0))
    problem = shooting.ShootingProblem(shooting.cut_segments(log), nthread=2)
    problem.set_velocity_basis(with_friction(0.3))
    frictions = [0.3, 0.29, 0.31, 0.27, 0.33, 0.24, 0.36]
    costs = problem.residuals([with_friction(f) for f in frictions])
    costs = np.einsum("ij,ij->j", costs, costs)
    rms = np.sqrt(costs / problem.rows)
    assert rms[0] < 1e-3
    assert rms[1] < rms[3] < rms[5] and rms[2] < rms[4] < rms[6]


def test_the_shooting_residual_is_the_same_bits_under_any_blas_kernel(tmp_path):
    """OpenBLAS picks its kernel by CPU (SkylakeX here, Haswell on AVX2-only and AMD machines).
    With BLAS in the residual its last bits differed between kernels, by 1e-6 relative once the
    start-velocity directions were projected out, and the search turned that into another fit
    on another machine (issue 25). Start velocities, alignment and projection: the same bits."""
    path = tmp_path / "log.csv"
    write_log(path, logged(aggressive(1, segments=8), with_friction(0.3)))
    script = (
        "import hashlib, sys\n"
        "from siege_mj.config import PhysicsParams\n"
        "from siege_mj.sim2real import shooting\n"
        "from siege_mj.sim2real.logio import read_log\n"
        "segments = shooting.cut_segments(read_log(sys.argv[1]))\n"
        "problem = shooting.ShootingProblem(segments, nthread=1)\n"
        "problem.set_velocity_basis(PhysicsParams(wheel_friction=0.3))\n"
        "params = [PhysicsParams(wheel_friction=f) for f in (0.25, 0.3, 0.35)]\n"
        "print(hashlib.sha256(problem.residuals(params).tobytes()).hexdigest())\n"
    )
    digests = set()
    for kernel in ({}, {"OPENBLAS_CORETYPE": "Haswell"}, {"OPENBLAS_CORETYPE": "Prescott"}):
        run = subprocess.run(
            [sys.executable, "-c", script, str(path)],
            env={**os.environ, **kernel},
            capture_output=True,
            text=True,
            check=True,
        )
        digests.add(run.stdout)
    assert len(digests) == 1, digests


def test_noise_floor_is_estimated_from_the_log():
    log = logged(aggressive(2), with_friction(0.5), seed=4)
    floor = shooting.noise_floor(log)
    assert floor.position_std_m == pytest.approx(0.005, rel=0.2)
    assert floor.yaw_std_rad == pytest.approx(0.01, rel=0.3)


@pytest.mark.slow
def test_latency_is_identified_from_step_responses():
    truth = dataclasses.replace(PhysicsParams(), actuation_latency_s=0.06)
    result = calibrate(logged(aggressive(5), truth, seed=1), ["actuation_latency_s"])
    (fit,) = result.fits
    # Identifiable needs a bootstrap spread of at most one 5 ms step: asserted with the margin.
    assert fit.identifiable and fit.value == pytest.approx(0.06)
    assert fit.bootstrap_std is not None and fit.bootstrap_std <= MARGIN * 0.005, fit.note


def test_speed_and_turn_rate_scales_are_identified():
    # A robot that achieves 85 % of its commanded speed and 92 % of its turn rate (issue 28).
    truth = dataclasses.replace(PhysicsParams(), speed_scale=0.85, yaw_rate_scale=0.92)
    result = calibrate(logged(aggressive(5, 12), truth, seed=1), ["speed_scale", "yaw_rate_scale"])
    for fit, value in zip(result.fits, (0.85, 0.92), strict=True):
        assert fit.identifiable and fit.value == pytest.approx(value, rel=0.02), fit.note


def test_a_heading_logged_in_degrees_is_a_poor_fit():
    # Issue 28: a log with yaw in degrees fitted with a 94 deg heading RMSE and passed, the quality
    # check reading positions only. Its heading residual is far above the yaw noise; a log in
    # radians stays near it.
    log = logged(aggressive(5, 12), with_friction(0.6), seed=1)
    track = log.track("pursuer0")
    pose = np.column_stack([track.pose[:, :2], np.degrees(track.pose[:, 2])])
    degrees = TrajectoryLog({"pursuer0": VehicleTrack("pursuer0", track.t, pose, track.cmd)})
    good = calibrate(log, ["wheel_friction"])
    bad = calibrate(degrees, ["wheel_friction"])
    assert good.heading_to_noise < POOR_FIT_RATIO * BORDERLINE and not good.poor_fit
    assert bad.heading_to_noise > POOR_FIT_RATIO / BORDERLINE and bad.poor_fit
    assert "POOR FIT: the heading residual" in bad.summary()


def test_friction_of_a_log_that_never_slips_is_not_identifiable():
    result = calibrate(logged(gentle(12.0), with_friction(0.6)), ["wheel_friction"])
    (fit,) = result.fits
    assert_clearly_not_identifiable(fit)
    assert result.physics.wheel_friction == PhysicsParams().wheel_friction  # kept, not written
    assert "WARNING" not in result.summary()


def test_a_fit_at_a_step_coarser_than_validated_is_flagged():
    """At a 10 ms step an excite log with friction 0.45 fitted 0.39, 13 % off, and reported it
    identified (docs/decisions.md): the report says the step was never validated."""
    coarse = dataclasses.replace(PhysicsParams(), timestep_s=0.01)
    truth = dataclasses.replace(coarse, wheel_friction=0.6)
    result = calibrate(logged(gentle(6.0), truth), ["wheel_friction"], initial=coarse)
    assert "physics.timestep_s = 0.01 s is coarser than the 0.005 s" in result.summary()


@pytest.mark.slow
def test_a_fit_that_cannot_explain_its_log_is_flagged(tmp_path, capsys, monkeypatch):
    """The robot drives at 70 % of its logged commands, which no friction explains: the report
    says POOR FIT, the TOML is marked, and the CLI exits 3 unless --accept-poor-fit. (At 80 % this
    log fitted at 2.13x the noise floor, a borderline poor fit; at 70 % 2.8x.)"""
    log_path, out = tmp_path / "robot.csv", tmp_path / "fitted.toml"
    write_log(log_path, logged(aggressive(3), with_friction(0.5), command_gain=0.7))
    argv = [*ONE_STAGE, str(log_path), "--params", "wheel_friction", "--out", str(out)]
    fitted = []
    real = calibrate_module.calibrate
    monkeypatch.setattr(
        calibrate_module, "calibrate", lambda *a, **k: fitted.append(real(*a, **k)) or fitted[-1]
    )
    assert _exit_code(argv) == 3
    captured = capsys.readouterr()
    assert "POOR FIT" in captured.out and "--accept-poor-fit" in captured.err
    assert "poor-fit verdict is borderline" not in captured.out
    record = tomllib.loads(out.read_text())["calibration"]
    assert record["poor_fit"] is True and record["poor_fit_accepted"] is False
    assert record["fit_to_noise"] > POOR_FIT_RATIO / MARGIN  # poor, and not by a hair
    # What the verdict was judged against, and on what.
    assert (record["objective"], record["reference"], record["judged_horizon_s"]) == (
        "aligned",
        "noise",
        1.0,
    )
    # The same fit again (calibrate is deterministic, so not recomputed): the flag alone changes.
    monkeypatch.setattr(calibrate_module, "calibrate", lambda *a, **k: fitted[0])
    assert _exit_code([*argv, "--accept-poor-fit"]) == 0
    assert load_params_file(out).calibration.poor_fit_accepted is True


def _exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)


@pytest.mark.slow
def test_cli_writes_params_that_replay_accepts(tmp_path, capsys):
    truth = dataclasses.replace(PhysicsParams(), wheel_torque_limit_nm=0.05)
    log_path = tmp_path / "robot.csv"
    write_log(log_path, logged(aggressive(4), truth))
    out = tmp_path / "fitted.toml"
    argv = [*ONE_STAGE, str(log_path), "--params", "wheel_torque_limit_nm", "--out", str(out)]
    assert _exit_code(argv) == 0
    printed = capsys.readouterr().out
    assert "position RMSE" in printed and "noise floor" in printed
    # Identified with room to spare (the note prints the reported 1 sigma).
    sigma = re.search(r"1 sigma = ([0-9.]+)%", printed)
    assert sigma is not None and float(sigma[1]) / 100 <= MARGIN * IDENTIFIABLE_REL_STD, printed
    assert "POOR FIT" not in printed and "borderline" not in printed
    params = load_params_file(out)
    assert params.physics.wheel_torque_limit_nm == pytest.approx(0.05, rel=0.05)
    assert params.calibration.identified == ("wheel_torque_limit_nm",)
    assert params.calibration.noise_position_std_m == pytest.approx(0.005, rel=0.25)
    assert (tmp_path / "fitted_fit.png").stat().st_size > 1000
    assert (
        main(["replay", str(log_path), "--params", str(out), "--out", str(tmp_path / "r.csv")]) == 0
    )


@pytest.mark.slow
def test_friction_and_torque_are_fitted_jointly_with_their_correlation():
    """The joint fit's grid, starts, local searches and correlation, with local searches of at most
    5 designs (12 by default): 11,628 rollouts instead of 17,892, both values within 1.4 % (a
    one-off run; the default search's joint fits are benchmarks/calibration_fits.py's and
    calibration_recovery.py's)."""
    truth = with_friction(0.3, wheel_torque_limit_nm=0.05)
    result = calibrate(
        logged(aggressive(1), truth), ["wheel_friction", "wheel_torque_limit_nm"], max_iter=4
    )
    values = {f.name: f.value for f in result.fits}
    assert values["wheel_friction"] == pytest.approx(0.3, rel=0.1)
    assert values["wheel_torque_limit_nm"] == pytest.approx(0.05, rel=0.1)
    assert result.correlated == ("wheel_friction", "wheel_torque_limit_nm")
    assert -1 <= result.correlation[0, 1] <= 1 and "correlation" in result.summary()


# -- logs as robots write them ---------------------------------------------------------------


def _fit(log: TrajectoryLog, identifiable: bool = True) -> float:
    """The fitted friction; with ``identifiable``, asserted clearly identifiable."""
    (fit,) = calibrate(log, ["wheel_friction"]).fits
    assert fit.std is not None
    if identifiable:
        assert_clearly_identifiable(fit)
    return fit.value


def _sparse(log: TrajectoryLog, keep_pose, keep_cmd) -> TrajectoryLog:
    """``log`` with poses only at rows where ``keep_pose(k)`` and commands where ``keep_cmd``."""
    tracks = {}
    for name in log.vehicles:
        track = log.track(name)
        k = np.arange(len(track.t))
        pose = np.where(np.array([keep_pose(i) for i in k])[:, None], track.pose, np.nan)
        cmd = np.where(np.array([keep_cmd(i, track.cmd) for i in k])[:, None], track.cmd, np.nan)
        both_missing = np.isnan(pose[:, 0]) & np.isnan(cmd[:, 0])
        tracks[name] = VehicleTrack(name, track.t[~both_missing], pose[~both_missing],
                                    cmd[~both_missing])  # fmt: skip
    return TrajectoryLog(tracks)


def excite_commands(seed: int = 0, duration_s: float = 20.0) -> np.ndarray:
    return excitation_log(["wheel_friction"], duration_s, seed=seed).track("pursuer0").cmd


@pytest.fixture(scope="module")
def slipping_log() -> TrajectoryLog:
    return logged(excite_commands(), with_friction(0.3), seed=2)


@pytest.mark.slow
def test_commands_logged_only_when_they_change_give_the_same_fit(slipping_log):
    def changed(i: int, cmd: np.ndarray) -> bool:
        return i == 0 or not np.array_equal(cmd[i], cmd[i - 1])

    sparse = _sparse(slipping_log, lambda i: True, changed)
    assert np.isnan(sparse.track("pursuer0").cmd[:, 0]).sum() > 50
    # The same fit to the last bit, 1 sigma, profile and verdict included. Not asserted
    # identifiable: this log's profile (4.1 % of 5 %) is borderline.
    (fit,) = calibrate(sparse, ["wheel_friction"]).fits
    assert fit == calibrate(slipping_log, ["wheel_friction"]).fits[0]
    assert fit.std is not None and fit.value == pytest.approx(0.3, rel=0.05)


def test_a_local_search_held_at_a_bound_stops_at_its_first_design(slipping_log):
    """A start at the friction's upper bound whose cost falls towards the bound: every further
    design would be the same points again (the slipping log's second start ran 13 of them, 55 %
    of its fit). One design, and the surface the 12 repeats ended on."""
    problem = calibrate_module._Problem(
        shooting.ShootingProblem(shooting.cut_segments(slipping_log)), ["wheel_friction"],
        PhysicsParams(),
    )  # fmt: skip
    low, high = problem.z_bounds()
    radius = (high - low) / (calibrate_module.GRID_POINTS[1] - 1)
    once = calibrate_module._refine(problem, high, radius, low, high, 0)
    one_design = problem.shooting.rollouts
    held = calibrate_module._refine(problem, high, radius, low, high, 12)
    assert problem.shooting.rollouts == 2 * one_design
    assert np.array_equal(held.center, high) and np.array_equal(
        held.segment_costs, once.segment_costs
    )


def test_a_local_search_swinging_between_two_designs_lays_each_once():
    """A start at a torque limit of 0.41 N·m, which the wheels of the torque log (8 holds) never
    reach: the cost is flat there, and the search swung between two designs for all its turns. In
    the full torque log such repeats were 4,617 of the fit's 8,398 rollouts (results/calibration/
    fits.txt: 3,781 without them, the same fits bit for bit). Each design once, and the search
    ends on the one of the two that its turn count lands on."""
    truth = dataclasses.replace(PhysicsParams(), wheel_torque_limit_nm=0.05)
    problem = calibrate_module._Problem(
        shooting.ShootingProblem(shooting.cut_segments(logged(aggressive(4, 8), truth))),
        ["wheel_torque_limit_nm"], PhysicsParams(),
    )  # fmt: skip
    laid: list[bytes] = []
    costs_at = problem.segment_costs_at
    problem.segment_costs_at = lambda points: laid.append(points.tobytes()) or costs_at(points)
    low, high = problem.z_bounds()
    radius = (high - low) / (calibrate_module.GRID_POINTS[1] - 1)
    start = np.linspace(low, high, calibrate_module.GRID_POINTS[1])[20]  # 0.41 N·m

    def search(turns: int) -> tuple[bytes, bytes]:
        laid.clear()
        surface = calibrate_module._refine(problem, start, radius, low, high, turns)
        return surface.center.tobytes(), surface.segment_costs.tobytes()

    even, odd = search(12), search(11)
    designs = len(laid)
    assert len(set(laid)) == designs < 12  # each design once, then the cycle is known
    # Without the shortcut, turn 11 and 12 lie on the two designs of the cycle, which the first
    # `designs` turns laid last: one ending each.
    assert even != odd
    assert {even, odd} == {search(designs - 1), search(designs - 2)}


@pytest.mark.slow
def test_poses_and_commands_at_different_rates(slipping_log):
    """Poses at 5 Hz, commands at 10 Hz, interleaved: command-only and pose-only rows. Half the
    poses pin the friction less: its verdict is borderline (the profile 5.7 % of 5 %), so what is
    asserted is that a withheld number is near and a reported one right."""
    half = _sparse(slipping_log, lambda i: i % 2 == 0, lambda i, c: True)
    (fit,) = calibrate(half, ["wheel_friction"]).fits
    assert fit.std is not None and fit.value == pytest.approx(0.3, rel=0.1)  # 0.3127
    assert not fit.identifiable or fit.value == pytest.approx(0.3, rel=0.05)


@pytest.mark.slow
def test_gaps_and_irregular_pose_times(tmp_path):
    """Poses at irregular times (70-130 ms apart) with a 2 s gap where the tracker lost the robot,
    commands every 100 ms, through the CSV file: pose-only, command-only and full rows. 40 s: of
    the 20 s log's irregular poses the friction's bootstrap 1 sigma was 2.2-4.3 % depending on the
    search's path (issue 25), a borderline verdict at 2.5 %; 40 s pin it clearly."""
    fine_hz = 100  # the robot's motion sampled finely, then logged as a tracker would
    cmd = np.repeat(excite_commands(duration_s=40.0), fine_hz // RATE_HZ, axis=0)
    t = np.arange(len(cmd)) / fine_hz
    dense = VehicleTrack("pursuer0", t, np.zeros((len(t), 3)), cmd)
    clean = replay_log(TrajectoryLog({"pursuer0": dense}), "mujoco", with_friction(0.3))
    rng = np.random.default_rng(0)
    rows = np.cumsum(rng.integers(7, 14, size=len(t)))
    rows = np.concatenate([[0], rows[rows < len(t)]])
    rows = rows[(t[rows] < 6.0) | (t[rows] > 8.0)]
    has_pose = np.zeros(len(t), bool)
    has_pose[rows] = True
    has_cmd = np.arange(len(t)) % (fine_hz // RATE_HZ) == 0
    keep = has_pose | has_cmd
    pose = clean.track("pursuer0").pose + rng.normal(size=(len(t), 3)) * NOISE
    pose[~has_pose] = np.nan
    logged_cmd = np.where(has_cmd[:, None], cmd, np.nan)
    path = tmp_path / "gappy.csv"
    track = VehicleTrack("pursuer0", t[keep], pose[keep], logged_cmd[keep])
    write_log(path, TrajectoryLog({"pursuer0": track}))
    read = read_log(path).track("pursuer0")
    assert (read.has_pose & ~read.has_cmd).any() and (read.has_cmd & ~read.has_pose).any()
    assert _fit(read_log(path)) == pytest.approx(0.3, rel=0.05)


@pytest.mark.slow
def test_several_vehicles_jointly_and_per_vehicle(tmp_path, capsys):
    a = logged(excite_commands(1), with_friction(0.2), seed=5, name="pursuer0")
    b = logged(excite_commands(2), with_friction(0.45), seed=6, name="pursuer1", start=(4, 0, 0))
    path = tmp_path / "two.csv"
    write_log(path, TrajectoryLog({**a.tracks, **b.tracks}))
    out = tmp_path / "fit.toml"
    argv = [*ONE_STAGE, str(path), "--params", "wheel_friction", "--out", str(out)]
    assert _exit_code([*argv, "--per-vehicle"]) == 0
    printed = capsys.readouterr().out
    first = load_params_file(tmp_path / "fit_pursuer0.toml")
    second = load_params_file(tmp_path / "fit_pursuer1.toml")
    # Each robot its own friction, as fitted (the summaries' table rows): pursuer0's verdict is
    # borderline (1 sigma 2.1 %), pursuer1's clear (1.8 %, profile 3.1 %); a number written only
    # where identified, and then right.
    fitted = re.findall(r"^wheel_friction +\S+ +([0-9.e+-]+)", printed, re.MULTILINE)
    assert [float(v) for v in fitted] == pytest.approx([0.2, 0.45], rel=0.1)
    for params, truth in ((first, 0.2), (second, 0.45)):
        written = params.physics.wheel_friction
        if "wheel_friction" in params.calibration.identified:
            assert written == pytest.approx(truth, rel=0.05)
        else:
            assert written == PhysicsParams().wheel_friction
    assert second.calibration.identified == ("wheel_friction",)
    assert first.calibration.vehicles == ("pursuer0",)
    # One fit to both robots explains them worse than each robot's own fit does.
    _exit_code([*argv, "--accept-poor-fit"])
    joint = load_params_file(out).calibration
    assert joint.vehicles == ("pursuer0", "pursuer1")
    assert joint.fit_to_noise > max(first.calibration.fit_to_noise, second.calibration.fit_to_noise)


HEADER = "t,vehicle,x,y,yaw,cmd_v,cmd_w\n"


def rows(n: int, vehicle: str = "pursuer0") -> str:
    return "".join(f"{k / 10},{vehicle},0,0,0,0.1,0\n" for k in range(n))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,vehicle,x,y,cmd_v,cmd_w\n" + "0,pursuer0,0,0,0,0\n" * 12, "yaw"),
        (
            HEADER + rows(12).replace("0.5,pursuer0", "0.3,pursuer0"),
            "line 7",
        ),  # time goes backwards
        (
            HEADER + rows(5) + rows(12)[len("0.0,pursuer0,0,0,0,0.1,0\n") * 4 :],
            "line",
        ),  # duplicated t
        (
            HEADER + rows(12).replace("0.3,pursuer0,0,0,0,0.1", "0.3,pursuer0,0,nan,0,0.1"),
            "column 'y'",
        ),
        (
            HEADER + rows(12).replace("0.3,pursuer0,0,0,0,0.1", "0.3,pursuer0,0,0,inf,0.1"),
            "column 'yaw'",
        ),
        (
            HEADER + rows(12).replace("0.3,pursuer0,0,0,0,0.1", "0.3,pursuer0,0,,0,0.1"),
            "column 'y'",
        ),  # a partly empty pose
        (HEADER + rows(12, "robot7"), "robot7"),
        (HEADER + rows(4), "pursuer0"),  # too short to fit
        (HEADER + "".join(f"{k},pursuer0,,,,0.1,0\n" for k in range(12)), "no segment"),
        (HEADER + "".join(f"{k / 10},pursuer0,0,0,0,,\n" for k in range(12)), "no command"),
        (HEADER + "".join(f"{k},pursuer0,0,0,0,0.1,0\n" for k in range(12)), "no segment"),
        (HEADER + "".join(f"{k / 10},pursuer0,0,0,0,0,0\n" for k in range(20)), "never moves"),
        (HEADER + rows(20), "command file"),
    ],
    ids=[
        "missing-column",
        "non-monotonic",
        "duplicated",
        "nan",
        "inf",
        "partial-pose",
        "unknown-vehicle",
        "too-short",
        "no-poses",
        "no-commands",
        "poses-too-sparse",
        "never-moves",
        "a-command-file",
    ],
)
def test_malformed_or_uninformative_logs_give_one_line_errors(tmp_path, capsys, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    assert main(["calibrate", str(path), "--out", str(tmp_path / "f.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.csv" in err and message in err and "Traceback" not in err


def test_unknown_parameter_and_bad_horizon_are_named(tmp_path, capsys):
    path = tmp_path / "log.csv"
    path.write_text(HEADER + rows(12))
    out = str(tmp_path / "f.toml")
    assert main(["calibrate", str(path), "--params", "wheel_grip", "--out", out]) == 2
    assert "'wheel_grip'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(["calibrate", str(path), "--horizon-s", "0", "--out", out])
    assert exit_.value.code == 2 and "--horizon-s" in capsys.readouterr().err
    assert read_log(path).vehicles == ("pursuer0",)


# -- no confident wrong answer (issue 28) -------------------------------------------------------

# The uncertainty design of `calibrate` on a noise-free `excite` log replayed at nominal physics
# (friction 1, torque limit 0.1 N m), fitted for both (the default): each row one friction (log
# spaced, 0.857-0.947), each column one torque limit (0.095-0.105). The torque limit's cost rises
# a hundredfold across the box, friction's sixfold; the cubic fitted to these 25 costs placed
# friction at 0.8915 with a 1 sigma of 1 %, while every row's measured cost falls towards 1.0.
ISSUE_DESIGN_CENTRE = np.array([-0.10484191176345249, -2.303835092994045])
ISSUE_DESIGN_COSTS = np.array([
    [2.962792e-04, 6.615349e-05, 4.417113e-06, 1.178255e-04, 4.701070e-04],
    [2.899033e-04, 6.242848e-05, 3.104748e-06, 5.813231e-05, 3.299502e-04],
    [2.839540e-04, 5.909933e-05, 2.081764e-06, 5.838140e-05, 2.950586e-04],
    [2.784263e-04, 5.607383e-05, 1.278430e-06, 5.859834e-05, 2.237209e-04],
    [2.732925e-04, 5.340977e-05, 7.129181e-07, 6.041975e-05, 2.259879e-04],
])  # fmt: skip


def test_a_surface_dominated_by_a_steeper_parameter_does_not_report_the_other():
    """Issue 28's confidently wrong fit: the polynomial's friction is 11 % off the truth and its
    curvature says 1 %; the measured costs along friction disagree, so it is reported not
    identifiable (and kept at its initial value), the torque limit still identified."""
    units = calibrate_module._design(2)
    costs = ISSUE_DESIGN_COSTS.reshape(1, -1)
    u, hessian = calibrate_module._polynomial_minimum(units, costs[0])
    centre = ISSUE_DESIGN_CENTRE + u * 0.05
    surface = calibrate_module._Surface(
        centre, np.full(2, 0.05), units, costs, ISSUE_DESIGN_CENTRE, hessian, 544
    )
    assert abs(math.exp(centre[0]) - 1.0) > 0.08  # the polynomial's answer: far from the truth
    assert abs(math.exp(centre[1]) - 0.1) < 0.001  # and right for the steep parameter
    fits = [
        Fit("wheel_friction", 1.0, math.exp(centre[0]), 0.009, True),
        Fit("wheel_torque_limit_nm", 0.1, math.exp(centre[1]), 1e-4, True),
    ]
    checked = calibrate_module._check_lines(None, surface, fits)
    assert not checked[0].identifiable and "measured cost along it is lowest at 0.9466" in (
        checked[0].note
    )
    assert checked[1].identifiable and checked[1] == fits[1]


def test_a_smooth_surface_passes_the_measured_line_check():
    """A quadratic bowl (with jitter below 4 residual variances) agrees with its polynomial along
    every line: nothing is flagged."""
    units = calibrate_module._design(2)
    rng = np.random.default_rng(0)
    costs = (1.0 + (units[:, 0] - 0.2) ** 2 + 3 * (units[:, 1] + 0.1) ** 2) * 1e-3
    costs = (costs + rng.normal(size=len(costs)) * 1e-6).reshape(1, -1)
    u, hessian = calibrate_module._polynomial_minimum(units, costs[0])
    surface = calibrate_module._Surface(u * 0.1, np.full(2, 0.1), units, costs, np.zeros(2),
                                        hessian, 500)  # fmt: skip
    assert all(calibrate_module._line_disagreement(surface, i) is None for i in range(2))


def test_a_jitter_limited_fit_reports_the_1_sigma_of_its_profile():
    """Issue 28's confidently wrong torque limit (noise-free nominal log: 0.0995, 0.5 % off, with
    a 1 sigma of 0.08 %): a cost kinked at the truth (steeper above it, as where wheels stop
    saturating) that no quartic follows, on segments that all agree (the bootstrap cannot move).
    The curvature, the bootstrap and the design put the truth over 10 of their sigma away; the
    reported 1 sigma, half the jitter-widened profile's wider side, holds it within 3."""
    units = calibrate_module._design(1)
    u = units[:, 0]
    cost = 1e-7 + 1e-5 * np.where(u > 0, 3.0, 1.0) * u**2 + 2e-7 * np.abs(u)
    costs = np.tile(cost / 3, (3, 1))  # three identical segments
    centre, radius = np.array([math.log(0.1)]), np.array([0.05])
    best, hessian = calibrate_module._polynomial_minimum(units, cost)
    z = centre + best * radius
    surface = calibrate_module._Surface(z, radius, units, costs, centre, hessian, 500)
    problem = calibrate_module._Problem(None, ["wheel_torque_limit_nm"], PhysicsParams())
    counts = np.random.default_rng(0).multinomial(3, [1 / 3] * 3, size=400)
    (fit,), _ = calibrate_module._uncertainty(
        problem, surface, problem.to_params(z), PhysicsParams(), counts, z
    )
    error = abs(fit.value - 0.1)
    assert error > 0.003 * 0.1  # the polynomial's minimum is 0.4 % off the kink
    old = max(fit.formal_std, fit.bootstrap_std, fit.design_std)
    assert error / old > 10
    assert fit.std == fit.profile_std and error / fit.std < 3


def test_a_stage_whose_value_the_horizon_moves_is_not_identified():
    """The recovery sweep's aggressive log, friction 0.3: the 6 s stage (three segments) fitted
    0.3244 (+8.1 %) with a 1 sigma of 2.1 %, identified, and was reported for its smaller 1 sigma;
    the 4 s stage before it had fitted 0.3094. A 4.8 % move from one horizon to the next is the
    horizon's, not the data's: not identified. Friction 0.5's 0.489 after 0.4829 (1.3 %) stays."""
    fit = Fit("wheel_friction", 1.0, 0.3244, 0.00691, True, "1 sigma = 2.1%")
    before = Fit("wheel_friction", 1.0, 0.3094, 0.0099, False, "not identifiable")
    (checked,) = calibrate_module._stage_agreement([fit], [before], 0.005)
    assert not checked.identifiable and "moved 4.7% from the previous stage" in checked.note
    assert checked.stage_std == checked.std == pytest.approx(0.3244 * math.log(0.3244 / 0.3094))
    fit = Fit("wheel_friction", 1.0, 0.489, 0.012, True, "1 sigma = 2.5%")
    before = Fit("wheel_friction", 1.0, 0.4829, 0.0198, False, "not identifiable")
    (checked,) = calibrate_module._stage_agreement([fit], [before], 0.005)
    assert checked.identifiable and checked.std == 0.012 and checked.stage_std < 0.012
    latency = Fit("actuation_latency_s", 0.0, 0.1, 0.0025, True, "scanned")
    moved = Fit("actuation_latency_s", 0.0, 0.09, 0.0025, True, "scanned")
    (checked,) = calibrate_module._stage_agreement([latency], [moved], 0.005)
    assert not checked.identifiable and "moved 10 ms" in checked.note


def test_a_latency_whose_cost_stays_within_the_noise_over_steps_is_not_identified():
    """The recovery sweep's gentle log: three segments agree on 0.08 s (the bootstrap of 10
    distinct resamples never moves), but the total cost stays within 4 residual variances over
    0.055-0.1 s (these rises, relative to the best cost, are its 6 s stage's): not identified.
    A cost that rises by many variances a step away is."""
    dt, dof = 0.005, 470
    latencies = np.arange(51) * dt
    rises = {0.055: 8.38e-3, 0.06: 5.36e-3, 0.065: 3.02e-3, 0.07: 1.34e-3, 0.075: 0.33e-3,
             0.08: 0.0, 0.085: 0.35e-3, 0.09: 1.42e-3, 0.095: 3.23e-3, 0.1: 5.83e-3}  # fmt: skip
    total = np.array([1.0 + rises.get(round(x, 3), 0.02) for x in latencies]) * 0.0107
    costs = np.tile(total / 3, (3, 1))
    counts = np.random.default_rng(0).multinomial(3, [1 / 3] * 3, size=400)
    fitted = dataclasses.replace(PhysicsParams(), actuation_latency_s=0.08)
    fit = calibrate_module._latency_fit(latencies, costs, fitted, PhysicsParams(), counts, dt, dof)
    assert fit.bootstrap_std < 1e-12  # what passed it before
    assert not fit.identifiable and "2 sigma profile [0.055, 0.100]" in fit.note, fit.note
    assert fit.std == pytest.approx(0.0125)  # half of 0.08 - 0.055
    sharp = np.where(np.isclose(latencies, 0.08), 1.0, 1.1) * 0.0107
    fit = calibrate_module._latency_fit(
        latencies, np.tile(sharp / 3, (3, 1)), fitted, PhysicsParams(), counts, dt, dof
    )
    assert fit.identifiable and fit.profile == (0.08, 0.08), fit.note


# -- horizons grown from the data, open-loop objective, reference model (issue 28) ---------------


@pytest.fixture(scope="module")
def stepping_log() -> TrajectoryLog:
    """7 s of steps from rest and turns at 10 Hz, noise-free, at nominal physics but 60 ms late."""
    rows = [(0.0, 0.0)] * 5 + [(0.4, 0.0)] * 10 + [(0.2, 1.0)] * 10 + [(0.0, 0.0)] * 5
    cmd = np.array(rows * 2 + rows[:10])
    truth = dataclasses.replace(PhysicsParams(), actuation_latency_s=0.06)
    return logged(cmd, truth, noise=(0.0, 0.0, 0.0))


def test_the_horizon_grows_as_far_as_the_log_gives_segments(stepping_log):
    names = stepping_log.vehicles
    assert calibrate_module.stage_horizons(stepping_log, names, None) == [1.0, 2.0]
    assert calibrate_module.stage_horizons(stepping_log, names, 3.0) == [3.0]
    # 7 s give two 4 s segments, under MIN_STAGE_SEGMENTS: the growth stops at 2 s.
    assert len(shooting.cut_segments(stepping_log, 4.0)) < calibrate_module.MIN_STAGE_SEGMENTS


def test_a_long_log_is_fitted_on_segments_spread_within_the_budget(stepping_log):
    (segment,) = shooting.cut_segments(stepping_log, 1.0)[:1]
    many = [
        dataclasses.replace(segment, start_s=segment.start_s + k, times_s=segment.times_s + k)
        for k in range(600)
    ]
    kept = calibrate_module.spread_segments(many, 30.0)
    length = float(segment.times_s[-1] - segment.start_s)
    assert kept[0] is many[0] and kept[-1] is many[-1]
    assert 30.0 - length <= sum(float(s.times_s[-1] - s.start_s) for s in kept) <= 30.0 + length
    assert calibrate_module.spread_segments(many[:10], 30.0) == many[:10]
    assert calibrate_module.spread_segments(many, None) == many


def test_open_loop_segments_are_scored_as_simulated(stepping_log):
    """Open loop: no alignment and no start-velocity freedom (nuisance 0), the segments start at
    their anchor; at the truth the residual is the start estimate's alone, a wrong speed scale
    multiplies it."""
    segments = shooting.cut_segments(stepping_log, 2.0, lead_in_s=0.0)
    assert all(s.start_s == s.times_s[0] for s in segments)
    problem = shooting.ShootingProblem(segments, nthread=1, open_loop=True)
    problem.set_velocity_basis(PhysicsParams())
    assert problem.nuisance_dof == 0
    truth = dataclasses.replace(PhysicsParams(), actuation_latency_s=0.06)
    slow = dataclasses.replace(truth, speed_scale=0.9)
    residuals = problem.residuals([truth, slow])
    rms = np.sqrt(np.mean(residuals**2, axis=0))
    assert rms[0] < 0.002 and rms[1] > 5 * rms[0]


def test_a_grown_fit_reports_its_stages_and_the_open_loop_references(stepping_log, tmp_path):
    """Latency alone (cheap: scans), grown over 1 and 2 s: identified at the truth, each stage
    reported, the quality judged on the 2 s segments, the four models' open-loop errors given;
    with the twin as reference, a fit predicting worse than the nominal twin is poor."""
    result = calibrate_module.calibrate(stepping_log, ["actuation_latency_s"], reference="twin")
    (fit,) = result.fits
    assert fit.identifiable and fit.value == pytest.approx(0.06)
    assert len(result.stages) == 2 and result.judged_horizon_s == 2.0
    assert set(result.prediction) == {"mujoco_fitted", "mujoco_initial", "twin_nominal",
                                      "twin_fitted"}  # fmt: skip
    fitted, twin = result.prediction["mujoco_fitted"], result.prediction["twin_nominal"]
    assert fitted[0] < 0.5 * twin[0] and not result.poor_fit
    worse = dataclasses.replace(
        result, prediction={**result.prediction, "mujoco_fitted": (2 * twin[0], twin[1])}
    )
    assert worse.poor_fit and "POOR FIT: the fitted MuJoCo model predicts" in worse.summary()
    assert "stage 1 s" in result.summary() and "stage 2 s" in result.summary()
    # The [calibration] record says which objective and reference the verdict used.
    path = tmp_path / "fit.toml"
    path.write_text(physics_to_toml(result.physics, None, result.quality("log.csv")))
    record = load_params_file(path).calibration
    assert (record.objective, record.reference, record.judged_horizon_s) == ("aligned", "twin", 2.0)
    assert record.poor_fit is False


def test_the_shipped_real_robot_fits_still_load():
    """baselines/real/*.toml were written before [calibration] recorded the objective and the
    reference: they load, those keys at their "not recorded" defaults or as written."""
    root = Path(__file__).resolve().parents[1] / "baselines" / "real"
    files = sorted(root.glob("*.toml"))
    assert len(files) >= 2
    for path in files:
        record = load_params_file(path).calibration
        assert record is not None and record.params
        assert record.objective in ("", "aligned", "open_loop")
        assert record.reference in ("", "noise", "twin")
