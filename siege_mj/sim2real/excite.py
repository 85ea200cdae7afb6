"""Excitation command logs (``siege-mj excite``): commands that make physics parameters identifiable.

``siege-mj calibrate`` fits physics parameters so that replaying a log's commands reproduces its
poses; it can only pin a parameter that the commands make visible in the poses. This module writes
the command sequence to drive on the real robot: a seeded mix of short blocks (0.5-1.5 s), each
chosen for the parameters it excites (:data:`BLOCKS`), repeated in rounds across the log, so that
every ~1 s segment the calibrator cuts shows some of them.

The robot drives in a real room, so the plan keeps it inside a disc of ``space_m`` around its start:
each block is looked ahead with the kinematic model (eq. 1, an exact arc per held command) from
where the MuJoCo model puts the robot after the blocks before it; before a block that would leave
the disc, the robot spins in place toward the start (it cannot reverse: ``min_speed_mps`` is 0),
and if the block would still leave, it drives back to the start first.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Callable, Sequence

import numpy as np

from siege_mj.config import PhysicsParams, VehicleSpec
from siege_mj.geometry import wrap_angle
from siege_mj.sim.factory import make_backend
from siege_mj.sim2real.calibrate import CALIBRATABLE, MIN_ROWS_PER_VEHICLE
from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack
from siege_mj.sim2real.replay import replay_log

VEHICLE = "pursuer0"
MAX_RATE_HZ = 200.0  # a row per 5 ms physics step: a finer command would be held for no step
MAX_DURATION_S = 600.0  # ten minutes: longer is a battery, not one calibration run
REST_S = 0.5  # standstill before a step, so that the latency is not masked by motion
SMALL_STEP_FRACTION = 0.2  # 0 -> 0.1 m/s on the default robot: the servo gain, not the torque clamp
CRUISE_FRACTION = 0.5  # half speed: rolling resistance against the servo, far from every limit
_PATH_SUBSTEPS = 8  # disc check inside each held command (an arc's middle can stick out)
LOOKAHEAD_FRACTION = 0.9  # of space_m: the margin for eq. (1)'s error over one block


@dataclasses.dataclass(frozen=True)
class BlockKind:
    """One kind of excitation block: the parameters it excites and how it drives."""

    serves: tuple[str, ...]
    drives: str


BLOCKS: dict[str, BlockKind] = {
    "rest_step": BlockKind(
        ("actuation_latency_s", "wheel_torque_limit_nm", "vehicle_mass_kg"),
        "rest >= 0.5 s, then a full-speed step (straight or a full-rate arc) held 0.5-0.7 s",
    ),
    "small_step": BlockKind(
        ("actuator_kv", "actuation_latency_s"),
        "rest >= 0.5 s, then 20 % of full speed held 0.6-0.8 s",
    ),
    "launch": BlockKind(
        ("wheel_torque_limit_nm", "vehicle_mass_kg", "wheel_friction"),
        "rest 0.3-0.4 s, full speed straight 0.5-0.7 s, hard stop 0.3 s",
    ),
    "turn": BlockKind(
        ("vehicle_mass_kg", "wheel_friction", "wheel_torque_limit_nm"),
        "full speed at the full yaw rate (steady turning) for 1.0-1.2 s",
    ),
    "reversal": BlockKind(
        ("wheel_friction", "wheel_torque_limit_nm"),
        "full speed with the yaw rate reversed at speed: +max 0.5 s, then -max 0.5 s",
    ),
    "spin": BlockKind(
        ("wheel_friction", "yaw_rate_scale"),
        "spin in place at the full yaw rate 0.5 s, then reversed 0.5 s",
    ),
    "cruise": BlockKind(
        ("wheel_rolling_friction", "actuator_kv", "speed_scale"),
        "half speed straight for 1.2-1.5 s (steady servo error against rolling resistance)",
    ),
}
"""Every block kind; the rows of docs/decisions.md's table "Excitation logs"."""

