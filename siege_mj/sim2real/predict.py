"""How well each model predicts a logged robot: open-loop error after each horizon (issue 28).

From anchors every ``stride_s`` along each vehicle's log, every model starts at the logged pose
(no alignment, no fitted start) and is driven by the logged commands; its pose after each horizon
is compared with the logged pose then. Four models:

- ``kinematic_nominal``: eq. (1), the robot's envelope, no delay.
- ``kinematic_fitted``: eq. (1) with the fitted file's actuation latency and speed and turn-rate
  scales (``speed_scale``, ``yaw_rate_scale``: the achieved over the commanded).
- ``mujoco_nominal`` / ``mujoco_fitted``: the contact physics under the nominal or the fitted
  ``[physics]``, every segment one world of a batch (:class:`~siege_mj.sim2real.shooting.
  ShootingProblem`, lead-in 0), started with the forward speed and yaw rate a local fit of the
  logged poses gives at the anchor (the twin has no velocity state: its speed is the command's).

**Matching.** A horizon h is scored at the first logged pose at or after ``anchor + h`` within
:data:`MATCH_TOLERANCE_S`; the models are run to that pose's time. A segment whose log ends or has
a dropout there is left out of that horizon (``segments`` counts the ones scored).

**Commands** hold from their row until the next one (0 before a vehicle's first); both kinds of
model round command and pose times to the physics step (``timestep_s``), so they see the same
command sequence.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from siege_mj.config import ParamsFile, PhysicsParams, VehicleSpec
from siege_mj.geometry import wrap_angle
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.sim2real.logio import TrajectoryLog
from siege_mj.sim2real.shooting import Segment, ShootingProblem, estimate_velocity

DEFAULT_HORIZONS_S = (1.0, 2.0, 5.0, 10.0)
DEFAULT_STRIDE_S = 1.0
MATCH_TOLERANCE_S = 0.1  # a logged pose this close after anchor + h stands for the horizon
MODELS = ("kinematic_nominal", "kinematic_fitted", "mujoco_nominal", "mujoco_fitted")


@dataclasses.dataclass(frozen=True)
class HorizonError:
    """One model's error after one horizon, over the segments that reach it."""

    position_rmse_m: float
    heading_rmse_rad: float
    segments: int
    position_median_m: float


@dataclasses.dataclass(frozen=True, eq=False)
class PredictionSegments:
    """Anchors and the logged poses they are scored against.

    ``segments[i]`` compares the anchor pose and one pose per horizon; ``scored[i, j]`` says
    whether horizon j has a logged pose (else that column of ``segments[i].poses`` repeats the
    anchor and is not scored).
    """

    segments: list[Segment]
    scored: np.ndarray  # (n, H) bool


@dataclasses.dataclass(frozen=True)
class PredictionResult:
    """Every model's error after every horizon (``errors[model][horizon_key]``)."""

    horizons_s: tuple[float, ...]
    stride_s: float
    vehicles: tuple[str, ...]
    errors: dict[str, dict[str, HorizonError]]
    # The same, of each vehicle's segments alone: per_vehicle[vehicle][model][horizon_key].
    per_vehicle: dict[str, dict[str, dict[str, HorizonError]]] = dataclasses.field(
        default_factory=dict
    )

    def to_json(self) -> dict:
        """``result["models"][model][horizon_key(h)]["position_rmse_m"]`` and the like;
        ``result["per_vehicle"][vehicle][model][...]`` for each vehicle's segments alone."""

        def models(errors: dict[str, dict[str, HorizonError]]) -> dict:
            return {
                model: {key: _finite_or_none(err) for key, err in by_horizon.items()}
                for model, by_horizon in errors.items()
            }

        return {
            "horizons_s": list(self.horizons_s),
            "stride_s": self.stride_s,
            "vehicles": list(self.vehicles),
            "models": models(self.errors),
            "per_vehicle": {name: models(e) for name, e in self.per_vehicle.items()},
        }

    def table(self) -> str:
        """Markdown: position RMSE (mm) and heading RMSE (deg) of each model at each horizon."""
        keys = [horizon_key(h) for h in self.horizons_s]
        head = "| model | " + " | ".join(f"{k} s" for k in keys) + " |\n"
        rule = "|---|" + "---:|" * len(keys) + "\n"
        rows = []
        for model, by_horizon in self.errors.items():
            cells = [
                f"{1000 * by_horizon[k].position_rmse_m:.1f} mm, "
                f"{math.degrees(by_horizon[k].heading_rmse_rad):.1f} deg"
                if by_horizon[k].segments
                else "-"
                for k in keys
            ]
            rows.append(f"| {model} | " + " | ".join(cells) + " |\n")
        counts = "| segments | " + " | ".join(
            str(next(iter(self.errors.values()))[k].segments) for k in keys
        )
        return head + rule + "".join(rows) + counts + " |\n"


