"""Multiple shooting: a log cut into short segments, each simulated from its own logged start.

An open-loop replay of a long log is chaotic in the physics parameters: over 16 s a small change
of friction grows into a large heading difference, and the residual jumps between neighbouring
values (docs/decisions.md, "Calibration by multiple shooting"). Here every segment starts at a
logged pose, with its forward speed and yaw rate estimated from the log, and is compared over a
short horizon only; then the residual follows the parameters smoothly at the scale of percents,
with a jitter below it (contact events moving by a physics step) that the calibrator's local
polynomial fits average out.

- **Segments.** Per vehicle, a segment starts at a logged pose (its anchor) and holds the logged
  poses of the next ``horizon_s`` seconds; the next segment starts at the first pose after that.
  A segment needs :data:`MIN_SEGMENT_POSES` poses; shorter ones (before a gap, at the end) are
  dropped. Each segment is simulated alone, one vehicle in the scene: vehicles of one log do not
  collide with each other here.
- **Start state.** A segment is simulated from a lead-in (:data:`DEFAULT_LEAD_IN_S`) before its
  anchor: from the logged pose there, settled onto the contacts, with the forward speed and yaw
  rate of a local quadratic fit of the log's poses, the wheels rolling without slip. By the anchor
  the vehicle moves as the model under test makes it move (the estimate's errors have faded), and
  no velocity estimated from poses after the anchor anticipates a command change.
- **Commands.** The command in effect at each physics step, from the log's command rows (held
  until the next one, 0 before the first), delayed by the actuation latency in whole steps.
- **Alignment.** The logged poses are noisy, the start pose too; a rigid shift and rotation of
  the compared simulated poses (the same as moving the start pose: the floor is flat) is fitted in
  closed form before the residual is taken, so pose noise does not masquerade as a parameter
  error. Each segment spends 3 degrees of freedom on it; near a fit, up to 3 more on its start
  velocity (:meth:`ShootingProblem.set_velocity_basis`).
- **Residual.** Per compared pose: x and y error in m and the wrapped yaw error times a weight in
  m/rad. The calibrator sets the weight to the log's position noise over its yaw noise, so that
  every residual counts by its own precision (weighted least squares);
  :data:`DEFAULT_YAW_WEIGHT_M_PER_RAD` otherwise.
- **The same bits on every CPU.** The alignment, the start-velocity directions and their
  projection use elementwise numpy and pairwise sums, not BLAS, whose kernel (chosen per CPU)
  rounds differently; the estimated start velocities are rounded to 1e-9 (issue 25).

The log's noise floor is estimated from the log alone (:func:`noise_floor`): the scatter of its
poses about local quadratic fits, robust to the kinks where commands change.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.cores import default_threads
from siege_mj.geometry import wrap_angle
from siege_mj.sim.batched import BatchedMujocoBackend
from siege_mj.sim.dynamics import command_scale, vehicle_dynamics
from siege_mj.sim.errors import PhysicsDivergenceError
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack

DEFAULT_HORIZON_S = 1.0
HORIZON_BOUNDS_S = (0.05, 30.0)
DEFAULT_LEAD_IN_S = 0.5
MIN_SEGMENT_POSES = 4  # the alignment takes 3 degrees of freedom
DEFAULT_YAW_WEIGHT_M_PER_RAD = 0.5  # 5 mm / 0.01 rad, a motion-capture log's noise ratio
ALIGNMENT_DOF = 3
# Finite differences of the start velocity: forward m/s, yaw rate rad/s, sideways m/s.
VELOCITY_STEP = (0.02, 0.1, 0.02)
_SHOOTING_VEHICLE = ("pursuer0",)
VELOCITY_DECIMALS = 9  # start velocities are rounded to this many decimals (estimate_velocity)
BASIS_TOLERANCE = 1e-6  # start-velocity directions weaker than this (relative) are not fitted
# Local fits for the noise floor and the start velocities: 5 consecutive poses within 1 s.
_FIT_POSES = 5
_FIT_SPAN_S = 1.0
# PhysicsParams fields shared by all worlds of one batch (model options).
_OPTION_FIELDS = ("timestep_s", "integrator", "cone", "impratio", "noslip_iterations")


class UnidentifiableLogError(ValueError):
    """A log that cannot identify any physics parameter (no segments, no motion, no commands)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Segment:
    """One shooting segment: the logged poses it is compared with, and its start state."""

    vehicle: str
    times_s: np.ndarray  # (n,) the compared logged pose times, the anchor first
    poses: np.ndarray  # (n, 3) those logged poses
    start_s: float  # the simulation starts here, a lead-in before the anchor
    start_pose: np.ndarray  # (3,) the logged pose there
    start_velocity: np.ndarray  # (2,) forward speed m/s, yaw rate rad/s, estimated from the log
    command_times_s: np.ndarray  # (c,) the vehicle's command rows' times
    commands: np.ndarray  # (c, 2) those commands [v, ω]


