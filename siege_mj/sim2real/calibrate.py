"""Fit physics parameters to a logged trajectory (``siege-mj calibrate``).

The residual is multiple shooting (:mod:`siege_mj.sim2real.shooting`): the log cut into short
segments, each simulated from its logged start and aligned to its logged poses. It is smooth in the
parameters, where a 16 s open-loop replay is chaotic (docs/decisions.md, "Calibration by multiple
shooting").

- **Global search, then local.** A grid across the bounds (log-spaced; the full grid for up to two
  parameters, coordinate scans for more) is evaluated as one batch: every (candidate, segment) pair
  is a world of ``mujoco.batch``. A local response-surface search refines the best grid point and
  the grid's other local minima: a polynomial fitted to a batched design of points around the
  centre, its minimum the next centre, the box shrinking towards the cost's curvature. The residual
  jitters at the 0.5 % scale (contact events moving by a physics step), which finite differences
  (``mujoco.minimize``) followed into false minima; the polynomial averages over it.
- **Latency** moves command arrivals by whole physics steps, so the residual is piecewise constant
  in it: it is scanned over every step within its bounds, alternating with the other parameters'
  fit.
- **Uncertainty from the data.** The formal 1σ (the polynomial's curvature, 2σ²H⁻¹) trusts that
  residuals are independent; they are not along a segment, and the jitter is not noise. A
  bootstrap over segments (the polynomial refitted to each resample's segment costs) measures how
  much the answer moves with the data. It refits the same design points, so it cannot see how
  much the points place the minimum: the design 1σ is how far the wide uncertainty design's
  minimum lies from the narrower last design's. The largest of these is reported, with the
  parameters' correlations and a 2σ profile interval widened by the jitter; the reported 1σ is
  never below half that interval's wider side. Latency's bootstrap takes the best scanned step of
  each resample; its profile is the scanned steps within 4 residual variances of the best.
- **Identifiable** means the reported 1σ is at most :data:`IDENTIFIABLE_REL_STD` of the value, the
  profile interval within :data:`PROFILE_REL_SPREAD` on both sides (for latency: a bootstrap
  spread of at most one physics step and a profile within :data:`LATENCY_PROFILE_STEPS` steps),
  and the fit not pinned at a bound. Other parameters keep
  their initial values in the written physics, and the report says why.
- **Honest about the fit.** The log's pose noise is estimated from the log itself; the fit's
  position RMSE at the fitted values is compared with what that noise alone would leave. Above
  :data:`POOR_FIT_RATIO` times that the fit is flagged as poor: the model cannot explain the log
  (wrong parameters, unmodelled effects, or a log the vehicles' mutual collisions shaped).

- **The same numbers on every machine.** The search is a chain of discrete choices (grid minima,
  polynomial minima on a dense grid, box sizes) over a jagged cost, so one different last bit
  early on sends it to another end: with OpenBLAS's Haswell or generic kernel instead of this
  machine's SkylakeX one, a log's friction was fitted 0.3166 instead of 0.3007, its verdict flipped
  (results/calibration/spread.txt). The residual is therefore computed without BLAS (elementwise
  numpy and pairwise sums, whose order does not depend on the CPU), and what enters MuJoCo or
  weights the residual is rounded (parameter values and the yaw weight to
  :data:`PARAMETER_DIGITS` digits, start velocities to 1e-9): the remaining rounding differences
  (the polynomials' least squares) stay far below both. A verdict within :data:`BORDERLINE` of
  its threshold says so: reproducible is not robust, and another log's or version's path may
  decide it otherwise.

``mujoco.sysid`` was weighed again (docs/decisions.md): its residuals come from ``mujoco.rollout``
of sensor time series and it recompiles the spec per parameter vector; a ``CustomRolloutFn`` would
carry our segments, latency and alignment, leaving it only the optimizer and the formal intervals.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import itertools
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from siege_mj.config import FitQuality, PhysicsParams, VehicleSpec
from siege_mj.files import prepare_output, save_figure
from siege_mj.geometry import wrap_angle
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.sim2real.logio import TrajectoryLog
from siege_mj.sim2real.shooting import (
    DEFAULT_LEAD_IN_S,
    NoiseFloor,
    Segment,
    ShootingProblem,
    UnidentifiableLogError,
    cut_segments,
    noise_floor,
)
from siege_mj.sim2real.twin_shooting import KinematicShootingProblem

# name -> (lower bound, upper bound, fitted in log space): the vehicle dynamics' calibratable list
BOUNDS: dict[str, tuple[float, float, bool]] = {
    p.name: (p.low, p.high, p.log_space) for p in vehicle_dynamics().calibratable
}
CALIBRATABLE = tuple(BOUNDS)
# The models calibrate fits: MuJoCo (every parameter) or the kinematic twin (those acting in it)
CALIBRATION_BACKENDS = ("mujoco", "kinematic")
LATENCY = "actuation_latency_s"
MIN_POSITION_NOISE_M = 5e-4  # noise floors below this are taken as this (noise-free test logs)
MIN_YAW_NOISE_RAD = 1e-3
# Reported only if the data pin it to 2.5 % (1σ) and its jitter-aware 2σ profile to ±5 %: on one
# command log under 5 noise draws a fit 6.1 % off reported a 1σ of 2.0 %, which the profile
# catches (docs/decisions.md).
IDENTIFIABLE_REL_STD = 0.025
PROFILE_REL_SPREAD = 0.05
EDGE_SHARE = 0.25  # resampled minima at the design box's edge beyond this share: no minimum
POOR_FIT_RATIO = 2.0  # a fit whose RMSE exceeds twice the noise's is flagged
# A verdict whose statistic lies within 20 % of its threshold (1 sigma in 2.0-3.1 %, fit/noise in
# 1.6-2.5x, ...) is reported as borderline: the search's path over the jagged cost moved one
# log's 1 sigma between 2.2 and 4.3 % (issue 25), so a slightly different log or code may decide
# it otherwise. The verdict itself is unchanged.
BORDERLINE = 0.8
BORDERLINE_NOTE = "borderline: within 20 % of a threshold"
MIN_ROWS_PER_VEHICLE = 10
GRID_POINTS = {1: 25, 2: 9}  # log-spaced grid points per parameter; coordinate scans beyond 2
SCAN_POINTS = 9
# The step of the recovery sweep (results/calibration/recovery.txt) and of the tests: the default.
VALIDATED_TIMESTEP_S = PhysicsParams().timestep_s
MULTI_STARTS = 3  # local searches from the best grid point and the grid's next local minima
BOOTSTRAP_RESAMPLES = 400
REFINE_BOX_SIGMAS = 6.0  # the local search's box shrinks to ±6 sigma of the cost's curvature
UNCERTAINTY_BOX_SIGMAS = 10.0  # the bootstrap's design spans ±10 sigma
# Boxes never shrink below ±5 % (in the log coordinates): the residual jitters at the 0.5 %
# scale (contact events shift by a physics step), and a polynomial fitted to a narrower box
# follows the jitter (docs/decisions.md).
MIN_BOX = 0.05
# Latency is scanned every 5th physics step (25 ms at 5 ms) across its bounds, then every step
# around the best of those: 19 rollouts of the log instead of 51 (issue 28's speed); a stage's
# last scan, whose resamples decide identifiability, takes every step.
LATENCY_COARSE_STEPS = 5
# Latency is identified when its 1 sigma (the bootstrap's, or half the 2-sigma profile's wider
# side) is at most one physics step: the profile within this many steps of the fit. On the
# gentle log of the recovery sweep, 0.1 s fitted 0.08 s from three 6 s segments, whose
# bootstrap (10 distinct resamples) never moved, while the cost stayed within 4 residual
# variances over 0.055-0.100 s (docs/decisions.md).
LATENCY_PROFILE_STEPS = 2
# Parameter values are rounded to 9 significant digits before they reach MuJoCo. The search's
# arithmetic (lstsq, dot products) rounds differently with OpenBLAS's kernel for the CPU
# (SkylakeX, Haswell, generic); the simulation is chaotic at the ulp scale and the residual jagged,
# so one ulp in a design point moved the fitted friction of one log from 0.3007 to 0.3166
# (results/calibration/spread.txt). Rounded, every machine simulates the same points.
PARAMETER_DIGITS = 9
# Segment lengths of a grown fit (issue 28): short segments keep the residual smooth for the
# global search, long ones pin what only builds up over seconds (friction on a slipping log: 4 %
# at 1 s, 1.6 % at 6 s) and show model errors short ones hide. Each stage starts from the last.
GROWN_HORIZONS_S = (1.0, 2.0, 4.0, 6.0)
MIN_STAGE_SEGMENTS = 3  # a longer stage is tried only if the log gives it this many segments
# A stage fits at most this much simulated time (segments and lead-ins), spread evenly over the
# log: a search evaluates hundreds of parameter sets, so its cost grows with the segments it
# simulates (issue 28: a 10-minute log in <= 120 s); the quality is still judged on every
# segment. 30 s left a real robot's stages 5-7 segments, whose speed scale moved by 5 % from
# stage to stage (0.966-1.016 on the Create's 120 s) and predicted worse than nominal.
SEGMENT_BUDGET_S = 120.0
WARM_ITERATIONS = 3  # designs of each local search after the first stage (max_iter before)
OBJECTIVES = ("aligned", "open_loop")
REFERENCES = ("noise", "twin")


def snap_parameter(value: float) -> float:
    """``value`` rounded to :data:`PARAMETER_DIGITS` significant digits (correctly rounded
    decimal: the same on every machine)."""
    return float(f"{value:.{PARAMETER_DIGITS}g}")


@dataclasses.dataclass(frozen=True)
class Fit:
    """One parameter's result; ``std`` is the largest of the formal, bootstrap, design, profile
    and (a grown fit's later stages) stage 1σ."""

    name: str
    initial: float
    value: float
    std: float | None
    identifiable: bool
    note: str = ""
    formal_std: float | None = None
    bootstrap_std: float | None = None
    profile: tuple[float, float] | None = None  # the 2-sigma profile interval (continuous ones)
    borderline: bool = False  # a statistic within BORDERLINE of its threshold decided it
    design_std: float | None = None  # the wide and the narrow design's minima apart
    profile_std: float | None = None  # half the 2-sigma profile interval's wider side
    stage_std: float | None = None  # the change from the previous stage's value (grown fits)

    @property
    def relative_std(self) -> float:
        """The reported 1σ over the value (inf without one): what :data:`IDENTIFIABLE_REL_STD`
        bounds."""
        if self.std is None:
            return math.inf
        return self.std / max(abs(self.value), 1e-12)

    @property
    def profile_spread(self) -> float:
        """The profile interval's wider side over the value (inf without one): what
        :data:`PROFILE_REL_SPREAD` bounds."""
        if self.profile is None:
            return math.inf
        lo, hi = self.profile
        return max(self.value - lo, hi - self.value) / max(abs(self.value), 1e-12)


@dataclasses.dataclass(frozen=True)
class CalibrationResult:
    """Fitted parameters, the physics to write out, and how well they explain the log."""

    fits: list[Fit]
    physics: PhysicsParams
    noise: NoiseFloor
    horizon_s: float
    segments: int
    poses: int
    position_rmse_before_m: float
    position_rmse_after_m: float
    heading_rmse_before_rad: float
    heading_rmse_after_rad: float
    noise_rmse_m: float  # what pose noise alone leaves of the aligned residual
    noise_heading_rmse_rad: float  # what yaw noise alone leaves of the aligned heading residual
    correlation: np.ndarray  # (n, n) between the fitted continuous parameters
    correlated: tuple[str, ...]  # their names, the order of ``correlation``
    evaluations: int  # (parameter set, segment) rollouts
    vehicles: tuple[str, ...]
    simulated_before: list[np.ndarray]  # aligned simulated poses of each segment
    simulated_after: list[np.ndarray]
    segment_times: list[np.ndarray]
    segment_vehicles: list[str]
    objective: str = "aligned"
    reference: str = "noise"
    backend: str = "mujoco"  # the model fitted: "mujoco" or "kinematic" (the twin)
    judged_horizon_s: float = 0.0  # the horizon of the segments the fit's quality is judged on
    stages: tuple[str, ...] = ()  # one line per horizon stage
    # Open-loop prediction after judged_horizon_s: model -> (position RMSE m, heading RMSE rad)
    # (open_loop_check).
    prediction: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)

    @property
    def fit_to_noise(self) -> float:
        """The fit's position RMSE over what the log's noise alone would leave."""
        return self.position_rmse_after_m / max(self.noise_rmse_m, 1e-12)

    @property
    def heading_to_noise(self) -> float:
        """The fit's heading RMSE over what the log's yaw noise alone would leave."""
        return self.heading_rmse_after_rad / max(self.noise_heading_rmse_rad, 1e-12)

    @property
    def fitted_model(self) -> str:
        """The :attr:`prediction` key of the model this fit made: ``mujoco_fitted`` or, for a
        fit of the kinematic twin, ``twin_fitted``."""
        return "twin_fitted" if self.backend == "kinematic" else "mujoco_fitted"

    @property
    def worse_than_reference(self) -> bool:
        """The fitted model's open-loop prediction after :attr:`judged_horizon_s` is worse (in
        position or heading RMSE) than the nominal kinematic twin's; False without one."""
        fitted, twin = self.prediction.get(self.fitted_model), self.prediction.get("twin_nominal")
        if fitted is None or twin is None:
            return False
        return fitted[0] > twin[0] or fitted[1] > twin[1]

    @property
    def poor_fit(self) -> bool:
        """Reference ``"noise"``: the fit does not come down to the noise, in position or in
        heading (a heading logged in degrees fits positions but not headings). Reference
        ``"twin"`` (real logs, whose tracker noise no model comes down to): the fitted model
        predicts worse than the nominal kinematic twin."""
        if self.reference == "twin":
            return self.worse_than_reference
        return max(self.fit_to_noise, self.heading_to_noise) > POOR_FIT_RATIO

    @property
    def poor_fit_borderline(self) -> bool:
        """The poor-fit verdict is within :data:`BORDERLINE` of its threshold, either way."""
        if self.reference == "twin":
            fitted = self.prediction.get(self.fitted_model)
            twin = self.prediction.get("twin_nominal")
            if fitted is None or twin is None:
                return False
            worst = max(fitted[0] / max(twin[0], 1e-12), fitted[1] / max(twin[1], 1e-12))
            return BORDERLINE < worst < 1 / BORDERLINE
        worst = max(self.fit_to_noise, self.heading_to_noise)
        return BORDERLINE * POOR_FIT_RATIO < worst < POOR_FIT_RATIO / BORDERLINE

    def quality(self, log_name: str = "", accepted: bool = False) -> FitQuality:
        """The ``[calibration]`` record of this fit."""
        return FitQuality(
            log=log_name,
            params=tuple(f.name for f in self.fits),
            identified=tuple(f.name for f in self.fits if f.identifiable),
            not_identifiable=tuple(f.name for f in self.fits if not f.identifiable),
            vehicles=self.vehicles,
            horizon_s=self.horizon_s,
            segments=self.segments,
            noise_position_std_m=self.noise.position_std_m,
            noise_yaw_std_rad=self.noise.yaw_std_rad,
            position_rmse_m=self.position_rmse_after_m,
            noise_rmse_m=self.noise_rmse_m,
            fit_to_noise=self.fit_to_noise,
            heading_to_noise=self.heading_to_noise,
            poor_fit=self.poor_fit,
            poor_fit_accepted=self.poor_fit and accepted,
            objective=self.objective,
            reference=self.reference,
            judged_horizon_s=self.judged_horizon_s,
            backend=self.backend,
        )

    def summary(self) -> str:
        """A human-readable report: the table, the correlations, the fit against the noise."""
        out = io.StringIO()
        out.write(
            f"{'parameter':24s} {'initial':>10s} {'fitted':>17s} {'1 sigma':>10s} "
            f"{'formal':>9s} {'bootstrap':>9s} {'design':>9s} {'profile':>9s} {'stage':>9s}  note\n"
        )
        for fit in self.fits:
            value = f"{fit.value:.4g}" + ("" if fit.identifiable else " (kept)")
            std, formal, boot, design, profile, stage = (
                f"{v:.3g}" if v is not None else "-"
                for v in (
                    fit.std,
                    fit.formal_std,
                    fit.bootstrap_std,
                    fit.design_std,
                    fit.profile_std,
                    fit.stage_std,
                )
            )
            out.write(
                f"{fit.name:24s} {fit.initial:10.4g} {value:>17s} {std:>10s} {formal:>9s} "
                f"{boot:>9s} {design:>9s} {profile:>9s} {stage:>9s}  {fit.note}\n"
            )
        for (i, a), (j, b) in itertools.combinations(enumerate(self.correlated), 2):
            out.write(f"correlation {a} / {b}: {self.correlation[i, j]:+.2f}\n")
        out.write(
            f"{self.segments} segments of {self.horizon_s:g} s ({self.poses} poses) from "
            f"{', '.join(self.vehicles)}; {self.evaluations} segment rollouts\n"
            f"pose noise estimated from the log: {self.noise.position_std_m * 1e3:.1f} mm, "
            f"{math.degrees(self.noise.yaw_std_rad):.2f} deg (1 sigma per axis)\n"
            f"position RMSE {self.position_rmse_before_m * 1e3:.1f} mm -> "
            f"{self.position_rmse_after_m * 1e3:.1f} mm; noise alone leaves "
            f"{self.noise_rmse_m * 1e3:.1f} mm: the fit is {self.fit_to_noise:.2f}x the noise "
            f"floor; heading RMSE {math.degrees(self.heading_rmse_before_rad):.2f} deg -> "
            f"{math.degrees(self.heading_rmse_after_rad):.2f} deg; yaw noise alone leaves "
            f"{math.degrees(self.noise_heading_rmse_rad):.2f} deg: {self.heading_to_noise:.2f}x\n"
        )
        if len(self.stages) > 1:
            out.write(
                f"horizon grown over {len(self.stages)} stages, each from the last one's fit; "
                f"reported: the {self.horizon_s:g} s stage's (most parameters identified, then "
                f"the smallest 1 sigma); quality judged on the {self.judged_horizon_s:g} s "
                "segments\n"
            )
            for line in self.stages:
                out.write(f"  stage {line}\n")
        if self.prediction:
            out.write(
                f"open-loop prediction from logged poses after {self.judged_horizon_s:g} s "
                "(position / heading RMSE): "
                + "; ".join(
                    f"{model} {p * 1e3:.1f} mm / {math.degrees(h):.2f} deg"
                    for model, (p, h) in self.prediction.items()
                )
                + "\n"
            )
        if self.poor_fit and self.reference == "twin":
            out.write(
                f"POOR FIT: the fitted {'twin' if self.backend == 'kinematic' else 'MuJoCo model'} "
                "predicts the log worse after "
                f"{self.judged_horizon_s:g} s than the nominal kinematic twin (the reference); "
                "do not trust the numbers above.\n"
            )
        elif self.poor_fit:
            worst, what = max((self.fit_to_noise, "position"), (self.heading_to_noise, "heading"))
            out.write(
                f"POOR FIT: the {what} residual is {worst:.1f}x what the log's noise "
                f"explains (threshold {POOR_FIT_RATIO:g}x). The model with these parameters "
                "does not reproduce the log; do not trust the numbers above.\n"
            )
        if self.poor_fit_borderline:
            threshold = "the twin's error" if self.reference == "twin" else f"{POOR_FIT_RATIO:g}x"
            out.write(f"the poor-fit verdict is {BORDERLINE_NOTE} ({threshold})\n")
        if self.physics.timestep_s > VALIDATED_TIMESTEP_S:
            out.write(
                f"WARNING: physics.timestep_s = {self.physics.timestep_s:g} s is coarser than the "
                f"{VALIDATED_TIMESTEP_S:g} s this calibrator was validated at: at 0.01 s a 20 s "
                "excite log with friction 0.45 fitted 0.39 and reported it identified "
                "(docs/decisions.md). Check the fit at the finer step.\n"
            )
        return out.getvalue()