def _finite_or_none(err: HorizonError) -> dict:
    """The fields of ``err``, None for a horizon no segment reached (JSON has no NaN)."""
    return {k: None if v != v else v for k, v in dataclasses.asdict(err).items()}


def horizon_key(horizon_s: float) -> str:
    """The JSON key of a horizon: ``"1"``, ``"2.5"`` (``str`` of the number as typed)."""
    return f"{horizon_s:g}"


def prediction_segments(
    log: TrajectoryLog,
    horizons_s: Sequence[float] = DEFAULT_HORIZONS_S,
    stride_s: float = DEFAULT_STRIDE_S,
    vehicles: Sequence[str] | None = None,
) -> PredictionSegments:
    """Anchors every ``stride_s`` (at logged poses) along each vehicle, with their scored poses."""
    if len(horizons_s) == 0 or any(not (math.isfinite(h) and 0 < h <= 60) for h in horizons_s):
        raise ValueError(f"horizons must be numbers in (0, 60] s, got {list(horizons_s)}")
    if not (math.isfinite(stride_s) and 0.01 <= stride_s <= 600):
        raise ValueError(f"stride must be in [0.01, 600] s, got {stride_s}")
    horizons = np.asarray(sorted(horizons_s), dtype=float)
    segments: list[Segment] = []
    scored: list[np.ndarray] = []
    for name in vehicles or log.vehicles:
        track = log.track(name)
        if not track.has_cmd.any():
            raise ValueError(f"vehicle {name!r} has no command rows: nothing to predict from")
        t, poses = track.t[track.has_pose], track.pose[track.has_pose]
        if len(t) < 2:
            continue
        command_times, commands = track.t[track.has_cmd], track.cmd[track.has_cmd]
        anchor_time = t[0]
        while anchor_time <= t[-1] - horizons[0]:
            a = int(np.searchsorted(t, anchor_time - 1e-9))
            wanted = t[a] + horizons
            at = np.minimum(np.searchsorted(t, wanted - 1e-9), len(t) - 1)
            ok = (t[at] >= wanted - 1e-9) & (t[at] - wanted <= MATCH_TOLERANCE_S)
            if ok.any():
                idx = np.where(ok, at, a)
                # An unscored horizon repeats the previous compared time (with the anchor's pose,
                # not scored), so that the compared times never decrease.
                times = np.concatenate([[t[a]], t[idx]])
                for j in range(1, len(times)):
                    if not ok[j - 1]:
                        times[j] = times[j - 1]
                segments.append(
                    Segment(
                        name,
                        times,
                        np.concatenate([poses[a][None], poses[idx]]),
                        float(t[a]),
                        poses[a].copy(),
                        estimate_velocity(t, poses, a),
                        command_times,
                        commands,
                    )
                )
                scored.append(ok)
            anchor_time = t[a] + stride_s
    if not segments:
        raise ValueError(
            f"no anchor of the log reaches a horizon of {horizons[0]:g} s with a logged pose: "
            "the log is too short or has no poses there"
        )
    return PredictionSegments(segments, np.array(scored))


def _held_commands(segment: Segment, steps: np.ndarray, dt: float, latency_s: float) -> np.ndarray:
    """(len(steps), 2) the command acting at each physics step (latency applied, 0 before the
    first), as :class:`ShootingProblem` computes it."""
    arrived = np.round(segment.command_times_s / dt).astype(np.int64) + round(latency_s / dt)
    index = np.searchsorted(arrived, steps, side="right") - 1
    return np.where(index[:, None] >= 0, segment.commands[np.maximum(index, 0)], 0.0)


def predict_kinematic(
    segments: Sequence[Segment], physics: PhysicsParams, vehicle: VehicleSpec
) -> list[np.ndarray]:
    """Per segment, eq. (1)'s poses (n, 3) at its compared times: all segments at once, one
    exact arc per physics step under the command acting then (latency ``physics``'s)."""
    return kinematic_runs(segments, [physics], vehicle)[0]