@dataclasses.dataclass(frozen=True)
class NoiseFloor:
    """Pose noise estimated from a log: per-axis position and yaw standard deviations."""

    position_std_m: float
    yaw_std_rad: float
    samples: int

    @property
    def position_rmse_m(self) -> float:
        """RMS length of a 2-D position error made of noise alone (sqrt(2) per-axis sigma)."""
        return math.sqrt(2.0) * self.position_std_m


def _pose_rows(track: VehicleTrack) -> np.ndarray:
    return np.isfinite(track.pose[:, 0])


def _command_rows(track: VehicleTrack) -> np.ndarray:
    return np.isfinite(track.cmd[:, 0])


def _local_fits(t: np.ndarray, values: np.ndarray, centre: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic least-squares fits of ``values`` (k, d) over the :data:`_FIT_POSES` poses
    around index ``centre`` (shifted inwards at the ends); returns (value, slope) at t[centre]."""
    first = min(max(centre - _FIT_POSES // 2, 0), max(len(t) - _FIT_POSES, 0))
    window = slice(first, first + _FIT_POSES)
    dt = t[window] - t[centre]
    if len(dt) < 3:
        return values[centre], np.zeros(values.shape[1])
    design = np.stack([np.ones_like(dt), dt, dt**2], axis=1)
    coef, *_ = np.linalg.lstsq(design, values[window], rcond=None)
    return coef[0], coef[1]


def estimate_velocity(times_s: np.ndarray, poses: np.ndarray, index: int) -> np.ndarray:
    """Forward speed (m/s) and yaw rate (rad/s) at pose ``index`` of logged poses (k, 3)."""
    values = np.column_stack([poses[:, 0], poses[:, 1], np.unwrap(poses[:, 2])])
    _, slope = _local_fits(times_s, values, index)
    yaw = poses[index, 2]
    velocity = np.array([slope[0] * math.cos(yaw) + slope[1] * math.sin(yaw), slope[2]])
    # Rounded to 1e-9 (m/s, rad/s), the sign of zero dropped: the least-squares slope's last bits
    # depend on the CPU's BLAS kernel, and the simulation it starts amplifies them.
    return np.round(velocity, VELOCITY_DECIMALS) + 0.0


def noise_floor(log: TrajectoryLog) -> NoiseFloor:
    """The pose noise of ``log``, from the log alone.

    Every run of :data:`_FIT_POSES` consecutive poses within 0.6 s gets a quadratic fit; the
    residual of its middle pose, scaled by 1/sqrt(1 - leverage), has the noise's variance where
    the motion is smooth. The median absolute residual (x1.4826, pooled over x and y; yaw apart)
    ignores the minority of windows spoiled by a command change.
    """
    position, yaw = [], []
    half = _FIT_POSES // 2
    for name in log.vehicles:
        track = log.track(name)
        rows = _pose_rows(track)
        t, poses = track.t[rows], track.pose[rows]
        values = np.column_stack([poses[:, 0], poses[:, 1], np.unwrap(poses[:, 2])])
        for centre in range(half, len(t) - half):
            window = slice(centre - half, centre + half + 1)
            dt = t[window] - t[centre]
            if dt[-1] - dt[0] > _FIT_SPAN_S:
                continue  # across a gap
            design = np.stack([np.ones_like(dt), dt, dt**2], axis=1)
            hat = design @ np.linalg.pinv(design)
            residual = values[window][half] - hat[half] @ values[window]
            scale = 1.0 / math.sqrt(max(1.0 - hat[half, half], 1e-9))
            position.extend(residual[:2] * scale)
            yaw.append(residual[2] * scale)
    if not position:
        raise UnidentifiableLogError(
            f"no {_FIT_POSES} consecutive poses within {_FIT_SPAN_S:g} s in the log: its noise "
            "cannot be estimated (log poses at 10 Hz or faster)"
        )

    def robust_std(values: list[float]) -> float:
        v = np.asarray(values)
        return float(1.4826 * np.median(np.abs(v - np.median(v))))

    return NoiseFloor(robust_std(position), robust_std(yaw), len(yaw))


def cut_segments(
    log: TrajectoryLog,
    horizon_s: float = DEFAULT_HORIZON_S,
    vehicles: Sequence[str] | None = None,
    lead_in_s: float = DEFAULT_LEAD_IN_S,
) -> list[Segment]:
    """The shooting segments of ``log`` (of ``vehicles``, default all), in vehicle then time order.

    Each compares the poses of ``horizon_s`` seconds from its anchor; its simulation starts at
    the last logged pose at least ``lead_in_s`` before the anchor (at the anchor for the first).

    Raises :class:`UnidentifiableLogError` when no segment has :data:`MIN_SEGMENT_POSES` poses or
    a vehicle has no command row.
    """
    low, high = HORIZON_BOUNDS_S
    if not (math.isfinite(horizon_s) and low <= horizon_s <= high):
        raise ValueError(
            f"horizon must be a number of seconds in [{low:g}, {high:g}], got {horizon_s}"
        )
    if not (math.isfinite(lead_in_s) and 0.0 <= lead_in_s <= 10.0):
        raise ValueError(f"lead-in must be a number of seconds in [0, 10], got {lead_in_s}")
    segments: list[Segment] = []
    for name in vehicles or log.vehicles:
        track = log.track(name)
        commanded = _command_rows(track)
        if not commanded.any():
            raise UnidentifiableLogError(
                f"vehicle {name!r} has no command rows: nothing drove it, so its poses say "
                "nothing about the physics"
            )
        command_times, commands = track.t[commanded], track.cmd[commanded]
        rows = _pose_rows(track)
        t, poses = track.t[rows], track.pose[rows]
        first = 0
        while first < len(t):
            last = int(np.searchsorted(t, t[first] + horizon_s + 1e-9, side="right"))
            if last - first >= MIN_SEGMENT_POSES:
                start = max(int(np.searchsorted(t, t[first] - lead_in_s, side="right")) - 1, 0)
                if t[first] - t[start] > lead_in_s + _FIT_SPAN_S:
                    start = first  # after a gap: no pose to lead in from
                segments.append(
                    Segment(
                        name,
                        t[first:last].copy(),
                        poses[first:last].copy(),
                        float(t[start]),
                        poses[start].copy(),
                        estimate_velocity(t, poses, start),
                        command_times,
                        commands,
                    )
                )
                first = last - 1  # the last pose anchors the next segment
            else:
                first = last if last > first + 1 else first + 1
    if not segments:
        raise UnidentifiableLogError(
            f"no segment of {MIN_SEGMENT_POSES} poses within {horizon_s:g} s in the log: log poses "
            "more often or pass a longer --horizon-s"
        )
    moved = max(float(np.max(np.hypot(*(s.poses[:, :2] - s.poses[0, :2]).T))) for s in segments)
    turned = max(float(np.ptp(np.unwrap(s.poses[:, 2]))) for s in segments)
    if moved < 0.01 and turned < 0.05:
        if any(np.any(s.commands) for s in segments):
            raise UnidentifiableLogError(
                "the logged poses never move although the commands drive: is this the command "
                "file rather than the poses logged while driving it?"
            )
        raise UnidentifiableLogError(
            "the log never moves and never commands motion: nothing in it depends on the physics"
        )
    return segments


def align(
    simulated: np.ndarray, logged: np.ndarray, w: float = DEFAULT_YAW_WEIGHT_M_PER_RAD
) -> np.ndarray:
    """Residuals (n, 3) [dx, dy, w * dyaw] of simulated poses (n, 3) against logged ones, after the
    rigid motion of the simulated segment (about its first pose) that best fits the logged one.

    The rotation comes from the linearized problem (small angles: it corrects pose noise), then
    is applied exactly and the shift refitted for it. Elementwise numpy and pairwise sums only, no
    BLAS: the result is the same bits on every CPU (see :func:`_project_out`).
    """
    q0 = simulated[0, :2]
    d = simulated[:, :2] - q0
    misfit = simulated[:, :2] - logged[:, :2]
    yaw_misfit = w * wrap_angle(simulated[:, 2] - logged[:, 2])
    # The linearized least squares in closed form: with the shift eliminated (centred columns),
    # phi minimizes sum (mx - phi dy)^2 + (my + phi dx)^2 + (w phi + myaw)^2.
    dc = d - np.mean(d, axis=0)
    mc = misfit - np.mean(misfit, axis=0)
    numerator = np.sum(dc[:, 1] * mc[:, 0]) - np.sum(dc[:, 0] * mc[:, 1]) - w * np.sum(yaw_misfit)
    denominator = np.sum(dc * dc) + len(simulated) * w * w
    phi = float(numerator / denominator)
    c, s = math.cos(phi), math.sin(phi)
    rotated = np.column_stack(
        [q0[0] + (d[:, 0] * c - d[:, 1] * s), q0[1] + (d[:, 0] * s + d[:, 1] * c)]
    )
    shift = np.mean(logged[:, :2] - rotated, axis=0)
    # The shift's weight on the yaw rows is nil, so refitting it alone keeps the optimum's shape.
    return np.column_stack(
        [rotated + shift - logged[:, :2], w * wrap_angle(simulated[:, 2] + phi - logged[:, 2])]
    )


def _orthonormal_basis(columns: np.ndarray) -> np.ndarray:
    """(m, r) orthonormal basis of the columns (m, k) that the residual responds to: modified
    Gram-Schmidt, the largest remaining column first, stopping below
    :data:`BASIS_TOLERANCE` of the first column's norm."""
    remaining = [columns[:, j].copy() for j in range(columns.shape[1])]
    basis: list[np.ndarray] = []
    first = 0.0
    while remaining:
        norms = [math.sqrt(float(np.sum(v * v))) for v in remaining]
        j = int(np.argmax(norms))
        first = first or norms[j]
        if norms[j] <= BASIS_TOLERANCE * max(first, 1e-300):
            break
        q = remaining.pop(j) / norms[j]
        basis.append(q)
        remaining = [v - q * float(np.sum(q * v)) for v in remaining]
    return np.stack(basis, axis=1) if basis else np.zeros((columns.shape[0], 0))


def _project_out(residual: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """``residual`` less its part along the orthonormal ``basis`` columns.

    Elementwise products and numpy's pairwise sums, not BLAS: OpenBLAS picks its kernel by CPU
    (SkylakeX, Haswell, generic), whose dot products round differently, and the calibration's
    search amplified those last bits into a different fit (results/calibration/spread.txt).
    """
    for k in range(basis.shape[1]):
        q = basis[:, k]
        residual = residual - q * float(np.sum(q * residual))
    return residual


class ShootingProblem:
    """Aligned residuals of every segment of a log under many physics parameter sets at once.

    Each (parameter set, segment) pair is one world of a :class:`BatchedMujocoBackend` (one
    vehicle); the batches are kept between calls, one per number of worlds.
    """

    def __init__(
        self,
        segments: Sequence[Segment],
        base: PhysicsParams | None = None,
        vehicle: VehicleSpec | None = None,
        nthread: int | None = None,
        max_worlds: int = 512,
        yaw_weight_m_per_rad: float = DEFAULT_YAW_WEIGHT_M_PER_RAD,
        open_loop: bool = False,
    ) -> None:
        if not (math.isfinite(yaw_weight_m_per_rad) and yaw_weight_m_per_rad > 0):
            raise ValueError(f"yaw weight must be > 0 m/rad, got {yaw_weight_m_per_rad}")
        self.yaw_weight_m_per_rad = yaw_weight_m_per_rad
        # Open loop: the residual is the simulated pose minus the logged one, neither aligned nor
        # freed in its start velocity (what ``siege-mj predict`` scores); segments then start at
        # their anchor (cut with lead-in 0).
        self.open_loop = open_loop
        self.segments = list(segments)
        self.base = base or PhysicsParams()
        self.vehicle = vehicle or VehicleSpec()
        self.nthread = default_threads() if nthread is None else nthread
        self.max_worlds = max(max_worlds, 1)
        self.rollouts = 0  # (parameter set, segment) simulations run
        self._velocity_basis: list[np.ndarray] | None = None
        self._dynamics = vehicle_dynamics(self.vehicle)
        self._backends: dict[int, BatchedMujocoBackend] = {}
        dt = self.base.timestep_s
        # Times rounded to physics steps, counted from t = 0.
        self._start_steps = [round(s.start_s / dt) for s in self.segments]
        self._pose_steps = [np.round(s.times_s / dt).astype(np.int64) for s in self.segments]
        self._command_steps = [
            np.round(s.command_times_s / dt).astype(np.int64) for s in self.segments
        ]
        self._nstep = np.array(
            [p[-1] - s for p, s in zip(self._pose_steps, self._start_steps, strict=True)]
        )

    @property
    def rows(self) -> int:
        """Length of the residual vector: x, y and weighted yaw of every compared pose."""
        return 3 * self.poses

    @property
    def nuisance_dof(self) -> int:
        """Degrees of freedom each residual evaluation fits per segment: the alignment's 3 and
        the start velocity's directions (:meth:`set_velocity_basis`)."""
        velocity = (
            0 if self._velocity_basis is None else sum(q.shape[1] for q in self._velocity_basis)
        )
        return (0 if self.open_loop else ALIGNMENT_DOF * len(self.segments)) + velocity

    @property
    def poses(self) -> int:
        """Number of compared poses."""
        return int(sum(len(s.times_s) for s in self.segments))

    def residuals(self, physics: Sequence[PhysicsParams]) -> np.ndarray:
        """(rows, k) stacked aligned residuals, one column per parameter set."""
        return np.stack([np.concatenate(columns) for columns in self.segment_residuals(physics)], 1)

    def segment_residuals(self, physics: Sequence[PhysicsParams]) -> list[list[np.ndarray]]:
        """Per parameter set, per segment: the (3n,) aligned residual, less its part along the
        start-velocity directions of :meth:`set_velocity_basis` (when set)."""
        out = []
        for runs in self._run(physics):
            residuals = [
                self._residual(sim, segment.poses).ravel()
                for sim, segment in zip(runs, self.segments, strict=True)
            ]
            if self._velocity_basis is not None:
                residuals = [
                    _project_out(r, q) for r, q in zip(residuals, self._velocity_basis, strict=True)
                ]
            out.append(residuals)
        return out

    def _residual(self, simulated: np.ndarray, logged: np.ndarray) -> np.ndarray:
        """(n, 3) [dx, dy, w * dyaw]: aligned (:func:`align`), or as simulated (open loop)."""
        w = self.yaw_weight_m_per_rad
        if self.open_loop:
            return np.column_stack(
                [simulated[:, :2] - logged[:, :2], w * wrap_angle(simulated[:, 2] - logged[:, 2])]
            )
        return align(simulated, logged, w)

    def simulate(self, params: PhysicsParams) -> list[np.ndarray]:
        """Per segment, the simulated poses (n, 3) at its compared times, unaligned: what the
        model predicts from the segment's logged start (``siege-mj predict``)."""
        return self._run([params])[0]

    def set_velocity_basis(self, params: PhysicsParams | None) -> None:
        """Treat each segment's start velocity as unknown near ``params`` (None: as estimated).

        Where the wheels slip, an error in the start velocity estimated from the poses persists
        through the segment. The residual's directions of change with the start forward speed, yaw
        rate and sideways speed (finite differences at ``params``) are then projected out of every
        later residual: up to 3 more degrees of freedom per segment, fitted in closed form like the
        alignment.
        """
        if params is None or self.open_loop:  # open loop: the start as estimated, like predict
            self._velocity_basis = None
            return
        self._velocity_basis = None
        steps = np.diag(VELOCITY_STEP)  # one row per start-velocity component
        runs = [self._run([params], offset)[0] for offset in [np.zeros(3), *steps]]
        basis = []
        for s, segment in enumerate(self.segments):
            r = [align(run[s], segment.poses, self.yaw_weight_m_per_rad).ravel() for run in runs]
            jacobian = np.stack(
                [(x - r[0]) / h for x, h in zip(r[1:], VELOCITY_STEP, strict=True)], axis=1
            )
            # Only directions the residual responds to: a gripping vehicle forgets its start speed.
            basis.append(_orthonormal_basis(jacobian))
        self._velocity_basis = basis

    def _run(
        self, physics: Sequence[PhysicsParams], velocity_offset: np.ndarray | None = None
    ) -> list[list[np.ndarray]]:
        for params in physics:
            changed = [f for f in _OPTION_FIELDS if getattr(params, f) != getattr(self.base, f)]
            if changed:
                raise ValueError(
                    f"physics.{changed[0]} differs from the base physics': option fields are "
                    "shared by every world of a batch"
                )
        pairs = [(p, s) for p in range(len(physics)) for s in range(len(self.segments))]
        out: list[list[np.ndarray]] = [[] for _ in physics]
        offset = np.zeros(3) if velocity_offset is None else velocity_offset
        for first in range(0, len(pairs), self.max_worlds):
            chunk = pairs[first : first + self.max_worlds]
            for (p, _), poses in zip(chunk, self._run_chunk(physics, chunk, offset), strict=True):
                out[p].append(poses)
        self.rollouts += len(pairs)
        return out

    def _backend(self, n_worlds: int) -> BatchedMujocoBackend:
        if n_worlds not in self._backends:
            self._backends[n_worlds] = BatchedMujocoBackend(
                _SHOOTING_VEHICLE, n_worlds, self.base, self.vehicle, self.nthread
            )
        return self._backends[n_worlds]

    def _targets(
        self, s: int, latency_steps: int, nstep: int, scale: np.ndarray | None = None
    ) -> np.ndarray:
        """(nstep, 2) wheel targets of segment s's substeps, latency and command scale applied."""
        segment = self.segments[s]
        steps = self._start_steps[s] + np.arange(nstep)
        arrived = self._command_steps[s] + latency_steps
        index = np.searchsorted(arrived, steps, side="right") - 1
        commands = np.where(index[:, None] >= 0, segment.commands[np.maximum(index, 0)], 0.0)
        return self._dynamics.wheel_targets(commands, scale)

    def _run_chunk(
        self, physics: Sequence[PhysicsParams], chunk: list[tuple[int, int]], offset: np.ndarray
    ) -> list[np.ndarray]:
        k = len(chunk)
        sim = self._backend(k)
        dt = self.base.timestep_s
        nstep = int(max(self._nstep[s] for _, s in chunk))
        targets = np.zeros((k, max(nstep, 1), 1, 2))
        for world, (p, s) in enumerate(chunk):
            params = physics[p]
            sim.set_world_physics(world, [params], 0.0)  # the latency is in the targets
            targets[world, :, 0] = self._targets(
                s,
                round(params.actuation_latency_s / dt),
                max(nstep, 1),
                command_scale([params]),
            )
        worlds = np.arange(k)
        starts = np.stack([self.segments[s].start_pose for _, s in chunk])[:, None]
        sim.reset(worlds, starts)
        # Forward speed and yaw rate as estimated, no sideways slip, plus the offset.
        estimated = np.stack([self.segments[s].start_velocity for _, s in chunk])
        velocities = np.column_stack([estimated, np.zeros(k)]) + offset
        sim.set_planar_velocities(worlds, velocities[:, None])
        start_poses = sim.poses()[:, 0]
        driven = sim.drive(worlds, targets)[:, :, 0]  # (k, nstep, 3), after each substep
        reasons = sim.divergence_reasons()
        if reasons:
            world, reason = next(iter(reasons.items()))
            p, s = chunk[world]
            raise PhysicsDivergenceError(
                f"segment {s} ({self.segments[s].vehicle}, t = {self.segments[s].times_s[0]:.2f} "
                f"s) diverged under parameter set {p}: {reason}"
            )
        runs = []
        for world, (_, s) in enumerate(chunk):
            # Pose j is the state after substep steps[j] - start; at the start, the start pose.
            after = self._pose_steps[s] - self._start_steps[s] - 1
            poses = driven[world, np.maximum(after, 0)]
            poses[after < 0] = start_poses[world]
            runs.append(poses)
        return runs