REQUIRED: dict[str, tuple[str, ...]] = {
    "wheel_friction": ("reversal", "spin"),
    "wheel_rolling_friction": ("cruise",),
    "actuator_kv": ("small_step",),
    "wheel_torque_limit_nm": ("launch",),
    # a = F/m: accelerations alone trade mass against torque; steady turning separates them
    "vehicle_mass_kg": ("launch", "turn"),
    "actuation_latency_s": ("rest_step",),
    # commanded -> achieved: a steady straight run shows the speed's, a steady spin the turn rate's
    "speed_scale": ("cruise",),
    "yaw_rate_scale": ("spin",),
}
"""The block kinds one round holds for each parameter (a round: each required kind once)."""

HOME = "turn_home"
"""Repositioning: the spin toward the start (and the drive to it) that keeps the robot in the disc."""


class ExcitationSettingError(ValueError):
    """A bad setting of :func:`plan_excitation`; ``setting`` names it (``"duration_s"``, ...)."""

    def __init__(self, setting: str, problem: str) -> None:
        self.setting = setting
        self.problem = problem
        super().__init__(f"{setting} {problem}")


@dataclasses.dataclass(frozen=True)
class Block:
    """One placed block: its kind and the row interval [start_row, end_row) it commands."""

    kind: str
    start_row: int
    end_row: int


@dataclasses.dataclass(frozen=True)
class ExcitationPlan:
    """An excitation log with the blocks it is made of (repositioning included, as ``turn_home``)."""

    log: TrajectoryLog
    blocks: tuple[Block, ...]
    params: tuple[str, ...]
    rate_hz: float

    def counts(self) -> dict[str, int]:
        """Number of complete blocks per kind, in :data:`BLOCKS` order (``turn_home`` last)."""
        counts = Counter(block.kind for block in self.blocks)
        return {kind: counts[kind] for kind in (*BLOCKS, HOME) if counts[kind]}