def kinematic_runs(
    segments: Sequence[Segment], physics: Sequence[PhysicsParams], vehicle: VehicleSpec
) -> list[list[np.ndarray]]:
    """:func:`predict_kinematic` of every parameter set of ``physics`` (one timestep), every
    (set, segment) pair one row of one batch: ``runs[p][s]``. The arc is elementwise, so a pair's
    poses are those it gets alone, bit for bit."""
    dt = physics[0].timestep_s
    if any(p.timestep_s != dt for p in physics):
        raise ValueError("every parameter set of one kinematic batch shares one timestep")
    dynamics = vehicle_dynamics(vehicle)
    start = np.array([round(s.start_s / dt) for s in segments])
    pose_steps = [
        np.round(s.times_s / dt).astype(np.int64) - k for s, k in zip(segments, start, strict=True)
    ]
    nstep = int(max(p[-1] for p in pose_steps))
    steps = [k + np.arange(max(nstep, 1)) for k in start]
    commands = np.stack(
        [
            _held_commands(s, k, dt, params.actuation_latency_s)
            for params in physics
            for s, k in zip(segments, steps, strict=True)
        ]
    )
    dynamics.saturate(commands, out=commands)
    # achieved, not commanded
    scales = np.repeat([[p.speed_scale, p.yaw_rate_scale] for p in physics], len(segments), 0)
    commands *= scales[:, None, :]
    poses = np.tile(np.stack([s.start_pose for s in segments]).astype(float), (len(physics), 1))
    history = np.empty((nstep + 1, len(poses), 3))
    history[0] = poses
    for k in range(nstep):
        dynamics.kinematic_step(poses, commands[:, k], dt, out=poses)
        history[k + 1] = poses
    n = len(segments)
    return [
        [history[steps_i, p * n + i] for i, steps_i in enumerate(pose_steps)]
        for p in range(len(physics))
    ]


def predict_mujoco(
    segments: Sequence[Segment],
    physics: PhysicsParams,
    vehicle: VehicleSpec,
    nthread: int | None = None,
) -> list[np.ndarray]:
    """Per segment, MuJoCo's poses (n, 3) at its compared times, every segment one world."""
    return ShootingProblem(segments, physics, vehicle, nthread).simulate(physics)


def _errors(
    predicted: list[np.ndarray],
    found: PredictionSegments,
    horizons: Sequence[float],
    vehicle: str | None = None,
) -> dict[str, HorizonError]:
    """Each horizon's errors over the scored segments (of ``vehicle`` alone, if given)."""
    out = {}
    mine = np.array([vehicle is None or s.vehicle == vehicle for s in found.segments])
    for j, h in enumerate(sorted(horizons)):
        rows = np.flatnonzero(found.scored[:, j] & mine)
        if not rows.size:
            out[horizon_key(h)] = HorizonError(math.nan, math.nan, 0, math.nan)
            continue
        pred = np.stack([predicted[i][j + 1] for i in rows])
        logged = np.stack([found.segments[i].poses[j + 1] for i in rows])
        position = np.hypot(*(pred[:, :2] - logged[:, :2]).T)
        heading = wrap_angle(pred[:, 2] - logged[:, 2])
        out[horizon_key(h)] = HorizonError(
            float(np.sqrt(np.mean(position**2))),
            float(np.sqrt(np.mean(heading**2))),
            int(rows.size),
            float(np.median(position)),
        )
    return {horizon_key(h): out[horizon_key(h)] for h in horizons}


def prediction_benchmark(
    log: TrajectoryLog,
    nominal: ParamsFile,
    fitted: ParamsFile,
    horizons_s: Sequence[float] = DEFAULT_HORIZONS_S,
    stride_s: float = DEFAULT_STRIDE_S,
    vehicles: Sequence[str] | None = None,
    nthread: int | None = None,
    models: Sequence[str] = MODELS,
    twin: ParamsFile | None = None,
) -> PredictionResult:
    """Every model of ``models`` (:data:`MODELS`) on the anchors of ``log``.

    ``nominal`` and ``fitted`` give the physics of the ``*_nominal`` and ``*_fitted`` models
    (``twin``, when given, that of ``kinematic_fitted``: a fit of the twin itself, ``calibrate
    --backend kinematic``); the robot's geometry and envelope are ``fitted``'s vehicle (the
    paper's UGV if None).
    """
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise ValueError(f"unknown model {unknown[0]!r}: expected some of {', '.join(MODELS)}")
    vehicle = fitted.vehicle or nominal.vehicle or VehicleSpec()
    found = prediction_segments(log, horizons_s, stride_s, vehicles)
    names = tuple(dict.fromkeys(s.vehicle for s in found.segments))
    errors: dict[str, dict[str, HorizonError]] = {}
    per_vehicle: dict[str, dict[str, dict[str, HorizonError]]] = {}
    for model in models:
        kind, which = model.split("_")
        physics = (nominal if which == "nominal" else fitted).physics
        if model == "kinematic_fitted" and twin is not None:
            physics = twin.physics
        if kind == "kinematic":
            predicted = predict_kinematic(found.segments, physics, vehicle)
        else:
            predicted = predict_mujoco(found.segments, physics, vehicle, nthread)
        errors[model] = _errors(predicted, found, horizons_s)
        for name in names:
            per_vehicle.setdefault(name, {})[model] = _errors(predicted, found, horizons_s, name)
    return PredictionResult(tuple(horizons_s), stride_s, names, errors, per_vehicle)
