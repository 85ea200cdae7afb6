"""Fit physics parameters to a logged trajectory (``siege-mj calibrate``).

Replaying the log's commands (:func:`siege_mj.sim2real.replay.replay_log`) with candidate parameters must
reproduce the logged poses. The fit is a box-constrained Gauss-Newton least-squares problem solved
with MuJoCo's own ``mujoco.minimize.least_squares``, over finite-differenced rollouts. (We use it
rather than ``mujoco.sysid``: sysid's residuals are built around sensor time series of one MjModel,
while ours include the backend's command latency and settle logic, which only our replay applies;
sysid also needs the optional ``mujoco[sysid]`` dependencies.)

- Positive parameters are fitted in log space (a relative step is what matters for a friction).
- ``actuation_latency_s`` moves the command arrival by whole physics steps, which makes the residual
  piecewise constant in it: it is fitted by a scan over whole timesteps around the others' fit.
- The residual is not convex in friction (above the slip threshold it is flat), so a coarse log
  grid across the bounds is scanned first and Gauss-Newton refines its best few points.
- Uncertainty: the formal 1σ from the covariance σ²(JᵀJ)⁻¹, with J a central difference over
  ±10 % and σ² from the final residual. Residuals along a trajectory are correlated, so treat it
  as a lower bound.
- Batched: every residual call of the fit, the grid scan, the latency scan and the uncertainty's
  differences replay all their parameter sets at once as worlds of one ``mujoco.batch`` batch
  (:class:`siege_mj.sim2real.replay.BatchedReplay`), each world bit-identical to its own replay.
- A parameter is **not identifiable** when its 1σ exceeds ``IDENTIFIABLE_REL_STD`` of its value (or
  the log does not move the residual at all when it changes); its fitted number is not written out,
  the initial value is kept, and the report says why.
"""

from __future__ import annotations

import dataclasses
import io
import itertools
import math
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.files import prepare_output, save_figure
from siege_mj.geometry import wrap_angle
from siege_mj.sim2real.logio import TrajectoryLog
from siege_mj.sim2real.replay import BatchedReplay, replay_log

# name -> (lower bound, upper bound, fitted in log space)
BOUNDS: dict[str, tuple[float, float, bool]] = {
    "wheel_friction": (0.02, 3.0, True),
    "wheel_rolling_friction": (1e-5, 1e-2, True),
    "actuator_kv": (0.005, 2.0, True),
    "wheel_torque_limit_nm": (0.005, 1.0, True),
    "vehicle_mass_kg": (0.1, 5.0, True),
    "actuation_latency_s": (0.0, 0.25, False),
}
CALIBRATABLE = tuple(BOUNDS)
YAW_WEIGHT_M_PER_RAD = 0.1  # 1 rad of heading error weighs as much as 10 cm of position error
IDENTIFIABLE_REL_STD = 0.1  # a parameter is reported only if the log pins it to 10 %
MIN_ROWS_PER_VEHICLE = 10
# Contacts make the residual jagged at small scales, so derivatives use wide steps (in the fit's
# log coordinates: 1 % for the Gauss-Newton steps, a central difference over ±10 % for the
# uncertainty).
FINITE_DIFFERENCE_STEP = 1e-2
UNCERTAINTY_STEP = math.log(1.1)
GRID_POINTS = 9  # coarse log-spaced scan per parameter before Gauss-Newton (the fit is not convex)
MULTI_STARTS = 3  # Gauss-Newton runs from the best grid points


@dataclasses.dataclass(frozen=True)
class Fit:
    """One parameter's result."""

    name: str
    initial: float
    value: float
    std: float | None
    identifiable: bool
    note: str = ""


@dataclasses.dataclass(frozen=True)
class CalibrationResult:
    """Fitted parameters, the physics to write out, and the gap before and after."""

    fits: list[Fit]
    physics: PhysicsParams
    position_rmse_before_m: float
    position_rmse_after_m: float
    heading_rmse_before_rad: float
    heading_rmse_after_rad: float
    evaluations: int
    before: TrajectoryLog
    after: TrajectoryLog

    def summary(self) -> str:
        """A human-readable table."""
        out = io.StringIO()
        out.write(f"{'parameter':24s} {'initial':>10s} {'fitted':>10s} {'1 sigma':>10s}  note\n")
        for fit in self.fits:
            std = f"{fit.std:.3g}" if fit.std is not None else "-"
            value = f"{fit.value:.4g}" if fit.identifiable else "(kept)"
            out.write(f"{fit.name:24s} {fit.initial:10.4g} {value:>10s} {std:>10s}  {fit.note}\n")
        ratio = self.position_rmse_before_m / max(self.position_rmse_after_m, 1e-12)
        out.write(
            f"position RMSE {self.position_rmse_before_m * 1e3:.1f} mm -> {self.position_rmse_after_m * 1e3:.1f} mm "
            f"({ratio:.1f}x), heading RMSE {math.degrees(self.heading_rmse_before_rad):.2f} deg -> "
            f"{math.degrees(self.heading_rmse_after_rad):.2f} deg, {self.evaluations} rollouts\n"
        )
        return out.getvalue()