def check_setting(name: str, value: float, high: float | None = None) -> float:
    """``value`` as a float if it is finite and in (0, high]; else :class:`ExcitationSettingError`."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ExcitationSettingError(name, f"must be a number, got {value!r}") from None
    upper = math.inf if high is None else high
    if not (math.isfinite(number) and 0.0 < number <= upper):
        where = "> 0" if high is None else f"in (0, {high:g}]"
        raise ExcitationSettingError(name, f"must be a finite number {where}, got {value!r}")
    return number


def check_params(params: Sequence[str]) -> tuple[str, ...]:
    """The named calibratable parameters, in order, without repeats; ValueError otherwise."""
    names = tuple(dict.fromkeys(params))
    if not names:
        raise ValueError(f"name at least one parameter of: {', '.join(CALIBRATABLE)}")
    unknown = [name for name in names if name not in REQUIRED]
    if unknown:
        raise ValueError(
            f"unknown parameter {unknown[0]!r}; valid parameters: {', '.join(CALIBRATABLE)}"
        )
    return names


def required_kinds(params: Sequence[str]) -> tuple[str, ...]:
    """The block kinds one round holds for ``params``, in :data:`BLOCKS` order."""
    wanted = {kind for name in check_params(params) for kind in REQUIRED[name]}
    return tuple(kind for kind in BLOCKS if kind in wanted)


# A block is a list of segments: (v, w, rows), each command held for that many rows.
Segments = list[tuple[float, float, int]]


class _Maker:
    """Draws the segments of each block kind for one envelope and command rate."""

    def __init__(
        self, vehicle: VehicleSpec, rate_hz: float, rng: np.random.Generator | None
    ) -> None:
        self.rng = rng  # None: every hold at its longest (the extent check of min_space_m)
        self.rate_hz = rate_hz
        # With min_speed_mps > 0 the robot cannot stop: "rest" is then its slowest speed.
        self.v_rest = min(max(0.0, vehicle.min_speed_mps), vehicle.max_speed_mps)
        self.v_max = vehicle.max_speed_mps
        self.w_max = vehicle.max_yaw_rate_radps
        self.rest_rows = max(1, math.ceil(REST_S * rate_hz - 1e-9))
        self.makers: dict[str, Callable[[], Segments]] = {
            "rest_step": self.rest_step,
            "small_step": self.small_step,
            "launch": self.launch,
            "turn": self.turn,
            "reversal": self.reversal,
            "spin": self.spin,
            "cruise": self.cruise,
        }

    def rows(self, low_s: float, high_s: float | None = None) -> int:
        """Rows of a hold drawn uniformly in [low_s, high_s] s (at least one row)."""
        if high_s is None:
            seconds = low_s
        elif self.rng is None:
            seconds = high_s
        else:
            seconds = float(self.rng.uniform(low_s, high_s))
        return max(1, round(seconds * self.rate_hz))

    def sign(self) -> float:
        return 1.0 if self.rng is None or self.rng.random() < 0.5 else -1.0

    def yaw_choice(self) -> float:
        if self.rng is None:
            return 0.0  # for a given hold, straight goes farthest
        return float(self.rng.choice([0.0, self.w_max, -self.w_max]))

    def rest(self) -> tuple[float, float, int]:
        # Up to 0.2 s beyond the 0.5 s minimum, so that the steps do not fall on a fixed grid.
        extra_s = 0.2 if self.rng is None else float(self.rng.uniform(0.0, 0.2))
        return (self.v_rest, 0.0, self.rest_rows + round(extra_s * self.rate_hz))

    def rest_step(self) -> Segments:
        return [self.rest(), (self.v_max, self.yaw_choice(), self.rows(0.5, 0.7))]

    def small_step(self) -> Segments:
        v = self.v_rest + SMALL_STEP_FRACTION * (self.v_max - self.v_rest)
        return [self.rest(), (v, 0.0, self.rows(0.6, 0.8))]

    def launch(self) -> Segments:
        return [
            (self.v_rest, 0.0, self.rows(0.3, 0.4)),
            (self.v_max, 0.0, self.rows(0.5, 0.7)),
            (self.v_rest, 0.0, self.rows(0.3)),
        ]

    def turn(self) -> Segments:
        return [(self.v_max, self.sign() * self.w_max, self.rows(1.0, 1.2))]

    def reversal(self) -> Segments:
        w = self.sign() * self.w_max
        return [(self.v_max, w, self.rows(0.5)), (self.v_max, -w, self.rows(0.5))]

    def spin(self) -> Segments:
        w = self.sign() * self.w_max
        return [(self.v_rest, w, self.rows(0.5)), (self.v_rest, -w, self.rows(0.5))]

    def cruise(self) -> Segments:
        v = self.v_rest + CRUISE_FRACTION * (self.v_max - self.v_rest)
        return [(v, 0.0, self.rows(1.2, 1.5))]


def _path(pose: np.ndarray, segments: Segments, dt: float) -> tuple[np.ndarray, float]:
    """Eq. (1) integrated exactly (an arc per held command): the end pose of ``segments`` from
    ``pose`` and the farthest distance from the origin on the way (sampled within each row too)."""
    x, y, yaw = (float(c) for c in pose)
    farthest = math.hypot(x, y)
    for v, w, rows in segments:
        s = np.arange(1, rows * _PATH_SUBSTEPS + 1) * (dt / _PATH_SUBSTEPS)
        if abs(w) < 1e-12:
            xs, ys = x + v * s * math.cos(yaw), y + v * s * math.sin(yaw)
        else:
            r = v / w
            xs = x + r * (np.sin(yaw + w * s) - math.sin(yaw))
            ys = y - r * (np.cos(yaw + w * s) - math.cos(yaw))
        farthest = max(farthest, float(np.max(np.hypot(xs, ys))))
        x, y, yaw = float(xs[-1]), float(ys[-1]), float(wrap_angle(yaw + w * float(s[-1])))
    return np.array([x, y, yaw]), farthest


def _mirror(segments: Segments) -> Segments:
    return [(v, -w, rows) for v, w, rows in segments]


class _Planner:
    """Places blocks one after another inside the disc.

    Each candidate block is looked ahead with eq. (1) from where the MuJoCo model (``physics``)
    says the robot is: eq. (1) alone lets the heading drift (the torque clamp and wheel lag turn
    the robot 0.1-0.25 rad less per block than planned), and open-loop the drift adds up to leaving
    any disc. The look-ahead keeps to ``LOOKAHEAD_FRACTION`` of the disc, for eq. (1)'s error over
    one block.
    """

    def __init__(
        self, maker: _Maker, space_m: float, physics: PhysicsParams | None, vehicle: VehicleSpec
    ) -> None:
        self.maker = maker
        self.space_m = space_m
        self.dt = 1.0 / maker.rate_hz
        self.sim = make_backend("mujoco", [VEHICLE], physics, vehicle)
        self.sim.reset(np.zeros((1, 3)))
        self.commands: list[tuple[float, float]] = []
        self.blocks: list[Block] = []
        # Open at rest: the start pose is measured at standstill, and the first block may be a
        # step whose latency shows.
        for _ in range(maker.rest_rows):
            self.commands.append((maker.v_rest, 0.0))
            self.sim.step(np.array([[maker.v_rest, 0.0]]), self.dt)
        self.pose = self.sim.poses()[0]

    def _fits(self, segments: Segments, radius: float) -> bool:
        return _path(self.pose, segments, self.dt)[1] <= radius

    def _append(self, kind: str, segments: Segments) -> None:
        start = len(self.commands)
        for v, w, rows in segments:
            self.commands.extend([(v, w)] * rows)
            for _ in range(rows):
                self.sim.step(np.array([[v, w]]), self.dt)
        self.blocks.append(Block(kind, start, len(self.commands)))
        self.pose = self.sim.poses()[0]

    def _try(self, kind: str, segments: Segments, radius: float) -> bool:
        for candidate in (segments, _mirror(segments)):
            if self._fits(candidate, radius):
                self._append(kind, candidate)
                return True
        return False

    def _turn_home(self) -> None:
        x, y, yaw = self.pose
        if math.hypot(x, y) < 1e-9:
            return
        error = float(wrap_angle(math.atan2(-y, -x) - yaw))
        rows = round(abs(error) / self.maker.w_max * self.maker.rate_hz)
        if rows:
            self._append(HOME, [(self.maker.v_rest, math.copysign(self.maker.w_max, error), rows)])

    def _drive_home(self) -> None:
        self._turn_home()
        v = self.maker.v_max
        rows = round(math.hypot(self.pose[0], self.pose[1]) / (v * self.dt))
        if rows:
            self._append(HOME, [(v, 0.0, rows), (self.maker.v_rest, 0.0, self.maker.rest_rows)])

    def place(self, kind: str) -> None:
        """Append one block of ``kind``, turning toward (or driving to) the start if needed."""
        segments = self.maker.makers[kind]()
        radius = LOOKAHEAD_FRACTION * self.space_m
        if self._try(kind, segments, radius):
            return
        self._turn_home()
        if self._try(kind, segments, radius):
            return
        self._drive_home()
        # Near the start now; the whole disc may be used (min_space_m has the block's extent).
        if not self._try(kind, segments, self.space_m):
            raise ExcitationSettingError(
                "space_m",
                f"{self.space_m:g} m is too small: a {kind} block does not fit even after driving "
                "back to the start; give more space",
            )


def min_space_m(
    params: Sequence[str], vehicle: VehicleSpec | None = None, rate_hz: float = 10.0
) -> float:
    """The smallest ``space_m`` for ``params``' blocks: the largest excursion (eq. 1) of any of
    their variants from the start, with slack for how far from the start a drive back ends."""
    vehicle = vehicle or VehicleSpec()
    maker = _Maker(vehicle, rate_hz, None)
    worst = 0.0
    for kind in required_kinds(params):
        segments = maker.makers[kind]()
        for variant in (segments, _mirror(segments)):
            worst = max(worst, _path(np.zeros(3), variant, 1.0 / rate_hz)[1])
    # Slack for where the drive back ends: within a row at full speed, and off to the side by the
    # heading error of the spin before it.
    return worst / LOOKAHEAD_FRACTION + vehicle.max_speed_mps / rate_hz


def plan_excitation(
    params: Sequence[str],
    duration_s: float = 20.0,
    rate_hz: float = 10.0,
    seed: int = 0,
    vehicle: VehicleSpec | None = None,
    space_m: float = 1.5,
    physics: PhysicsParams | None = None,
) -> ExcitationPlan:
    """The excitation log of :func:`excitation_log` with the blocks it is made of.

    Rounds of blocks, each round every kind that ``params`` require (:data:`REQUIRED`) once in a
    seeded order with seeded signs and hold times, fill ``duration_s`` after an opening rest of
    ``REST_S``; rows after the last complete block are rest. ``physics`` (default nominal) is the
    MuJoCo model that says where the robot is between blocks.

    Raises :class:`ExcitationSettingError` for a bad setting, including a duration too short for
    one round (the message says the minimum) or a space too small for the blocks, and ValueError
    for unknown parameter names.
    """
    names = check_params(params)
    duration_s = check_setting("duration_s", duration_s, MAX_DURATION_S)
    rate_hz = check_setting("rate_hz", rate_hz, MAX_RATE_HZ)
    space_m = check_setting("space_m", space_m)
    vehicle = vehicle or VehicleSpec()
    kinds = required_kinds(names)
    need_space = min_space_m(names, vehicle, rate_hz)
    if space_m < need_space:
        raise ExcitationSettingError(
            "space_m",
            f"{space_m:g} m is too small for full-speed blocks at "
            f"{vehicle.max_speed_mps:g} m/s ({', '.join(kinds)}): at least {need_space:.2f} m",
        )
    n_steps = round(duration_s * rate_hz)  # held commands; the last row only marks the end
    if n_steps + 1 < MIN_ROWS_PER_VEHICLE:
        raise ExcitationSettingError(
            "duration_s",
            f"{duration_s:g} s at {rate_hz:g} Hz gives {n_steps + 1} rows; calibrate needs at "
            f"least {MIN_ROWS_PER_VEHICLE}",
        )

    rng = np.random.default_rng(seed)
    planner = _Planner(_Maker(vehicle, rate_hz, rng), space_m, physics, vehicle)
    first_round_rows: int | None = None
    # The plan does not depend on the duration (only where it is cut), so the first round's
    # length is an exact minimum for this seed.
    while len(planner.commands) < n_steps:
        for kind in rng.permutation(kinds):
            planner.place(str(kind))
        if first_round_rows is None:
            first_round_rows = len(planner.commands)
    assert first_round_rows is not None
    if first_round_rows > n_steps:
        raise ExcitationSettingError(
            "duration_s",
            f"{duration_s:g} s is too short to hold one block of each kind that "
            f"{', '.join(names)} need ({', '.join(kinds)}): at least "
            f"{first_round_rows / rate_hz:g} s at {rate_hz:g} Hz for seed {seed}",
        )

    blocks = tuple(b for b in planner.blocks if b.end_row <= n_steps)
    rest = (planner.maker.v_rest, 0.0)
    cmd = np.array(planner.commands[: blocks[-1].end_row] if blocks else [], dtype=float)
    cmd = np.concatenate([cmd.reshape(-1, 2), np.tile(rest, (n_steps + 1 - len(cmd), 1))])
    t = np.arange(n_steps + 1) / rate_hz
    # Only row 0's pose is read by replay; later rows repeat it (a dense, full command file).
    track = VehicleTrack(VEHICLE, t, np.zeros((n_steps + 1, 3)), cmd)
    return ExcitationPlan(TrajectoryLog({VEHICLE: track}), blocks, names, rate_hz)


def excitation_log(
    params: Sequence[str],
    duration_s: float = 20.0,
    rate_hz: float = 10.0,
    seed: int = 0,
    vehicle: VehicleSpec | None = None,
    space_m: float = 1.5,
    physics: PhysicsParams | None = None,
) -> TrajectoryLog:
    """A command log for one vehicle ``pursuer0`` starting at (0, 0, 0) that excites ``params``.

    A row every ``1 / rate_hz`` s (its command held until the next row) for ``duration_s``; the
    commands stay inside ``vehicle``'s envelope (default :class:`VehicleSpec`) and, under the
    kinematic model, inside a disc of ``space_m`` around the start. Deterministic for a ``seed``.
    See :func:`plan_excitation` for the errors.
    """
    return plan_excitation(params, duration_s, rate_hz, seed, vehicle, space_m, physics).log


def farthest_distance_m(
    log: TrajectoryLog,
    physics: PhysicsParams | None = None,
    vehicle: VehicleSpec | None = None,
    backend: str = "mujoco",
) -> float:
    """The farthest any vehicle of ``log`` gets from its start when its commands are replayed."""
    replayed = replay_log(log, backend=backend, physics=physics, vehicle=vehicle)
    farthest = 0.0
    for track in replayed.tracks.values():
        offsets = track.pose[:, :2] - log.track(track.name).pose[0, :2]
        farthest = max(farthest, float(np.max(np.hypot(offsets[:, 0], offsets[:, 1]))))
    return farthest