class _Problem:
    """The fit's coordinates z (log space for positive parameters) over a shooting problem."""

    def __init__(self, shooting: ShootingProblem, names: Sequence[str], base: PhysicsParams):
        self.shooting, self.names, self.base = shooting, list(names), base

    def to_params(self, z: np.ndarray, latency_s: float | None = None) -> PhysicsParams:
        changes: dict[str, float] = {}
        for name, value in zip(self.names, z, strict=True):
            low, high, log_space = BOUNDS[name]
            value = math.exp(value) if log_space else value
            changes[name] = float(np.clip(snap_parameter(value), low, high))
        if latency_s is not None:
            changes[LATENCY] = latency_s
        return dataclasses.replace(self.base, **changes)

    def to_z(self, params: PhysicsParams) -> np.ndarray:
        return np.array([self._coordinate(n, getattr(params, n)) for n in self.names])

    @staticmethod
    def _coordinate(name: str, value: float) -> float:
        return math.log(value) if BOUNDS[name][2] else value

    def z_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low = np.array([self._coordinate(n, BOUNDS[n][0]) for n in self.names])
        high = np.array([self._coordinate(n, BOUNDS[n][1]) for n in self.names])
        return low, high

    def segment_costs_at(self, points: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """(segments, k) each segment's sum of squared residuals at each of the k points."""
        return _segment_costs(self.shooting, [self.to_params(z) for z in points])

    def costs_at(self, points: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """(k,) sums of squared residuals at the k points."""
        return self.segment_costs_at(points).sum(axis=0)


def _check_request(log: TrajectoryLog, params: Sequence[str], backend: str) -> None:
    unknown = [p for p in params if p not in BOUNDS]
    if unknown:
        raise ValueError(
            f"cannot calibrate {unknown[0]!r}: calibratable parameters are {', '.join(CALIBRATABLE)}"
        )
    if not params:
        raise ValueError("name at least one parameter to calibrate")
    if len(set(params)) != len(params):
        raise ValueError(f"a parameter is named twice in {', '.join(params)}")
    if backend not in CALIBRATION_BACKENDS:
        raise ValueError(
            f"backend must be one of {', '.join(CALIBRATION_BACKENDS)}, got {backend!r}"
        )
    twin = vehicle_dynamics().calibratable_in("twin")
    outside = [p for p in params if p not in twin]
    if backend == "kinematic" and outside:
        raise ValueError(
            f"{outside[0]!r} does not act in the kinematic twin: calibrate --backend kinematic "
            f"fits {', '.join(twin)}"
        )
    short = [name for name in log.vehicles if len(log.track(name).t) < MIN_ROWS_PER_VEHICLE]
    if short:
        raise ValueError(
            f"vehicle {short[0]!r} has {len(log.track(short[0]).t)} rows: a log needs at least "
            f"{MIN_ROWS_PER_VEHICLE} rows per vehicle to fit physics"
        )


def calibrate(
    log: TrajectoryLog,
    params: Sequence[str],
    backend: str = "mujoco",
    initial: PhysicsParams | None = None,
    max_iter: int = 12,
    vehicle: VehicleSpec | None = None,
    horizon_s: float | None = None,
    vehicles: Sequence[str] | None = None,
    nthread: int | None = None,
    bootstrap_seed: int = 0,
    objective: str = "aligned",
    reference: str = "noise",
    segment_budget_s: float | None = SEGMENT_BUDGET_S,
) -> CalibrationResult:
    """Fit ``params`` (names from :data:`CALIBRATABLE`) so that ``log``'s segments are reproduced.

    ``vehicle`` is the logged robot's geometry (default: the paper's); it is not fitted.
    ``vehicles`` restricts the fit to some of the log's vehicles (default: all, fitted jointly).
    ``horizon_s`` is the segment length; None (the default) grows it over
    :data:`GROWN_HORIZONS_S` as far as the log gives :data:`MIN_STAGE_SEGMENTS` segments, each
    stage starting from the previous one's fit (:func:`stage_horizons`). ``objective``:
    ``"aligned"`` (each segment's rigid alignment and start velocity fitted away) or
    ``"open_loop"`` (segments start at a logged pose and are compared as simulated: what
    ``siege-mj predict`` scores). ``reference``: a fit is poor when it does not come down to the
    log's noise (``"noise"``) or when its open-loop prediction over the longest horizon is worse
    than the nominal kinematic twin's (``"twin"``, for real logs). ``max_iter`` bounds each local
    search's designs; the bootstrap's resamples come from ``bootstrap_seed``. Each stage fits
    at most ``segment_budget_s`` of simulated segments (None: all), spread evenly over the log
    (:func:`spread_segments`); the quality is judged on all of them. Raises ValueError
    for a request or a log that cannot be fitted
    (:class:`~siege_mj.sim2real.shooting.UnidentifiableLogError` for a log that identifies
    nothing).
    """
    _check_request(log, params, backend)
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if reference not in REFERENCES:
        raise ValueError(f"reference must be one of {', '.join(REFERENCES)}, got {reference!r}")
    initial = initial or PhysicsParams()
    names = tuple(vehicles or log.vehicles)
    lead_in = 0.0 if objective == "open_loop" else DEFAULT_LEAD_IN_S
    horizons = stage_horizons(log, names, horizon_s, lead_in)
    noise = noise_floor(TrajectoryLog({n: log.track(n) for n in names}))
    # A log is not taken as more precise than the simulation's own contact jitter.
    position_std = max(noise.position_std_m, MIN_POSITION_NOISE_M)
    yaw_std = max(noise.yaw_std_rad, MIN_YAW_NOISE_RAD)
    # Each residual weighted by its precision: yaw in units of the log's own position noise.
    yaw_weight = snap_parameter(float(np.clip(position_std / yaw_std, 0.01, 10.0)))
    stages: list[_Stage] = []

    model = KinematicShootingProblem if backend == "kinematic" else ShootingProblem

    def problem_of(segments: list[Segment]) -> ShootingProblem:
        return model(
            segments,
            initial,
            vehicle,
            nthread,
            yaw_weight_m_per_rad=yaw_weight,
            open_loop=objective == "open_loop",
        )

    every: list[Segment] = []
    dt = initial.timestep_s
    for h in horizons:
        every = cut_segments(log, h, names, lead_in)
        shooting = problem_of(spread_segments(every, segment_budget_s))
        previous = stages[-1] if stages else None
        stage = _fit_stage(h, shooting, params, initial, max_iter, bootstrap_seed, previous)
        if previous is not None:
            stage = dataclasses.replace(stage, fits=_stage_agreement(stage.fits, previous.fits, dt))
        stages.append(dataclasses.replace(stage, available=len(every)))
    # The stage that identifies the most parameters; of those, the one that pins them best (the
    # smallest largest relative 1 sigma of its identified continuous parameters), then the
    # longest. A parameter only a long horizon pins is not lost to a short stage, nor one that a
    # long horizon's chaos hides.
    chosen = max(stages, key=_stage_rank)
    fitted = chosen.fitted
    # Parameters the log does not pin down keep their initial value in the written physics.
    kept = {f.name: getattr(initial, f.name) for f in chosen.fits if not f.identifiable}
    physics = dataclasses.replace(fitted, **kept)

    # The fit is judged over the longest stage's segments: the span a policy acts over.
    judge = stages[-1]
    shooting = judge.shooting if len(judge.shooting.segments) == len(every) else problem_of(every)
    segments = shooting.segments
    shooting.set_velocity_basis(initial)
    (before,) = shooting.segment_residuals([initial])
    # How well the model can explain the log over the longest horizon: at that stage's own
    # fitted values, identifiable or not (another stage's values, fitted to shorter segments,
    # would blame their small error, grown over the long segments, on the model).
    shooting.set_velocity_basis(judge.fitted)
    (after,) = shooting.segment_residuals([judge.fitted])
    position_before, heading_before = _rmse(before, yaw_weight)
    position_after, heading_after = _rmse(after, yaw_weight)
    # Each segment's alignment and start velocity take up to 6 degrees of freedom from its 2 n
    # position residuals (mostly): noise alone leaves that much less.
    free = max(1.0 - shooting.nuisance_dof / (2 * shooting.poses), 0.1)
    prediction = open_loop_check(log, names, initial, physics, vehicle, judge.horizon_s, nthread)
    return CalibrationResult(
        fits=chosen.fits,
        physics=physics,
        noise=noise,
        horizon_s=chosen.horizon_s,
        segments=len(chosen.shooting.segments),
        poses=chosen.shooting.poses,
        position_rmse_before_m=position_before,
        position_rmse_after_m=position_after,
        heading_rmse_before_rad=heading_before,
        heading_rmse_after_rad=heading_after,
        noise_rmse_m=math.sqrt(2.0) * position_std * math.sqrt(free),
        noise_heading_rmse_rad=yaw_std * math.sqrt(free),
        correlation=chosen.correlation,
        correlated=tuple(p for p in params if p != LATENCY),
        evaluations=sum(s.shooting.rollouts for s in stages)
        + (0 if shooting is judge.shooting else shooting.rollouts),
        vehicles=names,
        simulated_before=_aligned(before, segments, yaw_weight),
        simulated_after=_aligned(after, segments, yaw_weight),
        segment_times=[s.times_s for s in segments],
        segment_vehicles=[s.vehicle for s in segments],
        objective=objective,
        reference=reference,
        backend=backend,
        judged_horizon_s=judge.horizon_s,
        stages=tuple(s.line() for s in stages),
        prediction=prediction,
    )


def _stage_agreement(fits: list[Fit], previous: list[Fit], dt: float) -> list[Fit]:
    """``fits`` of a grown fit's stage with each 1σ at least the change of its value from the
    ``previous`` stage's (identified there or not; relative for parameters fitted in log space):
    a value the horizon moves by more than the data's 1σ is placed by the horizon, not pinned by
    the data. Identifiable again needs the 1σ within :data:`IDENTIFIABLE_REL_STD` (latency: one
    physics step ``dt``)."""
    before = {f.name: f.value for f in previous}
    out = []
    for fit in fits:
        if fit.name not in before or fit.std is None:
            out.append(fit)
            continue
        old = before[fit.name]
        if fit.name == LATENCY:
            change = abs(fit.value - old)
            limit, scale = dt, 1.0
        elif BOUNDS[fit.name][2]:
            change = abs(math.log(fit.value / old)) * fit.value
            limit, scale = IDENTIFIABLE_REL_STD, abs(fit.value)
        else:
            change = abs(fit.value - old)
            limit, scale = IDENTIFIABLE_REL_STD, max(abs(fit.value), 1e-12)
        fit = dataclasses.replace(fit, stage_std=change)
        if change <= fit.std:
            out.append(fit)
            continue
        identifiable = fit.identifiable and change / scale <= limit * (1 + 1e-9)
        note = fit.note
        if fit.identifiable and not identifiable:
            moved = f"{change * 1e3:.0f} ms" if fit.name == LATENCY else f"{change / scale:.1%}"
            note = (
                f"not identifiable: the value moved {moved} from the previous stage's "
                f"{old:.4g} (the horizon places it, not the data)"
            )
        borderline = fit.borderline or (
            fit.identifiable and BORDERLINE < change / scale / limit < 1 / BORDERLINE
        )
        if borderline and BORDERLINE_NOTE not in note:
            note += f" ({BORDERLINE_NOTE})"
        out.append(
            dataclasses.replace(
                fit, std=change, identifiable=identifiable, note=note, borderline=borderline
            )
        )
    return out


def _stage_rank(stage: _Stage) -> tuple[int, float, float]:
    """Larger is better: parameters identified, minus the largest relative 1 sigma of the
    identified continuous ones, the horizon."""
    identified = [f for f in stage.fits if f.identifiable]
    spread = max((f.relative_std for f in identified if f.name != LATENCY), default=0.0)
    return len(identified), -spread, stage.horizon_s


def spread_segments(segments: list[Segment], budget_s: float | None) -> list[Segment]:
    """``segments`` if their simulated time (lead-ins included) is at most ``budget_s``, else
    an evenly spaced subset of them (the first and the last, at least
    :data:`MIN_STAGE_SEGMENTS`) whose time is about ``budget_s``."""
    lengths = np.array([s.times_s[-1] - s.start_s for s in segments])
    if budget_s is None or float(lengths.sum()) <= budget_s:
        return segments
    k = max(MIN_STAGE_SEGMENTS, int(budget_s / float(lengths.mean())))
    keep = np.unique(np.round(np.linspace(0, len(segments) - 1, k)).astype(int))
    return [segments[i] for i in keep]


def stage_horizons(
    log: TrajectoryLog,
    vehicles: Sequence[str],
    horizon_s: float | None,
    lead_in_s: float = DEFAULT_LEAD_IN_S,
) -> list[float]:
    """The segment lengths of the fit's stages: ``horizon_s`` alone if given; else
    :data:`GROWN_HORIZONS_S` from the first, as long as the log gives each
    :data:`MIN_STAGE_SEGMENTS` segments (the first stage always, if it has any)."""
    first = GROWN_HORIZONS_S[0] if horizon_s is None else float(horizon_s)
    cut_segments(log, first, vehicles, lead_in_s)  # a log without segments is refused here
    if horizon_s is not None:
        return [first]
    out = [first]
    for h in GROWN_HORIZONS_S[1:]:
        try:
            count = len(cut_segments(log, h, vehicles, lead_in_s))
        except UnidentifiableLogError:
            break
        if count < MIN_STAGE_SEGMENTS:
            break
        out.append(h)
    return out


def open_loop_check(
    log: TrajectoryLog,
    vehicles: Sequence[str],
    initial: PhysicsParams,
    fitted: PhysicsParams,
    vehicle: VehicleSpec | None,
    horizon_s: float,
    nthread: int | None = None,
) -> dict[str, tuple[float, float]]:
    """Position (m) and heading (rad) RMSE after ``horizon_s`` of open-loop prediction from
    logged poses (anchors every half horizon; :mod:`~siege_mj.sim2real.predict`) of MuJoCo under
    ``initial`` and ``fitted``, and of the kinematic twin nominal (no delay, scales 1) and with
    the fitted delay and scales: the references a real log's fit is judged against."""
    from siege_mj.sim2real.predict import (
        predict_kinematic,
        predict_mujoco,
        prediction_segments,
    )

    robot = vehicle or VehicleSpec()
    robot_dynamics = vehicle_dynamics(robot)
    try:
        found = prediction_segments(log, (horizon_s,), horizon_s / 2, vehicles)
    except ValueError:
        return {}
    rows = np.flatnonzero(found.scored[:, 0])
    segments = [found.segments[i] for i in rows]
    if not segments:
        return {}
    # the nominal twin: every parameter that acts in the twin at its default
    defaults = PhysicsParams()
    twin = dataclasses.replace(
        initial,
        **{name: getattr(defaults, name) for name in robot_dynamics.calibratable_in("twin")},
    )
    runs = {
        "mujoco_fitted": predict_mujoco(segments, fitted, robot, nthread),
        "mujoco_initial": predict_mujoco(segments, initial, robot, nthread),
        "twin_nominal": predict_kinematic(segments, twin, robot),
        "twin_fitted": predict_kinematic(segments, fitted, robot),
    }
    logged = np.stack([s.poses[1] for s in segments])
    out = {}
    for model, predicted in runs.items():
        end = np.stack([p[1] for p in predicted])
        position = np.hypot(*(end[:, :2] - logged[:, :2]).T)
        heading = wrap_angle(end[:, 2] - logged[:, 2])
        out[model] = (
            float(np.sqrt(np.mean(position**2))),
            float(np.sqrt(np.mean(heading**2))),
        )
    return out


@dataclasses.dataclass(frozen=True)
class _Stage:
    """One horizon's fit."""

    horizon_s: float
    shooting: ShootingProblem
    fits: list[Fit]
    fitted: PhysicsParams  # every fitted value, identified or not
    correlation: np.ndarray
    radius: np.ndarray | None  # the last local design's half-widths (z), where the next starts
    available: int = 0  # the log's segments at this horizon (the fit may use fewer)

    def line(self) -> str:
        """One line of the report: the stage's horizon, segments and values."""
        values = ", ".join(
            f"{f.name} {f.value:.4g}" + ("" if f.identifiable else " (not identifiable)")
            for f in self.fits
        )
        used = len(self.shooting.segments)
        of = f" of {self.available}" if self.available > used else ""
        return f"{self.horizon_s:g} s, {used}{of} segments: {values}"


def _fit_stage(
    horizon_s: float,
    shooting: ShootingProblem,
    params: Sequence[str],
    initial: PhysicsParams,
    max_iter: int,
    bootstrap_seed: int,
    previous: _Stage | None,
) -> _Stage:
    """Fit ``params`` on ``shooting``'s segments: from a grid across the bounds, or (after a
    ``previous`` stage) from its values with a local box of twice its last one."""
    continuous = [p for p in params if p != LATENCY]
    problem = _Problem(shooting, continuous, initial)
    dt = initial.timestep_s
    latencies = np.arange(round(BOUNDS[LATENCY][1] / dt) + 1) * dt
    segments = shooting.segments
    surfaces: list[_Surface] = []

    def fit_continuous(base: PhysicsParams) -> np.ndarray:
        problem.base = base
        z_start = problem.to_z(base)
        if not continuous:
            return z_start
        low, high = problem.z_bounds()
        shooting.set_velocity_basis(None)  # the coarse grid spans regimes: estimates as they are
        points = GRID_POINTS.get(len(continuous), SCAN_POINTS)
        step = (high - low) / (points - 1)
        if previous is not None and previous.radius is not None:
            # Warm start: the previous horizon's fit, in a box twice its last (the cost's shape
            # changes with the horizon), at least MIN_BOX and at most a grid step.
            radius = np.clip(2 * previous.radius, np.minimum(MIN_BOX, step), step)
            found = [_refine(problem, z_start, radius, low, high, iterations)]
        else:
            found = [
                _refine(problem, z0, step, low, high, max_iter)
                for z0 in _grid_starts(problem, z_start, low, high)
            ]
        # The polynomials' values are models: compare the ends by their measured costs, with the
        # start velocities as estimated (the same residual for every end).
        shooting.set_velocity_basis(None)
        costs = problem.costs_at([surface.center for surface in found])
        surfaces.append(found[int(np.argmin(costs))])
        return surfaces[-1].center

    def latency_profile(base: PhysicsParams, full: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """The scanned latencies and their (segments, latencies) costs with the other
        parameters at ``base``'s: every :data:`LATENCY_COARSE_STEPS` th physics step across the
        bounds, then every step around the best of those; with ``full``, every step (the
        profile whose segment resamples decide identifiability)."""
        shooting.set_velocity_basis(base)

        def costs(values: np.ndarray) -> np.ndarray:
            return _segment_costs(
                shooting, [dataclasses.replace(base, **{LATENCY: float(x)}) for x in values]
            )

        if full:
            return latencies, costs(latencies)
        coarse = latencies[::LATENCY_COARSE_STEPS]
        coarse_costs = costs(coarse)
        k = int(np.argmin(coarse_costs.sum(axis=0))) * LATENCY_COARSE_STEPS
        near = np.arange(
            max(k - LATENCY_COARSE_STEPS + 1, 0), min(k + LATENCY_COARSE_STEPS, len(latencies))
        )
        fine = np.array([i for i in near if i % LATENCY_COARSE_STEPS], dtype=int)
        values = np.concatenate([coarse, latencies[fine]])
        table = np.concatenate([coarse_costs, costs(latencies[fine])], axis=1)
        order = np.argsort(values, kind="stable")
        return values[order], table[:, order]

    start = previous.fitted if previous is not None else initial
    fitted, latency_costs = start, None
    # A warm stage starts near its minimum: a few designs settle it (the first stage's searches
    # cross the bounds and get max_iter).
    iterations = max_iter if previous is None else min(max_iter, WARM_ITERATIONS)
    if LATENCY in params:
        # The other parameters fitted at the best latency of a scan from the start values; then
        # latency scanned again, every step, at that fit, and the others refined locally at its
        # best (the local search below). Issue 28's speed: the first stage used to rescan
        # coarsely and, where the latency moved, rerun the global grid and multi-start search
        # there (two rounds): 40 % of a 10-minute log's fit, where the local search after the
        # last scan refits the others at the rescanned latency anyway. Latency alone: the same
        # scans less one coarse rescan.
        scanned, table = latency_profile(fitted)
        best = float(scanned[int(np.argmin(table.sum(axis=0)))])
        fitted = problem.to_params(fit_continuous(dataclasses.replace(fitted, **{LATENCY: best})))
        # The last scan every step: a resample's best step may lie anywhere in the bounds (a
        # scan of coarse steps away from the best let a flat cost pass as identified: 0.1 s
        # fitted 0.08 s on a gentle log).
        scanned, latency_costs = latency_profile(fitted, full=True)
        latency_dof = max(shooting.rows - len(params) - shooting.nuisance_dof, 1)
        best = float(scanned[int(np.argmin(latency_costs.sum(axis=0)))])
        fitted = dataclasses.replace(fitted, **{LATENCY: best})
        problem.base = fitted
        z = problem.to_z(fitted)
    else:
        z = fit_continuous(start)
        fitted = problem.to_params(z)

    rng = np.random.default_rng(bootstrap_seed)
    counts = rng.multinomial(len(segments), np.full(len(segments), 1 / len(segments)),
                             size=BOOTSTRAP_RESAMPLES)  # fmt: skip
    radius = None
    if continuous:
        problem.base = fitted
        low, high = problem.z_bounds()
        last = _refine(problem, z, surfaces[-1].radius, low, high, iterations)
        # One wide design for the uncertainty, so that the resampled minima stay inside its box.
        wide = np.minimum(UNCERTAINTY_BOX_SIGMAS * last.sigma(), last.radius * 4)
        wide = np.maximum(wide, MIN_BOX)
        surface = _refine(problem, last.center, wide, low, high, 0)
        z, fitted = surface.center, problem.to_params(surface.center)
        fits, correlation = _uncertainty(problem, surface, fitted, initial, counts, last.center)
        fits = _check_lines(problem, surface, fits)
        radius = last.radius
    else:
        fits, correlation = [], np.zeros((0, 0))
    if LATENCY in params:
        assert latency_costs is not None
        fits.append(_latency_fit(scanned, latency_costs, fitted, initial, counts, dt, latency_dof))
    return _Stage(horizon_s, shooting, fits, fitted, correlation, radius)


def _rmse(per_segment: list[np.ndarray], yaw_weight: float) -> tuple[float, float]:
    """Position (m) and heading (rad) RMSE of aligned residuals."""
    rows = np.concatenate(per_segment).reshape(-1, 3)
    position = float(np.sqrt(np.mean(np.sum(rows[:, :2] ** 2, axis=1))))
    return position, float(np.sqrt(np.mean((rows[:, 2] / yaw_weight) ** 2)))


def _aligned(
    per_segment: list[np.ndarray], segments: Sequence[Segment], yaw_weight: float
) -> list[np.ndarray]:
    """The aligned simulated poses: residual plus logged pose."""
    out = []
    for residual, segment in zip(per_segment, segments, strict=True):
        rows = residual.reshape(-1, 3)
        xy = rows[:, :2] + segment.poses[:, :2]
        out.append(np.column_stack([xy, rows[:, 2] / yaw_weight + segment.poses[:, 2]]))
    return out


def _segment_costs(shooting: ShootingProblem, physics: Sequence[PhysicsParams]) -> np.ndarray:
    """(segments, k) each segment's sum of squared residuals under each parameter set."""
    return np.array(
        # A pairwise sum, not BLAS's dot: the same bits on every CPU (shooting._project_out).
        [[float(np.sum(r * r)) for r in runs] for runs in shooting.segment_residuals(physics)]
    ).T


def _grid_starts(
    problem: _Problem, z_initial: np.ndarray, low: np.ndarray, high: np.ndarray
) -> list[np.ndarray]:
    """Starting points for the local search: the best point of a coarse scan across the bounds and
    the scan's other local minima (at most :data:`MULTI_STARTS` in all).

    A full grid for up to two parameters, in one batch; coordinate-wise scans (twice) for more.
    """
    n = len(z_initial)
    if n <= 2:
        axes = [np.linspace(low[i], high[i], GRID_POINTS[n]) for i in range(n)]
        grid = [np.array(point) for point in itertools.product(*axes)]
        costs = problem.costs_at([z_initial, *grid])
        shape = tuple(len(a) for a in axes)
        table = costs[1:].reshape(shape)
        minima = [
            index
            for index in np.ndindex(shape)
            if all(
                table[index] <= table[tuple(np.clip(np.add(index, step), 0, np.array(shape) - 1))]
                for step in itertools.product((-1, 0, 1), repeat=n)
            )
        ]
        minima.sort(key=lambda index: table[index])
        starts = [grid[int(np.ravel_multi_index(index, shape))] for index in minima]
        if costs[0] <= table.min():
            starts.insert(0, z_initial)
        return starts[:MULTI_STARTS]
    current = z_initial.copy()
    for _ in range(2):
        for i in range(n):
            candidates = []
            for value in np.linspace(low[i], high[i], SCAN_POINTS):
                candidate = current.copy()
                candidate[i] = value
                candidates.append(candidate)
            # Each scan starts from the previous one's best, so only a scan is one batch.
            current = candidates[int(np.argmin(problem.costs_at(candidates)))]
    return [current]


@dataclasses.dataclass(frozen=True)
class _Surface:
    """A polynomial fitted to the costs of a local design of points (:func:`_polynomial_minimum`)."""

    center: np.ndarray  # (n,) its minimum, in the fit's coordinates z
    radius: np.ndarray  # (n,) half-widths of the design box
    units: np.ndarray  # (P, n) design points, (z - previous centre) / radius
    segment_costs: np.ndarray  # (S, P) each segment's cost at each design point
    previous: np.ndarray  # (n,) the centre the design was laid around
    hessian: np.ndarray  # (n, n) of the total cost, in units
    dof: int

    def sigma(self) -> np.ndarray:
        """(n,) the curvature's 1σ in z: where the cost rises by the residual variance."""
        variance = float(self.segment_costs.sum(axis=0).min()) / self.dof
        diagonal = np.diag(self.hessian)
        with np.errstate(divide="ignore", invalid="ignore"):
            sigma = np.sqrt(2 * variance / diagonal)
        return np.where(np.isfinite(sigma) & (diagonal > 0), sigma, 1.0) * self.radius

    def minimum(self, costs: np.ndarray) -> np.ndarray:
        """z of the minimum of a polynomial fitted to ``costs`` (P,) at the design points."""
        u, _ = _polynomial_minimum(self.units, costs)
        return self.previous + u * self.radius


def _design(n: int) -> np.ndarray:
    """Design points in the unit box: 9 on a line, a 5 x 5 grid, or the 3^n corners and mids."""
    levels = {1: 9, 2: 5}.get(n, 3)
    return np.array(list(itertools.product(np.linspace(-1.0, 1.0, levels), repeat=n)))


def _monomials(n: int, degree: int) -> list[tuple[int, ...]]:
    """Exponent tuples of every monomial of ``n`` variables up to ``degree``."""
    return [e for e in itertools.product(range(degree + 1), repeat=n) if sum(e) <= degree]


def _features(units: np.ndarray, exponents: list[tuple[int, ...]]) -> np.ndarray:
    return np.stack([np.prod(units ** np.array(e), axis=1) for e in exponents], axis=1)


@functools.cache
def _dense_grid(n: int) -> np.ndarray:
    """Where a fitted polynomial is searched for its minimum: a fine grid of the unit box."""
    levels = {1: 401, 2: 81}.get(n, 11)
    return np.array(list(itertools.product(np.linspace(-1.0, 1.0, levels), repeat=n)))


def _fit_polynomial(
    units: np.ndarray, costs: np.ndarray
) -> tuple[list[tuple[int, ...]], np.ndarray]:
    """Least-squares polynomial of ``costs`` at ``units``: (exponents, coefficients)."""
    exponents = _monomials(units.shape[1], {1: 4, 2: 3}.get(units.shape[1], 2))
    coef, *_ = np.linalg.lstsq(_features(units, exponents), costs, rcond=None)
    return exponents, coef


def _profile_interval(
    surface: _Surface,
    polynomial: tuple[list[tuple[int, ...]], np.ndarray],
    i: int,
    rise: float,
) -> tuple[float, float]:
    """The range of parameter i (in z) over which the profile of ``polynomial`` (the surface's
    total cost, :func:`_fit_polynomial`; the minimum over the other parameters) stays within
    ``rise`` of its minimum, clipped to the box."""
    exponents, coef = polynomial
    grid = _dense_grid(surface.units.shape[1])
    values = _features(grid, exponents) @ coef
    levels, where = np.unique(grid[:, i], return_inverse=True)
    profile = np.full(len(levels), np.inf)
    np.minimum.at(profile, where, values)
    best = int(np.argmin(profile))
    inside = profile <= profile[best] + rise
    lo = hi = best
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    while hi < len(levels) - 1 and inside[hi + 1]:
        hi += 1
    to_z = surface.previous[i] + levels * surface.radius[i]
    return float(to_z[lo]), float(to_z[hi])


def _polynomial_minimum(units: np.ndarray, costs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fit a polynomial to ``costs`` at ``units`` (P, n) and return its minimizer over the unit
    box and its Hessian there.

    Quartic in one parameter, cubic in two, quadratic beyond: the cost is asymmetric about its
    minimum (friction's effect fades above the slip threshold), which biases a quadratic's
    minimum by several percent over a box wide enough to average the contact jitter.
    """
    n = units.shape[1]
    exponents, coef = _fit_polynomial(units, costs)
    grid = _dense_grid(n)
    u = grid[int(np.argmin(_features(grid, exponents) @ coef))]
    h = 1e-3
    offsets = [np.zeros(n)] + [h * np.eye(n)[i] for i in range(n)]
    hessian = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            corners = [
                u + a * offsets[i + 1] + b * offsets[j + 1] for a in (1, -1) for b in (1, -1)
            ]
            f = _features(np.array(corners), exponents) @ coef
            hessian[i, j] = (f[0] - f[1] - f[2] + f[3]) / (4 * h * h)
    return u, hessian


def _refine(
    problem: _Problem,
    z0: np.ndarray,
    radius: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    iterations: int,
) -> _Surface:
    """Local response-surface search from ``z0``: lay a design around the centre, evaluate it as
    one batch, move to the fitted polynomial's minimum, shrink the box towards 6 sigma of the
    curvature; return the last design's surface.

    Contacts make the residual jagged at small scales (docs/decisions.md), so the polynomial
    averages over a box of points where finite differences would follow the jitter.
    """
    n = len(z0)
    unit = _design(n)
    center, radius = z0.copy(), radius.copy()
    # Each design is a pure function of its centre and box, and so is the next one: a search that
    # comes back to a (centre, box) it has laid before goes round that cycle until its last turn
    # (a start held at a bound, a period of 1; one swinging between two ends of a flat cost, 2).
    visited: list[bytes] = []
    surfaces: list[_Surface] = []
    for turn in range(iterations + 1):
        state = center.tobytes() + radius.tobytes()
        if state in visited:
            first = visited.index(state)
            surface = surfaces[first + (iterations - first) % (turn - first)]
            if surface is not surfaces[-1]:  # leave the basis as that last design would have
                problem.shooting.set_velocity_basis(problem.to_params(surface.previous))
            return surface
        visited.append(state)
        # Start velocities free near the centre (the residual's slip-sensitive directions).
        problem.shooting.set_velocity_basis(problem.to_params(center))
        dof = max(problem.shooting.rows - n - problem.shooting.nuisance_dof, 1)
        points = np.clip(center + unit * radius, low, high)
        units = (points - center) / radius
        costs = problem.segment_costs_at(points)
        total = costs.sum(axis=0)
        u, hessian = _polynomial_minimum(units, total)
        best = np.clip(center + u * radius, low, high)
        surface = _Surface(best, radius, units, costs, center, hessian, dof)
        surfaces.append(surface)
        if turn == iterations:
            break
        settled = np.max(np.abs(u)) < 0.5
        center = surface.center
        if settled:
            new_radius = np.clip(REFINE_BOX_SIGMAS * surface.sigma(), radius / 4, radius)
            new_radius = np.maximum(new_radius, np.minimum(MIN_BOX, radius))
            if np.allclose(new_radius, radius) and np.max(np.abs(u)) < 0.25:
                break
            radius = new_radius
    return surface


def _uncertainty(
    problem: _Problem,
    surface: _Surface,
    fitted: PhysicsParams,
    initial: PhysicsParams,
    counts: np.ndarray,
    settled: np.ndarray,
) -> tuple[list[Fit], np.ndarray]:
    """The continuous parameters' fits with formal, bootstrap and design 1σ, and their
    correlations.

    Formal: the surface's curvature, 2 σ² H⁻¹ with σ² the residual variance. Bootstrap: the
    minimum of the surface refitted to each resample of segments (its box holds about 3 sigma).
    Design: how far the surface's minimum lies from ``settled``, the minimum of the local search's
    last (narrower) design: the same data placed elsewhere by other points of a jagged cost, or by
    a polynomial that does not follow it over the wider box.
    """
    n = len(problem.names)
    z = surface.center
    total = surface.segment_costs.sum(axis=0)
    variance = float(total.min()) / surface.dof
    polynomial = _fit_polynomial(surface.units, total)
    exponents, coef = polynomial
    jitter = float(np.std(total - _features(surface.units, exponents) @ coef))
    scale = np.diag(surface.radius)
    with np.errstate(all="ignore"):
        try:
            formal = scale @ (2 * variance * np.linalg.inv(surface.hessian)) @ scale
        except np.linalg.LinAlgError:
            formal = np.full((n, n), np.inf)
        if not np.all(np.linalg.eigvalsh(surface.hessian) > 0):
            formal = np.full((n, n), np.inf)
    minima = np.array([surface.minimum(c) for c in counts @ surface.segment_costs])
    boot = np.cov(minima, rowvar=False).reshape(n, n)
    formal_z = np.sqrt(np.clip(np.diag(formal), 0.0, None))
    boot_z = np.sqrt(np.clip(np.diag(boot), 0.0, None))
    d = np.sqrt(np.clip(np.diag(boot), 1e-300, None))
    correlation = boot / np.outer(d, d)
    low, high = problem.z_bounds()
    # A box edge the resampled minima pile up at: the data do not bound the parameter there.
    edges = np.isclose(np.abs((minima - surface.previous) / surface.radius), 1.0).mean(axis=0)
    fits = []
    for i, name in enumerate(problem.names):
        value = float(getattr(fitted, name))
        log_space = BOUNDS[name][2]

        def to_value(std_z: float, log_space: bool = log_space, value: float = value) -> float:
            return float(value * std_z) if log_space else float(std_z)

        formal_std, boot_std = to_value(formal_z[i]), to_value(boot_z[i])
        # The bootstrap resamples segments at the same design points, so it cannot see how much
        # the points themselves place the minimum: a wide box's quartic put one log's friction
        # 5 % above the narrow box's, with a bootstrap of 2.5 % (issue 25).
        design_std = to_value(abs(float(z[i] - settled[i])))
        at_bound = min(z[i] - low[i], high[i] - z[i]) < 1e-6
        unbounded = edges[i] > EDGE_SHARE or not np.isfinite(formal_std)
        # The 2-sigma profile interval: the cost within 4 residual variances of its minimum, plus
        # the jitter of the costs about the polynomial (where the jitter is as large as the
        # signal, a minimum is anywhere the smooth cost is that low). Asymmetric where the cost
        # flattens on one side, as friction's does above slip.
        rise = 4 * variance + jitter
        lo, hi = (
            math.exp(x) if log_space else x for x in _profile_interval(surface, polynomial, i, rise)
        )
        spread = max(value - lo, hi - value) / max(abs(value), 1e-12)
        # Half the profile's wider side: the 1 sigma the jitter-widened profile itself implies.
        # Where the jitter, not the noise, limits the fit (a noise-free log), the curvature and
        # the bootstrap over the same design points see neither it nor the polynomial's own
        # misfit: the noise-free nominal joint fit's torque limit came out 0.5 % off with a
        # 1 sigma of 0.08 % (issue 28). It decides nothing the profile check does not already.
        profile_std = spread * abs(value) / 2
        std = max(formal_std, boot_std, design_std, profile_std)
        relative = std / max(abs(value), 1e-12)
        identifiable = bool(np.isfinite(std) and not at_bound and not unbounded)
        identifiable &= relative <= IDENTIFIABLE_REL_STD
        identifiable &= spread <= PROFILE_REL_SPREAD
        # Each statistic over its threshold: identifiable needs all <= 1, so the verdict is
        # borderline when the largest is within BORDERLINE of 1 on either side.
        ratios = [relative / IDENTIFIABLE_REL_STD, spread / PROFILE_REL_SPREAD]
        ratios.append(edges[i] / EDGE_SHARE)
        clear_failure = at_bound or not np.isfinite(std) or not np.isfinite(formal_std)
        largest = max(ratios)
        borderline = not clear_failure and BORDERLINE < largest < 1 / BORDERLINE
        interval = f"2 sigma profile [{lo:.4g}, {hi:.4g}]"
        if identifiable:
            note = f"1 sigma = {relative:.1%}, {interval}"
        elif at_bound:
            note = f"not identifiable: the fit stops at the search bound {value:.4g}"
        elif unbounded:
            note = (
                "not identifiable: the log does not excite it (the residual has no minimum in it)"
            )
        elif spread > PROFILE_REL_SPREAD and profile_std >= max(formal_std, boot_std, design_std):
            note = (
                f"not identifiable: the log does not pin it ({interval}, "
                f"{spread:.0%} > {PROFILE_REL_SPREAD:.0%} on one side)"
            )
        elif relative > IDENTIFIABLE_REL_STD and design_std >= max(formal_std, boot_std):
            note = (
                f"not identifiable: the fit depends on the design (the wide design's minimum "
                f"{relative:.1%} from the narrow one's > {IDENTIFIABLE_REL_STD:.1%})"
            )
        elif relative > IDENTIFIABLE_REL_STD:
            note = (
                f"not identifiable: the log does not pin it (1 sigma = {relative:.0%} > "
                f"{IDENTIFIABLE_REL_STD:.1%})"
            )
        else:
            note = (
                f"not identifiable: the log does not pin it ({interval}, "
                f"{spread:.0%} > {PROFILE_REL_SPREAD:.0%} on one side)"
            )
        if borderline:
            note += f" ({BORDERLINE_NOTE})"
        fits.append(
            Fit(
                name,
                float(getattr(initial, name)),
                value,
                std if np.isfinite(std) else None,
                identifiable,
                note,
                formal_std if np.isfinite(formal_std) else None,
                boot_std if np.isfinite(boot_std) else None,
                (lo, hi),
                bool(borderline),
                design_std,
                profile_std,
            )
        )
    return fits, correlation


def _line_disagreement(surface: _Surface, i: int) -> tuple[float, float] | None:
    """Where the measured costs along parameter i through the design's centre (the other
    parameters at the centre) fall clearly below the measured cost nearest the surface's minimum:
    (z of the lowest measured point, the cost gap); None where they agree.

    "Clearly": by more than 4 residual variances plus the line's own jitter about a quadratic
    (as the profile interval's rise). A polynomial fitted over a box where another parameter's
    cost rises a hundredfold follows that parameter and places this one anywhere (issue 28: a
    noise-free log's friction at 0.89, truth 1.0, the torque limit's cost 100x steeper).
    """
    others = np.delete(surface.units, i, axis=1)
    line = np.all(np.abs(others) < 1e-9, axis=1)
    if line.sum() < 3:
        return None
    total = surface.segment_costs.sum(axis=0)
    u, cost = surface.units[line, i], total[line]
    order = np.argsort(u, kind="stable")
    u, cost = u[order], cost[order]
    variance = float(total.min()) / surface.dof
    jitter = 0.0
    if len(u) > 3:
        design = np.stack([np.ones_like(u), u, u * u], axis=1)
        coef = np.linalg.solve(design.T @ design, design.T @ cost)
        misfit = cost - design @ coef
        jitter = math.sqrt(float(np.sum(misfit * misfit)) / (len(u) - 3))
    centre = (surface.center[i] - surface.previous[i]) / surface.radius[i]
    nearest = int(np.argmin(np.abs(u - centre)))
    best = int(np.argmin(cost))
    gap = float(cost[nearest] - cost[best])
    if best == nearest or gap <= 4 * variance + jitter:
        return None
    return float(surface.previous[i] + u[best] * surface.radius[i]), gap


def _check_lines(problem: _Problem, surface: _Surface, fits: list[Fit]) -> list[Fit]:
    """``fits`` with every parameter whose measured costs disagree with the surface's minimum
    (:func:`_line_disagreement`) marked not identifiable: the number would be the polynomial's,
    not the data's."""
    out = []
    for i, fit in enumerate(fits):
        found = _line_disagreement(surface, i)
        if found is None:
            out.append(fit)
            continue
        z_best, _ = found
        best = math.exp(z_best) if BOUNDS[fit.name][2] else z_best
        note = (
            f"not identifiable: the measured cost along it is lowest at {best:.4g}, clearly "
            f"below its cost at the fitted {fit.value:.4g}: the fitted surface does not follow "
            "it (another parameter's far steeper cost dominates the design)"
        )
        out.append(dataclasses.replace(fit, identifiable=False, note=note, borderline=False))
    return out


def _latency_fit(
    latencies: np.ndarray,
    costs: np.ndarray,
    fitted: PhysicsParams,
    initial: PhysicsParams,
    counts: np.ndarray,
    dt: float,
    dof: int,
) -> Fit:
    """The scanned latency, with the spread of each segment resample's best step (``dt``) and
    the 2-sigma profile of the scan (:func:`_latency_profile`; ``dof``: the residual's degrees
    of freedom)."""
    boot = latencies[np.argmin(counts @ costs, axis=1)]
    boot_std = float(np.std(boot))
    total = costs.sum(axis=0)
    best = int(np.argmin(total))
    flat = float(np.ptp(total)) <= 1e-12 * max(float(total[best]), 1e-300)
    lo, hi = _latency_profile(latencies, total, dof)
    profile_std = max(fitted.actuation_latency_s - lo, hi - fitted.actuation_latency_s) / 2
    std = max(dt / 2, boot_std, profile_std)
    # In whole steps (the scan's latencies are multiples of dt, their differences not exactly).
    profile_steps = round(2 * profile_std / dt)
    identifiable = boot_std <= dt and profile_steps <= LATENCY_PROFILE_STEPS and not flat
    borderline = not flat and BORDERLINE < boot_std / dt < 1 / BORDERLINE
    if identifiable:
        note = (
            f"scanned over whole {dt * 1e3:g} ms physics steps, 2 sigma profile "
            f"[{lo:.3f}, {hi:.3f}] s"
        )
    elif flat:
        note = "not identifiable: the log does not excite it (the residual does not change)"
    elif profile_std >= boot_std:
        note = (
            f"not identifiable: the log does not pin it (2 sigma profile [{lo:.3f}, {hi:.3f}] s, "
            f"wider than {LATENCY_PROFILE_STEPS} physics steps on one side)"
        )
    else:
        note = (
            f"not identifiable: segment resamples put it anywhere in "
            f"{boot.min():.3f}-{boot.max():.3f} s (1 sigma {boot_std * 1e3:.0f} ms)"
        )
    if borderline:
        note += f" ({BORDERLINE_NOTE})"
    return Fit(
        LATENCY,
        initial.actuation_latency_s,
        fitted.actuation_latency_s,
        std,
        bool(identifiable),
        note,
        dt / 2,
        boot_std,
        (lo, hi),
        bool(borderline),
        profile_std=profile_std,
    )


def _latency_profile(latencies: np.ndarray, total: np.ndarray, dof: int) -> tuple[float, float]:
    """The 2-sigma profile interval of a latency scan (s): the scanned latencies next to the
    best whose total cost stays within 4 residual variances (the best cost over ``dof``) of it,
    as the continuous parameters' profile (without their jitter term: the scan is every step)."""
    best = int(np.argmin(total))
    inside = total <= total[best] * (1 + 4 / max(dof, 1))
    lo = hi = best
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    while hi < len(total) - 1 and inside[hi + 1]:
        hi += 1
    return float(latencies[lo]), float(latencies[hi])


def plot_fit(log: TrajectoryLog, result: CalibrationResult, path: str | Path) -> Path:
    """Logged paths with the aligned simulated segments after the fit, and each segment's position
    error before and after, against the log's noise floor."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_path, ax_error) = plt.subplots(1, 2, figsize=(11, 4.5))
    for name in result.vehicles:
        track = log.track(name)
        ax_path.plot(track.pose[:, 0], track.pose[:, 1], "k.", ms=2, label=f"{name} logged")
    for k, sim in enumerate(result.simulated_after):
        ax_path.plot(sim[:, 0], sim[:, 1], "-", lw=1.2, color="C1", label="fit" if k == 0 else None)
    for label, runs, style in (
        ("before", result.simulated_before, "--"),
        ("after", result.simulated_after, "-"),
    ):
        starts, errors = [], []
        for times, sim, vehicle in zip(
            result.segment_times, runs, result.segment_vehicles, strict=True
        ):
            logged = log.track(vehicle)
            rows = np.isin(logged.t, times)
            error = np.hypot(*(sim[:, :2] - logged.pose[rows, :2]).T)
            starts.append(times[0])
            errors.append(np.sqrt(np.mean(error**2)) * 1e3)
        ax_error.plot(starts, errors, style + "o", ms=3, label=label)
    ax_error.axhline(result.noise_rmse_m * 1e3, color="grey", lw=1, label="noise floor")
    ax_path.set(xlabel="x / m", ylabel="y / m", title="logged and fitted segments", aspect="equal")
    ax_error.set(xlabel="segment start / s", ylabel="position RMSE / mm", title="segment errors")
    ax_path.legend(fontsize=7)
    ax_error.legend(fontsize=7)
    fig.tight_layout()
    path = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def write_fit(
    out: Path,
    log: TrajectoryLog,
    result: CalibrationResult,
    vehicle: VehicleSpec | None,
    plot: Path | None = None,
    log_name: str = "",
    accepted: bool = False,
) -> Path:
    """Write the fitted physics to ``out`` (a [physics] table, ``vehicle`` as [vehicle], the fit's
    quality as [calibration]) and the plot of :func:`plot_fit` to ``plot`` (default:
    OUT_fit.png beside ``out``); returns the plot's path."""
    from siege_mj.config import physics_to_toml

    prepare_output(out)
    # The vehicle travels along: --params of the other commands then simulates the same robot.
    out.write_text(physics_to_toml(result.physics, vehicle, result.quality(log_name, accepted)))
    return plot_fit(log, result, plot or out.with_name(out.stem + "_fit.png"))
