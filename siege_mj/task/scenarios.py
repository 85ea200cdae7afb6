"""Start conditions: the paper's Fig. 8 poses, seeded distributions around them, JSON files.

The same seed always gives the same scenario, whatever algorithm is evaluated on it. A start
distribution is a registered component (:class:`StartDistribution`, :func:`register`):
``[task] scenarios = NAME`` picks one, anything else names a JSON scenario file.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from siege_mj.config import COORDINATE_LIMIT_M, ConfigError, TaskConfig, read_utf8
from siege_mj.task import start_draws
from siege_mj.task.registry import Registry

PAPER_TARGET_XY = (0.51, 0.48)
PAPER_PURSUERS_XY = ((0.91, 1.0), (-0.12, 0.52), (0.0, 0.0))

# The random distribution (issue 3's lower bound on its width): pursuers uniform in a disc of this
# radius around their nominal start with uniform heading; the target in a disc of the other radius,
# heading toward its endpoint plus a uniform offset.
RANDOM_PURSUER_RADIUS_M = 0.3
RANDOM_TARGET_RADIUS_M = 0.2
RANDOM_TARGET_HEADING_DEG = 30.0
START_CLEARANCE_M = 0.05  # random starts keep every pair this much beyond the collision distance
# "wide" (issue 7, for training beyond the paper's layout): half the draws are "random", half put
# the pursuers at uniform bearings all around the target at these ranges, every heading uniform.
WIDE_PURSUER_RANGE_M = (0.35, 0.9)


class ScenarioError(ValueError):
    """A scenario (or scenario file) is invalid; the message names the file, scenario index and field."""


@dataclasses.dataclass(frozen=True)
class Scenario:
    """Start poses [x, y, yaw] of the target and each pursuer, and the target's endpoint [x, y]."""

    target: np.ndarray
    pursuers: np.ndarray
    endpoint: np.ndarray

    def to_json(self) -> dict:
        """JSON-ready dict in the scenario-file format (endpoint included)."""
        return {
            "target": [float(v) for v in self.target],
            "pursuers": [[float(v) for v in p] for p in self.pursuers],
            "endpoint": [float(v) for v in self.endpoint],
        }


def _norm(vector: np.ndarray) -> float:
    """``np.linalg.norm`` of a 1-D float vector, bit for bit (it is sqrt(x·x)), without its
    wrapper's cost: scenarios are drawn at every reset of thousands of worlds."""
    return math.sqrt(vector.dot(vector))


def default_endpoint(
    target_xy: np.ndarray, pursuers_xy: np.ndarray, distance_m: float
) -> np.ndarray:
    """The point ``distance_m`` from the target, on the side away from the pursuers' centroid."""
    away = np.asarray(target_xy, float) - np.mean(pursuers_xy, axis=0)
    norm = _norm(away)
    direction = away / norm if norm > 1e-9 else np.array([1.0, 0.0])
    return np.asarray(target_xy, float) + distance_m * direction


def nominal_pursuer_xy(n_pursuers: int) -> np.ndarray:
    """The paper's three start positions; for n > 3, n positions spread over the same arc.

    For n > 3 the pursuers stand at the paper's mean range from the target, evenly spaced in bearing
    from P1's bearing counter-clockwise to P3's (the arc the paper's three span).
    """
    paper = np.array(PAPER_PURSUERS_XY)
    if n_pursuers == 3:
        return paper
    target = np.array(PAPER_TARGET_XY)
    offsets = paper - target
    ranges = np.linalg.norm(offsets, axis=1)
    first, last = (np.arctan2(offsets[i, 1], offsets[i, 0]) for i in (0, 2))
    last = last if last > first else last + 2 * np.pi
    bearings = np.linspace(first, last, n_pursuers)
    return target + ranges.mean() * np.c_[np.cos(bearings), np.sin(bearings)]


def _heading_to(src: np.ndarray, dst: np.ndarray) -> float:
    return float(np.arctan2(dst[1] - src[1], dst[0] - src[0]))