def _rows(log: TrajectoryLog) -> tuple[np.ndarray, list[str]]:
    poses = np.concatenate([log.track(name).pose[1:] for name in log.vehicles])
    return poses, list(log.vehicles)


def pose_errors(
    reference: TrajectoryLog, simulated: TrajectoryLog
) -> tuple[np.ndarray, np.ndarray]:
    """Position error (m) and wrapped heading error (rad) at every row after each vehicle's first."""
    ref, _ = _rows(reference)
    sim, _ = _rows(simulated)
    return np.linalg.norm(sim[:, :2] - ref[:, :2], axis=1), wrap_angle(sim[:, 2] - ref[:, 2])


def _costs(residuals: np.ndarray) -> np.ndarray:
    """(k,) sums of squares of the columns of (rows, k) ``residuals``.

    Column by column, contiguous: numpy sums one vector pairwise but the rows of a 2-D array in
    sequence, and these costs must rank the points exactly as one evaluation at a time did.
    """
    return np.array([np.sum(np.ascontiguousarray(column) ** 2) for column in residuals.T])


def _rmse(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


class _Problem:
    """Maps the fit's coordinates z to PhysicsParams and evaluates residuals by replay.

    With ``batched``, each call's parameter sets replay at once as worlds of one batch (built with
    ``initial`` and kept for the whole fit); otherwise one :func:`replay_log` each.
    """

    def __init__(
        self,
        log: TrajectoryLog,
        names: Sequence[str],
        initial: PhysicsParams,
        backend: str,
        vehicle: VehicleSpec | None,
        batched: bool = True,
        nthread: int | None = None,
    ) -> None:
        self.log, self.names, self.initial, self.backend = log, list(names), initial, backend
        self.vehicle = vehicle
        self.evaluations = 0
        self.reference, _ = _rows(log)
        self._batch = BatchedReplay(log, initial, vehicle, nthread) if batched else None

    def to_params(self, z: np.ndarray, latency_s: float | None = None) -> PhysicsParams:
        changes: dict[str, float] = {}
        for name, value in zip(self.names, z, strict=True):
            low, high, log_space = BOUNDS[name]
            changes[name] = float(np.clip(math.exp(value) if log_space else value, low, high))
        if latency_s is not None:
            changes["actuation_latency_s"] = latency_s
        return dataclasses.replace(self.initial, **changes)

    def to_z(self, params: PhysicsParams) -> np.ndarray:
        return np.array(
            [
                math.log(getattr(params, n)) if BOUNDS[n][2] else getattr(params, n)
                for n in self.names
            ]
        )

    def z_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low = [math.log(BOUNDS[n][0]) if BOUNDS[n][2] else BOUNDS[n][0] for n in self.names]
        high = [math.log(BOUNDS[n][1]) if BOUNDS[n][2] else BOUNDS[n][1] for n in self.names]
        return np.array(low), np.array(high)

    def simulate_many(self, params: Sequence[PhysicsParams]) -> list[TrajectoryLog]:
        """One replay per parameter set; each counts as one rollout in ``evaluations``."""
        self.evaluations += len(params)
        if self._batch is not None:
            return self._batch.replay(params)
        return [
            replay_log(self.log, backend=self.backend, physics=p, vehicle=self.vehicle)
            for p in params
        ]

    def simulate(self, params: PhysicsParams) -> TrajectoryLog:
        return self.simulate_many([params])[0]

    def residuals_of(self, params: Sequence[PhysicsParams]) -> np.ndarray:
        """(rows, k) residuals, one column per parameter set."""
        columns = []
        for simulated_log in self.simulate_many(params):
            d = _rows(simulated_log)[0] - self.reference
            columns.append(
                np.concatenate([d[:, 0], d[:, 1], YAW_WEIGHT_M_PER_RAD * wrap_angle(d[:, 2])])
            )
        return np.stack(columns, axis=1)

    def residual_of(self, params: PhysicsParams) -> np.ndarray:
        return self.residuals_of([params])[:, 0]

    def residuals_at(self, z: np.ndarray) -> np.ndarray:
        """(rows, k) residuals at the columns of z (n, k), in the fit's coordinates."""
        return self.residuals_of([self.to_params(column) for column in z.T])

    def costs_at(self, z: np.ndarray) -> np.ndarray:
        """(k,) sums of squared residuals at the columns of z (n, k)."""
        return _costs(self.residuals_at(z))


def calibrate(
    log: TrajectoryLog,
    params: Sequence[str],
    backend: str = "mujoco",
    initial: PhysicsParams | None = None,
    max_iter: int = 30,
    vehicle: VehicleSpec | None = None,
    batched: bool = True,
    nthread: int | None = None,
) -> CalibrationResult:
    """Fit ``params`` (names from :data:`CALIBRATABLE`) so that replaying ``log`` reproduces it.

    ``vehicle`` is the logged robot's geometry (default: the paper's); it is not fitted.
    ``batched`` replays the parameter sets of each residual evaluation as worlds of one batch on
    ``nthread`` threads (default: all cores); ``batched=False`` replays them one by one. Both give
    the same fit: bit for bit unless ``vehicle_mass_kg`` is fitted (see docs/decisions.md).
    """
    from mujoco import minimize

    unknown = [p for p in params if p not in BOUNDS]
    if unknown:
        raise ValueError(
            f"cannot calibrate {unknown[0]!r}: calibratable parameters are {', '.join(CALIBRATABLE)}"
        )
    if not params:
        raise ValueError("name at least one parameter to calibrate")
    if backend != "mujoco":
        raise ValueError("only the mujoco backend has physics parameters to calibrate")
    short = [name for name in log.vehicles if len(log.track(name).t) < MIN_ROWS_PER_VEHICLE]
    if short:
        raise ValueError(
            f"vehicle {short[0]!r} has {len(log.track(short[0]).t)} rows: a log needs at least "
            f"{MIN_ROWS_PER_VEHICLE} rows per vehicle to fit physics"
        )
    initial = initial or PhysicsParams()
    continuous = [p for p in params if p != "actuation_latency_s"]
    problem = _Problem(log, continuous, initial, backend, vehicle, batched, nthread)
    before = problem.simulate(initial)

    def fit_continuous(base: PhysicsParams) -> tuple[np.ndarray, PhysicsParams]:
        problem.initial = base
        if not continuous:
            return np.zeros(0), base
        low, high = problem.z_bounds()
        starts = _grid_starts(problem, problem.to_z(base), low, high)

        def residual(z: np.ndarray) -> np.ndarray:
            # minimize passes (n, 1) points and (n, n) finite-difference stencils: one batch each.
            return problem.residuals_at(np.atleast_2d(z.T).T)

        def fit_from(z0: np.ndarray, residual: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
            return minimize.least_squares(
                z0,
                residual,
                bounds=(low, high),
                eps=FINITE_DIFFERENCE_STEP,
                max_iter=max_iter,
                verbose=0,
            )[0]

        if batched:
            ends = _in_lockstep(fit_from, starts, residual)
        else:
            ends = [fit_from(z0, residual) for z0 in starts]
        # argmin keeps the first of equal costs, as the former running minimum did.
        z = ends[int(np.argmin(problem.costs_at(np.stack(ends, axis=1))))]
        return z, problem.to_params(z)

    if "actuation_latency_s" in params:
        dt = initial.timestep_s
        candidates = [
            dataclasses.replace(initial, actuation_latency_s=steps * dt)
            for steps in range(round(BOUNDS["actuation_latency_s"][1] / dt) + 1)
        ]
        costs = _costs(problem.residuals_of(candidates))
        z, fitted = fit_continuous(candidates[int(np.argmin(costs))])
    else:
        z, fitted = fit_continuous(initial)

    final_residual = problem.residual_of(fitted)
    fits = _uncertainty(problem, z, fitted, final_residual, initial, params)
    # Parameters the log does not pin down keep their initial value in the written physics.
    kept = {f.name: getattr(initial, f.name) for f in fits if not f.identifiable}
    physics = dataclasses.replace(fitted, **kept)
    after = problem.simulate(physics)
    position_before, heading_before = pose_errors(log, before)
    position_after, heading_after = pose_errors(log, after)
    return CalibrationResult(
        fits=fits,
        physics=physics,
        position_rmse_before_m=_rmse(position_before),
        position_rmse_after_m=_rmse(position_after),
        heading_rmse_before_rad=_rmse(heading_before),
        heading_rmse_after_rad=_rmse(heading_after),
        evaluations=problem.evaluations,
        before=before,
        after=after,
    )


class _Lockstep:
    """Residual calls of several fits, gathered until every fit still running has made one, then
    evaluated as one batch (one column block per fit). Each fit sees exactly the residuals it
    would see alone: a column's replay does not depend on the others in its batch."""

    def __init__(self, evaluate: Callable[[np.ndarray], np.ndarray], runs: int) -> None:
        self._evaluate = evaluate
        self._running = runs
        self._pending: dict[int, np.ndarray] = {}
        self._answers: dict[int, np.ndarray | BaseException] = {}
        self._condition = threading.Condition()

    def residual(self, run: int, z: np.ndarray) -> np.ndarray:
        """Called from fit ``run``'s thread: wait for its columns' residuals."""
        with self._condition:
            self._pending[run] = np.atleast_2d(z.T).T
            self._condition.notify_all()
            self._condition.wait_for(lambda: run in self._answers)
            answer = self._answers.pop(run)
        if isinstance(answer, BaseException):
            raise answer
        return answer

    def finished(self) -> None:
        """Called from a fit's thread when it returns or raises."""
        with self._condition:
            self._running -= 1
            self._condition.notify_all()

    def serve(self) -> None:
        """Evaluate the gathered calls until every fit has finished (on the caller's thread)."""
        with self._condition:
            while True:
                self._condition.wait_for(lambda: len(self._pending) == self._running)
                if not self._running:
                    return
                runs = sorted(self._pending)
                blocks = [self._pending.pop(run) for run in runs]
                try:
                    out = self._evaluate(np.concatenate(blocks, axis=1))
                    edges = np.cumsum([block.shape[1] for block in blocks])[:-1]
                    # Contiguous copies, as a fit alone gets: BLAS may round a strided r.T @ r
                    # differently.
                    parts = [np.ascontiguousarray(p) for p in np.split(out, edges, axis=1)]
                    self._answers.update(zip(runs, parts, strict=True))
                except Exception as error:  # a divergence: every waiting fit stops with it
                    self._answers.update(dict.fromkeys(runs, error))
                self._condition.notify_all()


def _in_lockstep(
    fit: Callable[[np.ndarray, Callable[[np.ndarray], np.ndarray]], np.ndarray],
    starts: Sequence[np.ndarray],
    evaluate: Callable[[np.ndarray], np.ndarray],
) -> list[np.ndarray]:
    """``[fit(z0, residual) for z0 in starts]`` with the fits run side by side, one thread each, so
    that their residual calls share batches; the same results, in the same order."""
    lockstep = _Lockstep(evaluate, len(starts))
    ends: list[np.ndarray | None] = [None] * len(starts)
    errors: list[BaseException] = []

    def run(i: int, z0: np.ndarray) -> None:
        try:
            ends[i] = fit(z0, lambda z: lockstep.residual(i, z))
        except BaseException as error:  # re-raised on the caller's thread below
            errors.append(error)
        finally:
            lockstep.finished()

    threads = [
        threading.Thread(target=run, args=(i, z0), daemon=True) for i, z0 in enumerate(starts)
    ]
    for thread in threads:
        thread.start()
    lockstep.serve()
    for thread in threads:
        thread.join()
    if errors:
        raise errors[0]
    return [end for end in ends if end is not None]


def _grid_starts(
    problem: _Problem, z_initial: np.ndarray, low: np.ndarray, high: np.ndarray
) -> list[np.ndarray]:
    """The best few points of a coarse scan across the bounds: starting points for Gauss-Newton.

    A full grid for up to two parameters; coordinate-wise scans (twice) for more.
    """
    n = len(z_initial)
    axes = [np.linspace(low[i], high[i], GRID_POINTS) for i in range(n)]
    scored: list[tuple[float, np.ndarray]] = []

    def score(points: list[np.ndarray]) -> np.ndarray:
        """Costs of ``points``, evaluated as one batch, and recorded in order."""
        costs = problem.costs_at(np.stack(points, axis=1))
        scored.extend(zip(costs.tolist(), points, strict=True))
        return costs

    if n <= 2:
        # The start and the whole grid in one batch.
        score([z_initial, *(np.array(point) for point in itertools.product(*axes))])
    else:
        score([z_initial])
        current = z_initial.copy()
        for _ in range(2):
            for i in range(n):
                candidates = []
                for value in axes[i]:
                    candidate = current.copy()
                    candidate[i] = value
                    candidates.append(candidate)
                # Each scan starts from the previous one's best, so only a scan is one batch.
                current = candidates[int(np.argmin(score(candidates)))]
    scored.sort(key=lambda item: item[0])
    return [z for _, z in scored[:MULTI_STARTS]]


def _uncertainty(
    problem: _Problem,
    z: np.ndarray,
    fitted: PhysicsParams,
    residual: np.ndarray,
    initial: PhysicsParams,
    names: Sequence[str],
) -> list[Fit]:
    fits: list[Fit] = []
    n = len(problem.names)
    if n:
        problem.initial = fitted
        # Columns z + step_i, z - step_i for every i, all replayed in one batch.
        steps = UNCERTAINTY_STEP * np.eye(n)
        both = problem.residuals_at(
            np.concatenate([z[:, None] + steps, z[:, None] - steps], axis=1)
        )
        jacobian = (both[:, :n] - both[:, n:]) / (2 * UNCERTAINTY_STEP)
        dof = max(len(residual) - n, 1)
        sigma2 = float(residual @ residual) / dof
        information = jacobian.T @ jacobian
        try:
            covariance = sigma2 * np.linalg.inv(information)
            z_std = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
        except np.linalg.LinAlgError:
            z_std = np.full(n, np.inf)
        column_norms = np.linalg.norm(jacobian, axis=0)
        for i, name in enumerate(problem.names):
            value = float(getattr(fitted, name))
            log_space = BOUNDS[name][2]
            std = float(value * z_std[i]) if log_space else float(z_std[i])
            relative = std / max(abs(value), 1e-12)
            identifiable = bool(
                np.isfinite(std) and column_norms[i] > 1e-9 and relative <= IDENTIFIABLE_REL_STD
            )
            note = (
                ""
                if identifiable
                else (
                    "not identifiable: the log does not excite it"
                    + (
                        " (the residual does not change with it)"
                        if column_norms[i] <= 1e-9
                        else f" (1 sigma = {relative:.0%})"
                    )
                )
            )
            fits.append(
                Fit(
                    name,
                    float(getattr(initial, name)),
                    value,
                    std if np.isfinite(std) else None,
                    identifiable,
                    note,
                )
            )
    if "actuation_latency_s" in names:
        fits.append(
            Fit(
                "actuation_latency_s",
                initial.actuation_latency_s,
                fitted.actuation_latency_s,
                initial.timestep_s / 2,
                True,
                "scanned over whole physics timesteps",
            )
        )
    return fits


def plot_fit(log: TrajectoryLog, result: CalibrationResult, path: str | Path) -> Path:
    """Logged vs simulated (before and after) paths of every vehicle, and the position error over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_path, ax_error) = plt.subplots(1, 2, figsize=(11, 4.5))
    for name in log.vehicles:
        logged = log.track(name).pose
        ax_path.plot(logged[:, 0], logged[:, 1], "k.", ms=2, label=f"{name} logged")
        ax_path.plot(*result.before.track(name).pose[:, :2].T, "--", lw=1, label=f"{name} before")
        ax_path.plot(*result.after.track(name).pose[:, :2].T, "-", lw=1.5, label=f"{name} after")
        t = log.track(name).t
        for label, sim in (("before", result.before), ("after", result.after)):
            error = np.linalg.norm(sim.track(name).pose[:, :2] - logged[:, :2], axis=1)
            ax_error.plot(
                t, error * 1e3, "--" if label == "before" else "-", label=f"{name} {label}"
            )
    ax_path.set(xlabel="x / m", ylabel="y / m", title="trajectories", aspect="equal")
    ax_error.set(xlabel="t / s", ylabel="position error / mm", title="replay error")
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
) -> Path:
    """Write the fitted physics to ``out`` (a [physics] table, and ``vehicle`` as [vehicle]) and
    the plot of :func:`plot_fit` to ``plot`` (default: OUT_fit.png beside ``out``); returns the
    plot's path."""
    from siege_mj.config import physics_to_toml

    prepare_output(out)
    # The vehicle travels along: --params of the other commands then simulates the same robot.
    out.write_text(physics_to_toml(result.physics, vehicle))
    return plot_fit(log, result, plot or out.with_name(out.stem + "_fit.png"))