def paper_scenario(task: TaskConfig) -> Scenario:
    """Fig. 8: T (0.51, 0.48), P1 (0.91, 1.0), P2 (−0.12, 0.52), P3 (0, 0).

    Headings are not given in the paper: pursuers face the target, the target faces its endpoint.
    """
    target_xy = np.array(PAPER_TARGET_XY)
    pursuers_xy = nominal_pursuer_xy(task.n_pursuers)
    endpoint = default_endpoint(target_xy, pursuers_xy, task.evader.endpoint_distance_m)
    pursuers = np.array([[*p, _heading_to(p, target_xy)] for p in pursuers_xy])
    target = np.array([*target_xy, _heading_to(target_xy, endpoint)])
    return Scenario(target=target, pursuers=pursuers, endpoint=endpoint)


def _uniform_in_disc(rng: np.random.Generator, centre: np.ndarray, radius: float) -> np.ndarray:
    # random() is uniform(0, 1) bit for bit (0 + 1·x), and math.sqrt numpy's sqrt, at less cost:
    # scenarios are drawn at every reset of thousands of worlds.
    r = radius * math.sqrt(rng.random())
    phi = rng.uniform(-np.pi, np.pi)
    return centre + r * np.array([np.cos(phi), np.sin(phi)])


def random_scenario(task: TaskConfig, rng: np.random.Generator) -> Scenario:
    """A start drawn around the paper's (module constants give the widths), free of collisions."""
    nominal = nominal_pursuer_xy(task.n_pursuers)
    paper_target = np.array(PAPER_TARGET_XY)
    pursuers = np.empty((task.n_pursuers, 3))
    for _ in range(1000):
        for i, p in enumerate(nominal):
            pursuers[i, :2] = _uniform_in_disc(rng, p, RANDOM_PURSUER_RADIUS_M)
        pursuers[:, 2] = rng.uniform(-np.pi, np.pi, task.n_pursuers)
        target_xy = _uniform_in_disc(rng, paper_target, RANDOM_TARGET_RADIUS_M)
        endpoint = default_endpoint(target_xy, pursuers[:, :2], task.evader.endpoint_distance_m)
        heading_offset = math.radians(
            rng.uniform(-RANDOM_TARGET_HEADING_DEG, RANDOM_TARGET_HEADING_DEG)
        )
        scenario = Scenario(
            target=np.array([*target_xy, _heading_to(target_xy, endpoint) + heading_offset]),
            pursuers=pursuers.copy(),
            endpoint=endpoint,
        )
        if _start_is_valid(scenario, task, START_CLEARANCE_M):
            return scenario
    raise ScenarioError(_crowded(task, "random"))


def scenario_around(
    task: TaskConfig, rng: np.random.Generator, target_xy: np.ndarray, ranges_m: tuple[float, float]
) -> Scenario:
    """Pursuers at uniform bearings and ranges in ``ranges_m`` around ``target_xy``; all headings
    uniform. Not checked for collisions (see :func:`start_problems`)."""
    bearings = rng.uniform(-np.pi, np.pi, task.n_pursuers)
    ranges = rng.uniform(*ranges_m, task.n_pursuers)
    pursuers_xy = target_xy + ranges[:, None] * np.c_[np.cos(bearings), np.sin(bearings)]
    return Scenario(
        target=np.array([*target_xy, rng.uniform(-np.pi, np.pi)]),
        pursuers=np.c_[pursuers_xy, rng.uniform(-np.pi, np.pi, task.n_pursuers)],
        endpoint=default_endpoint(target_xy, pursuers_xy, task.evader.endpoint_distance_m),
    )


def surround_scenario(task: TaskConfig, rng: np.random.Generator) -> Scenario:
    """Pursuers at uniform bearings around a target near the paper's, at WIDE_PURSUER_RANGE_M."""
    paper_target = np.array(PAPER_TARGET_XY)
    for _ in range(1000):
        target_xy = _uniform_in_disc(rng, paper_target, RANDOM_TARGET_RADIUS_M)
        scenario = scenario_around(task, rng, target_xy, WIDE_PURSUER_RANGE_M)
        if _start_is_valid(scenario, task, START_CLEARANCE_M):
            return scenario
    raise ScenarioError(_crowded(task, "wide"))


def _crowded(task: TaskConfig, kind: str) -> str:
    return (
        f"task.n_pursuers = {task.n_pursuers}: no start of the {kind!r} scenarios in 1000 draws "
        f"keeps every pair more than {task.collision_distance_m + START_CLEARANCE_M:.3f} m apart; "
        "use fewer pursuers, a smaller collision_distance_m or a scenario file"
    )


def wide_scenario(task: TaskConfig, rng: np.random.Generator) -> Scenario:
    """A "random" start or a :func:`surround_scenario`, with equal probability."""
    if rng.uniform() < 0.5:
        return random_scenario(task, rng)
    return surround_scenario(task, rng)


def _start_is_valid(scenario: Scenario, task: TaskConfig, clearance_m: float) -> bool:
    """``not start_problems(...)``, without building the messages (the common case of a draw)."""
    limit = task.collision_distance_m + clearance_m
    xy = np.vstack([scenario.pursuers[:, :2], scenario.target[None, :2]])
    for i in range(len(xy)):
        for j in range(i + 1, len(xy)):
            if _norm(xy[i] - xy[j]) <= limit:
                return False
    target = scenario.target[:2]
    if any(_norm(p[:2] - target) >= task.too_far_distance_m for p in scenario.pursuers):
        return False
    return _norm(scenario.endpoint - target) > task.evader.endpoint_reached_m


def start_problems(scenario: Scenario, task: TaskConfig, clearance_m: float = 0.0) -> list[str]:
    """Why a start is not valid (vehicles in collision, a pursuer already too far); empty if valid."""
    problems = []
    limit = task.collision_distance_m + clearance_m
    xy = np.vstack([scenario.pursuers[:, :2], scenario.target[None, :2]])
    names = [f"pursuers[{i}]" for i in range(len(scenario.pursuers))] + ["target"]
    for i in range(len(xy)):
        for j in range(i + 1, len(xy)):
            d = _norm(xy[i] - xy[j])
            if d <= limit:
                problems.append(
                    f"{names[i]} and {names[j]} start {d:.3f} m apart (collision at <= {limit:.3f} m)"
                )
    for i, p in enumerate(scenario.pursuers):
        d = _norm(p[:2] - scenario.target[:2])
        if d >= task.too_far_distance_m:
            problems.append(
                f"pursuers[{i}] starts {d:.2f} m from the target (too far at >= {task.too_far_distance_m} m)"
            )
    # An endpoint within reach of the start makes every episode "escaped" at step 1.
    d = _norm(scenario.endpoint - scenario.target[:2])
    if d <= task.evader.endpoint_reached_m:
        problems.append(
            f"endpoint is {d:.3f} m from the target's start (escaped at <= "
            f"evader.endpoint_reached_m = {task.evader.endpoint_reached_m} m)"
        )
    return problems


def overlap_problem(scenario: Scenario, task: TaskConfig) -> str | None:
    """Why the vehicles of ``task.vehicle`` cannot stand at the start ``scenario`` (two of them
    closer than the vehicle's footprint, twice :attr:`VehicleSpec.footprint_radius_m`: they would
    start inside each other and MuJoCo's contacts throw them apart), or None if they fit."""
    size = 2 * task.vehicle.footprint_radius_m
    xy = np.vstack([scenario.pursuers[:, :2], scenario.target[None, :2]])
    names = [f"pursuers[{i}]" for i in range(len(scenario.pursuers))] + ["target"]
    for i in range(len(xy)):
        for j in range(i + 1, len(xy)):
            d = _norm(xy[i] - xy[j])
            if d < size:
                v = task.vehicle
                return (
                    f"{names[i]} and {names[j]} start {d:.3f} m apart, less than the "
                    f"{size:.3f} m footprint of the vehicle (vehicle.chassis_length_m = "
                    f"{v.chassis_length_m:g}, chassis_width_m = {v.chassis_width_m:g}, track_m = "
                    f"{v.track_m:g}, wheel_radius_m = {v.wheel_radius_m:g}): the robots would "
                    "start inside each other"
                )
    return None


def _pose(value: object, where: str, length: int = 3) -> np.ndarray:
    if not isinstance(value, list | tuple) or len(value) != length:
        raise ScenarioError(f"{where}: expected a list of {length} numbers, got {_short(value)}")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise ScenarioError(f"{where}: non-numeric value in {_short(value)}")
    numbers = []
    for v in value:
        try:
            number = float(v)  # a JSON integer may have hundreds of digits
        except OverflowError:
            number = math.inf
        # also |x| > COORDINATE_LIMIT_M: distances of such poses overflow or lose all precision
        if not abs(number) <= COORDINATE_LIMIT_M:
            raise ScenarioError(
                f"{where}: {_short(v)} is not a finite number within "
                f"+-{COORDINATE_LIMIT_M:g} (m or rad)"
            )
        numbers.append(number)
    return np.array(numbers)


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def load_scenarios(path: str | Path, task: TaskConfig) -> list[Scenario]:
    """Read ``{"scenarios": [{"target": [x, y, yaw], "pursuers": [[x, y, yaw], ...]}, ...]}``.

    An optional ``"endpoint": [x, y]`` per scenario overrides the default endpoint. Every error names
    the file, the scenario index and the field.
    """
    path = Path(path)
    try:
        data = json.loads(read_utf8(path))
    except FileNotFoundError:
        raise ScenarioError(f"{path}: file not found") from None
    except ConfigError as err:  # not UTF-8
        raise ScenarioError(str(err)) from None
    except json.JSONDecodeError as err:
        raise ScenarioError(f"{path}: invalid JSON: {err}") from None
    if (
        not isinstance(data, dict)
        or not isinstance(data.get("scenarios"), list)
        or not data["scenarios"]
    ):
        raise ScenarioError(f'{path}: expected {{"scenarios": [ ... ]}} with at least one scenario')
    scenarios = []
    for index, entry in enumerate(data["scenarios"]):
        where = f"{path}: scenarios[{index}]"
        if not isinstance(entry, dict):
            raise ScenarioError(f"{where}: expected an object with 'target' and 'pursuers'")
        unknown = sorted(set(entry) - {"target", "pursuers", "endpoint"})
        if unknown:
            raise ScenarioError(f"{where}: unknown field {unknown[0]!r}")
        for field in ("target", "pursuers"):
            if field not in entry:
                raise ScenarioError(f"{where}: missing field '{field}'")
        target = _pose(entry["target"], f"{where}.target")
        pursuers_raw = entry["pursuers"]
        if not isinstance(pursuers_raw, list) or len(pursuers_raw) != task.n_pursuers:
            count = len(pursuers_raw) if isinstance(pursuers_raw, list) else "no"
            raise ScenarioError(
                f"{where}.pursuers: expected {task.n_pursuers} pursuers, got {count}"
            )
        pursuers = np.array(
            [_pose(p, f"{where}.pursuers[{i}]") for i, p in enumerate(pursuers_raw)]
        )
        if "endpoint" in entry:
            endpoint = _pose(entry["endpoint"], f"{where}.endpoint", length=2)
        else:
            endpoint = default_endpoint(
                target[:2], pursuers[:, :2], task.evader.endpoint_distance_m
            )
        scenario = Scenario(target=target, pursuers=pursuers, endpoint=endpoint)
        problems = start_problems(scenario, task)
        if problems:
            raise ScenarioError(f"{where}: {problems[0]}")
        overlap = overlap_problem(scenario, task)
        if overlap:
            raise ScenarioError(f"{where}: {overlap}; use a smaller [vehicle] or wider starts")
        scenarios.append(scenario)
    return scenarios


def save_scenarios(path: str | Path, scenarios: list[Scenario]) -> None:
    """Write scenarios in the format :func:`load_scenarios` reads."""
    Path(path).write_text(
        json.dumps({"scenarios": [s.to_json() for s in scenarios]}, indent=1) + "\n"
    )


@dataclasses.dataclass(frozen=True)
class StartDistribution:
    """A registered start distribution: ``draw(task, rng)`` returns episode s's start from
    ``np.random.default_rng(s)``; ``distinct`` is its number of different starts (0: unbounded);
    ``draw_many(task, seeds)``, where given, the same starts for many seeds (below 2**64) at once.

    A draw around the paper's layout (:func:`nominal_pursuer_xy`) is checked once against the
    vehicle and the team size (:class:`ScenarioSource`)."""

    name: str
    description: str
    draw: Callable[[TaskConfig, np.random.Generator], Scenario]
    distinct: int = 0
    draw_many: Callable[[TaskConfig, np.ndarray], list[Scenario]] | None = None


_DISTRIBUTIONS: Registry[StartDistribution] = Registry("start distribution", "task.scenarios")
register, unregister, names, _ = _DISTRIBUTIONS.functions()


def is_distribution(scenarios: object) -> bool:
    """Whether ``task.scenarios`` names a registered distribution (else it is a file path)."""
    return scenarios in _DISTRIBUTIONS


def check_team_sizes(task: TaskConfig, team_sizes: tuple[int, ...]) -> None:
    """A ConfigError unless ``task``'s starts come in every size of ``team_sizes``: a scenario file
    or a distribution of one start (``paper``) fixes the team size; a drawing one does not."""
    fixed = not is_distribution(task.scenarios) or _DISTRIBUTIONS.get(task.scenarios).distinct == 1
    if fixed and any(n != task.n_pursuers for n in team_sizes):
        raise ConfigError(
            f"task.scenarios {task.scenarios!r} fixes the team size: train.team_sizes must be "
            f"[{task.n_pursuers}] or empty"
        )


def check_name(scenarios: str) -> None:
    """A ScenarioError for a bare name that is neither registered nor a file."""
    if is_distribution(scenarios) or not scenarios.isidentifier() or Path(scenarios).exists():
        return
    raise ScenarioError(
        f"task.scenarios must be one of {names()} or a JSON scenario file, got {scenarios!r}"
    )


def compiled_draws(kind: int) -> Callable[[TaskConfig, np.ndarray], list[Scenario]]:
    """``draw_many`` of "random" or "wide" (:mod:`siege_mj.task.start_draws`): the starts of
    uint64 ``seeds`` in one compiled call, each equal to ``draw(task, default_rng(seed))``."""
    name = "random" if kind == start_draws.RANDOM else "wide"

    def draw_many(task: TaskConfig, seeds: np.ndarray) -> list[Scenario]:
        k, n = len(seeds), task.n_pursuers
        targets, pursuers = np.empty((k, 3)), np.empty((k, n, 3))
        endpoints = np.empty((k, 2))
        aimed, ok = np.empty(k, dtype=np.bool_), np.empty(k, dtype=np.bool_)
        consts = np.array(
            [
                RANDOM_PURSUER_RADIUS_M,
                RANDOM_TARGET_RADIUS_M,
                *PAPER_TARGET_XY,
                task.evader.endpoint_distance_m,
                RANDOM_TARGET_HEADING_DEG,
                *WIDE_PURSUER_RANGE_M,
            ]
        )
        limits = np.array(
            [
                task.collision_distance_m + START_CLEARANCE_M,
                task.too_far_distance_m,
                task.evader.endpoint_reached_m,
            ]
        )
        start_draws.draw_starts(
            kind, seeds, nominal_pursuer_xy(n), consts, limits, targets, pursuers, endpoints,
            aimed, ok,
        )  # fmt: skip
        if not ok.all():
            failed = int(np.flatnonzero(~ok)[0])
            raise ScenarioError(_crowded(task, "random" if aimed[failed] else name))
        # a "random" target faces its endpoint plus the drawn offset, with numpy's arctan2
        t, e = targets[aimed], endpoints[aimed]
        targets[aimed, 2] = np.arctan2(e[:, 1] - t[:, 1], e[:, 0] - t[:, 0]) + t[:, 2]
        return [Scenario(targets[i], pursuers[i], endpoints[i]) for i in range(k)]

    return draw_many


register(
    StartDistribution(
        "paper", "the paper's Fig. 8 start", lambda task, rng: paper_scenario(task), 1
    )
)
register(
    StartDistribution(
        "random",
        "drawn around the paper's layout",
        random_scenario,
        draw_many=compiled_draws(start_draws.RANDOM),
    )
)
register(
    StartDistribution(
        "wide",
        "half random, half the pursuers all around the target",
        wide_scenario,
        draw_many=compiled_draws(start_draws.WIDE),
    )
)


SHUFFLE_STREAM = 0x5F1E  # the slot order's generator stream, apart from the start's draw


class ScenarioSource:
    """Scenario for an episode seed: a registered distribution's draw or a JSON file's entry.

    A distribution draws from ``np.random.default_rng(seed)``, so episode seed s is the same start
    for every algorithm (``paper`` always gives the same one); a file is indexed by seed modulo its
    length.
    """

    def __init__(self, task: TaskConfig) -> None:
        self.task = task
        self.kind = task.scenarios
        self._file: list[Scenario] | None = None
        if not is_distribution(self.kind):
            check_name(self.kind)
            self._file = load_scenarios(self.kind, task)
            return
        self._distribution = _DISTRIBUTIONS.get(self.kind)
        # The built-in starts are the paper's layout and draws around it: a vehicle too large for
        # the layout itself starts inside another in (nearly) every episode.
        overlap = overlap_problem(paper_scenario(task), task)
        if overlap:
            raise ScenarioError(
                f"the vehicle does not fit the built-in starts ({self.kind!r}, drawn around the "
                f"paper's layout): there {overlap}; use a smaller [vehicle] or a scenario file "
                "with wider starts"
            )
        if task.n_pursuers > 3:
            # The arc that nominal_pursuer_xy spreads n > 3 pursuers over must hold them apart;
            # "random" and "wide" draw around it, so where it collides they fail too. At n = 3 it
            # is the paper's own start, kept as given: tests end episodes at once with a large
            # collision_distance_m (tests/test_dmenv.py, tests/test_multiagent.py).
            problems = start_problems(paper_scenario(task), task)
            if problems:
                raise ScenarioError(
                    f"task.n_pursuers = {task.n_pursuers} does not fit the built-in starts "
                    f"({self.kind!r}): in the paper's layout {problems[0]}; use fewer pursuers, "
                    "a smaller collision_distance_m or a scenario file"
                )

    def __len__(self) -> int:
        """Number of distinct scenarios (0 for the unbounded random distributions)."""
        return len(self._file) if self._file is not None else self._distribution.distinct

    def get(self, seed: int) -> Scenario:
        """The scenario of episode ``seed`` (its pursuers in a seeded random order of the start
        slots with ``task.shuffle_pursuers``)."""
        return self.get_many([seed])[0]

    def get_many(self, seeds: list[int]) -> list[Scenario]:
        """:meth:`get` of each seed; a distribution with a compiled draw (``draw_many``) draws
        the seeds below 2**64 in one call, the same starts as one by one."""
        if self._file is not None:
            scenarios = [self._file[seed % len(self._file)] for seed in seeds]
        else:
            distribution = self._distribution
            compiled = [distribution.draw_many is not None and seed < 2**64 for seed in seeds]
            batch = np.array(
                [seed for seed, c in zip(seeds, compiled, strict=True) if c], dtype=np.uint64
            )
            drawn = iter(distribution.draw_many(self.task, batch) if len(batch) else ())
            scenarios = [
                next(drawn) if c else distribution.draw(self.task, np.random.default_rng(seed))
                for seed, c in zip(seeds, compiled, strict=True)
            ]
        if self.task.shuffle_pursuers:
            for k, seed in enumerate(seeds):
                rng = np.random.default_rng([int(seed), SHUFFLE_STREAM])
                order = rng.permutation(len(scenarios[k].pursuers))
                scenarios[k] = dataclasses.replace(
                    scenarios[k], pursuers=scenarios[k].pursuers[order]
                )
        return scenarios
