"""Sweep files: a grid of rows (algorithm + configuration) x seeds x overrides, or an Optuna search.

A sweep file (``baselines/sweeps/*.toml``)::

    [sweep]
    name = "table2"            # the Tune experiment's name
    seeds = [0, 1, 2, 3, 4]    # every row trains once per seed
    cpus_per_trial = 1         # Ray CPUs per trial; also its torch and MuJoCo threads
    max_failures = 1           # retries of a crashed trial

    [eval]                     # each trial's evaluation of its best model
    episodes = 100
    backend = "mujoco"
    sets = { test = "random", heldout = "../../results/heldout_scenarios.json" }

    [[row]]                    # one row of the comparison
    name = "attn_sac"
    algo = "attn_sac"
    config = "../attn_sac.toml"            # [train] and [task]; relative to the sweep file
    train = { total_steps = 100000 }      # overrides of that file's [train] ...
    task = { reward = { kind = "paper" } } # ... and [task] (nested tables merge)

    [grid]                     # optional: every row x seed x each combination of these values
    "task.n_pursuers" = [3, 4]

    [search]                   # optional, instead of [grid]: Tune's Optuna searcher
    algorithm = "optuna"
    num_samples = 20
    metric = "test/success_rate"
    space = { "train.learning_rate" = { log_uniform = [1e-4, 1e-3] } }

A relative path is relative to the file that names it: ``config``, the ``[eval]`` sets and a
``scenarios`` in a row's ``task`` table or in ``[grid]`` to the sweep file's folder; a ``scenarios``
in the row's config file to that config file's folder (so a config and its starts move together).

What trains is what the results record: the row's ``algo``. A ``train.algo`` in the row's ``train``
table or its config file that differs from it, or as a ``[grid]`` or ``[search]`` key, is refused.

Every key is checked when the file is read (unknown keys, wrong types and each trial's resolved
[train]/[task] alike; each trial's starts and each evaluation set on each trial's team), so a typo
or a team size no start fits fails before Ray starts.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import re
from pathlib import Path
from typing import Any

from siege_mj import algorithms  # also registers the configs TrainConfig reads
from siege_mj.config import (
    BACKENDS,
    ConfigError,
    TaskConfig,
    TrainConfig,
    from_mapping,
    read_toml,
)
from siege_mj.task.scenarios import (
    ScenarioError,
    ScenarioSource,
    check_team_sizes,
    is_distribution,
)

SEARCH_ALGORITHMS = ("optuna",)
# Optuna's distributions, as the sweep file spells them -> (tune function name, value count)
DISTRIBUTIONS = {
    "uniform": ("uniform", 2),
    "log_uniform": ("loguniform", 2),
    "int": ("randint", 2),
    "choice": ("choice", None),
}
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
DEFAULT_METRIC = "test/success_rate"


@dataclasses.dataclass(frozen=True)
class EvalSpec:
    """What every trial evaluates its best model on (``[eval]``)."""

    episodes: int = 100
    first_seed: int = 0
    backend: str = "mujoco"
    sets: tuple[tuple[str, str], ...] = (("test", "random"),)  # (name, scenarios)


@dataclasses.dataclass(frozen=True)
class Row:
    """One row of the comparison: an algorithm, its config file and overrides (``[[row]]``)."""

    name: str
    algo: str
    config: str  # absolute path
    train: dict[str, Any]
    task: dict[str, Any]


@dataclasses.dataclass(frozen=True)
class Trial:
    """One training run and its evaluation: everything a Tune worker needs, JSON-native."""

    trial_id: str
    row: str
    algo: str
    seed: int
    overrides: dict[str, Any]  # the grid point's or search sample's dotted keys
    train: dict[str, Any]  # resolved [train] table
    task: dict[str, Any]  # resolved [task] table

    def configs(self) -> tuple[TrainConfig, TaskConfig]:
        """The frozen configs (checked again, as any config file is)."""
        where = f"trial {self.trial_id}"
        train = from_mapping(TrainConfig, self.train, f"{where}: [train]")
        task = from_mapping(TaskConfig, self.task, f"{where}: [task]")
        try:
            check_team_sizes(task, getattr(train.hp, "team_sizes", ()))
        except ConfigError as err:
            raise ConfigError(f"{where}: [train] {err}") from None
        return train, task


@dataclasses.dataclass(frozen=True)
class SearchSpec:
    """An Optuna search over ``space`` (dotted key -> (distribution, values)) for one row."""

    algorithm: str
    num_samples: int
    metric: str
    mode: str
    space: dict[str, tuple[str, tuple[Any, ...]]]


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file."""

    path: str
    name: str
    seeds: tuple[int, ...]
    cpus_per_trial: float
    max_failures: int
    max_concurrent: int | None
    metric: str
    eval: EvalSpec
    rows: tuple[Row, ...]
    grid: dict[str, tuple[Any, ...]]
    search: SearchSpec | None

    def trials(self) -> list[Trial]:
        """The grid's trials in a fixed order, seed by seed (so a sweep stopped early has
        compared its rows on the same seeds): seed, then row, then grid point."""
        keys = list(self.grid)
        points = [
            dict(zip(keys, values, strict=True))
            for values in itertools.product(*self.grid.values())
        ]
        return [
            make_trial(row, seed, point, self.path)
            for seed in self.seeds
            for row in self.rows
            for point in points
        ]


def _table(data: Any, where: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a table, got {data!r}")
    return data


def _check_keys(data: dict[str, Any], known: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} (known keys: {', '.join(known)})")


def _name(value: Any, where: str) -> str:
    if not isinstance(value, str) or not NAME_PATTERN.match(value):
        raise ConfigError(
            f"{where}: expected a name of letters, digits, '_', '.' or '-' (at most 64), got {value!r}"
        )
    return value


def _int(value: Any, where: str, low: int, high: int = 2**31 - 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(f"{where}: expected an integer in [{low}, {high}], got {value!r}")
    return value


def _resolve(base: Path, text: str) -> str:
    return str((base / text).resolve())


def _scenario_path(scenarios: Any, base: Path) -> Any:
    """A relative scenario file made absolute against ``base``; anything else as it is."""
    if isinstance(scenarios, str) and not is_distribution(scenarios):
        return _resolve(base, scenarios)
    return scenarios


def _with_scenarios_resolved(task: dict[str, Any], base: Path) -> dict[str, Any]:
    """``task`` with its scenario file (if relative) made absolute against ``base``."""
    return (
        {**task, "scenarios": _scenario_path(task["scenarios"], base)}
        if "scenarios" in task
        else task
    )


def set_dotted(tables: dict[str, dict[str, Any]], key: str, value: Any, where: str) -> None:
    """``tables["train"]["lr"] = value`` for ``train.lr`` (``task.reward.kind``: nested)."""
    parts = key.split(".")
    if len(parts) < 2 or parts[0] not in tables or not all(parts):
        raise ConfigError(
            f"{where}: key {key!r} must start with 'train.' or 'task.' (e.g. 'train.learning_rate')"
        )
    target = tables[parts[0]]
    for part in parts[1:-1]:
        target = target.setdefault(part, {})
        if not isinstance(target, dict):
            raise ConfigError(f"{where}: {key!r}: {part!r} is not a table")
    target[parts[-1]] = value


def _merge(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    merged = copy.deepcopy(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _short(value: Any) -> str:
    """A value for a folder name: ``%g`` where it reads back as the same float (the ids trials
    have always had), the exact repr where not (``%g`` wrote 0.001 for 0.00100001)."""
    if isinstance(value, float):
        text = f"{value:g}"
        if float(text) != value:
            text = repr(value)
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "", text)[:16]


def trial_id(row: str, seed: int, overrides: dict[str, Any]) -> str:
    """``attn_sac_seed3`` or ``attn_sac_n_pursuers4_seed3``: a folder name that is the same in every
    expansion of the sweep file, so a resumed sweep finds its trials' run folders."""
    parts = [row]
    for key, value in overrides.items():
        parts.append(f"{key.split('.')[-1]}{_short(value)}")
    return "_".join([*parts, f"seed{seed}"])


def make_trial(row: Row, seed: int, overrides: dict[str, Any], sweep_path: str) -> Trial:
    """The trial of ``row`` at ``seed`` with ``overrides`` (dotted keys), its configs checked."""
    data = read_toml(row.config)
    unknown = sorted(set(data) - {"train", "task"})
    if unknown:
        raise ConfigError(
            f"{row.config}: unknown table {unknown[0]!r} (expected [train] and [task])"
        )
    where = f"{sweep_path}: [[row]] {row.name!r}"
    # What trains is what the results record: the row's algo, which nothing else may change.
    if row.train.get("algo", row.algo) != row.algo:
        raise ConfigError(
            f"{where}: train.algo = {row.train['algo']!r} differs from the row's algo "
            f"{row.algo!r}; set the row's algo (a row per algorithm)"
        )
    config_train = data.get("train", {})
    if isinstance(config_train, dict) and config_train.get("algo", row.algo) != row.algo:
        # the file's other settings were chosen for its own algorithm
        raise ConfigError(
            f"{where}: its config {row.config} is for algo {config_train['algo']!r}, the row "
            f"trains {row.algo!r}; name a config for {row.algo!r}, or copy this one and set its algo"
        )
    if "train.algo" in overrides:
        raise ConfigError(
            f"{sweep_path}: 'train.algo' cannot be a grid or search key (its trials would record "
            f"the row's algo {row.algo!r}): add a [[row]] per algorithm"
        )
    # A relative scenario file is relative to the file that names it: the row's config file, or
    # the sweep file for the row's task table and the grid.
    config_task = _with_scenarios_resolved(data.get("task", {}), Path(row.config).parent)
    sweep_dir = Path(sweep_path).parent
    tables = {
        "train": _merge(data.get("train", {}), row.train),
        "task": _merge(config_task, _with_scenarios_resolved(row.task, sweep_dir)),
    }
    tables["train"]["algo"] = row.algo
    for key, value in overrides.items():
        if key == "task.scenarios":
            value = _scenario_path(value, sweep_dir)
        set_dotted(tables, key, value, sweep_path)
    trial = Trial(
        trial_id(row.name, seed, overrides),
        row.name,
        row.algo,
        seed,
        dict(overrides),
        tables["train"],
        tables["task"],
    )
    try:
        _, task = trial.configs()  # every value checked before Ray starts
        ScenarioSource(task)  # its starts fit its team and vehicle; a file fits its team size
    except (ConfigError, ScenarioError) as err:
        raise ConfigError(f"{where} on {row.config}: {err}") from None
    json.dumps(dataclasses.asdict(trial))  # Tune ships it to a worker as plain data
    return trial


def _values(value: Any, where: str) -> tuple[Any, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where}: expected a non-empty list of values, got {value!r}")
    return tuple(value)


def _distribution(value: Any, where: str) -> tuple[str, tuple[Any, ...]]:
    table = _table(value, where)
    if len(table) != 1 or next(iter(table)) not in DISTRIBUTIONS:
        raise ConfigError(
            f"{where}: expected one of {{{', '.join(f'{d} = [...]' for d in DISTRIBUTIONS)}}}, "
            f"got {value!r}"
        )
    kind, values = next(iter(table.items()))
    values = _values(values, f"{where}.{kind}")
    count = DISTRIBUTIONS[kind][1]
    if count is not None:
        numeric = all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in values
        )
        if len(values) != count or not numeric or not values[0] < values[1]:
            raise ConfigError(
                f"{where}.{kind}: expected [low, high] with low < high, got {values!r}"
            )
        if kind == "log_uniform" and values[0] <= 0:
            raise ConfigError(f"{where}.{kind}: the low end must be > 0, got {values[0]!r}")
        if kind == "int" and not all(isinstance(v, int) for v in values):
            raise ConfigError(f"{where}.{kind}: expected integers, got {values!r}")
    return kind, values


def _eval_spec(data: dict[str, Any], base: Path, where: str) -> EvalSpec:
    _check_keys(data, ("episodes", "first_seed", "backend", "sets"), where)
    spec = EvalSpec()
    episodes = _int(data.get("episodes", spec.episodes), f"{where}.episodes", 1, 1_000_000)
    first_seed = _int(data.get("first_seed", spec.first_seed), f"{where}.first_seed", 0)
    backend = data.get("backend", spec.backend)
    if backend not in BACKENDS:
        raise ConfigError(
            f"{where}.backend: expected one of {', '.join(BACKENDS)}, got {backend!r}"
        )
    sets_table = _table(data.get("sets", dict(spec.sets)), f"{where}.sets")
    if not sets_table:
        raise ConfigError(f"{where}.sets: name at least one episode set")
    sets = []
    for name, scenarios in sets_table.items():
        _name(name, f"{where}.sets")
        if not isinstance(scenarios, str):
            raise ConfigError(
                f"{where}.sets.{name}: expected a scenario name or file, got {scenarios!r}"
            )
        if not is_distribution(scenarios):
            scenarios = _resolve(base, scenarios)
            if not Path(scenarios).is_file():
                raise ConfigError(f"{where}.sets.{name}: scenario file {scenarios} not found")
        sets.append((name, scenarios))
    return EvalSpec(episodes, first_seed, backend, tuple(sets))


def _row(data: Any, base: Path, where: str) -> Row:
    data = _table(data, where)
    _check_keys(data, ("name", "algo", "config", "train", "task"), where)
    for key in ("name", "algo"):
        if key not in data:
            raise ConfigError(f"{where}: missing key {key!r}")
    name = _name(data["name"], f"{where}.name")
    try:
        algo = algorithms.get(data["algo"]).name
    except algorithms.UnknownAlgorithmError as err:
        raise ConfigError(f"{where}.algo: {err}") from None
    if "config" in data:
        if not isinstance(data["config"], str):
            raise ConfigError(f"{where}.config: expected a file name, got {data['config']!r}")
        config = _resolve(base, data["config"])
    else:
        default = algorithms.get(algo).baseline_config
        if default is None:
            raise ConfigError(f"{where}: no 'config' and no baselines/{algo}.toml to default to")
        config = str(default)
    if not Path(config).is_file():
        raise ConfigError(f"{where}.config: {config} not found")
    return Row(
        name,
        algo,
        config,
        _table(data.get("train", {}), f"{where}.train"),
        _table(data.get("task", {}), f"{where}.task"),
    )


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file; every trial's configuration is resolved and validated."""
    path = Path(path)
    data = read_toml(path)
    where = str(path)
    _check_keys(data, ("sweep", "eval", "row", "grid", "search"), where)
    sweep = _table(data.get("sweep", {}), f"{where}: [sweep]")
    _check_keys(
        sweep,
        ("name", "seeds", "cpus_per_trial", "max_failures", "max_concurrent", "metric"),
        f"{where}: [sweep]",
    )
    base = path.resolve().parent
    name = _name(sweep.get("name", path.stem), f"{where}: [sweep].name")
    seeds = _values(sweep.get("seeds", [0]), f"{where}: [sweep].seeds")
    seeds = tuple(_int(s, f"{where}: [sweep].seeds", 0) for s in seeds)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"{where}: [sweep].seeds lists a seed twice: {list(seeds)}")
    cpus = sweep.get("cpus_per_trial", 1)
    if isinstance(cpus, bool) or not isinstance(cpus, int | float) or not 0 < cpus <= 1024:
        raise ConfigError(
            f"{where}: [sweep].cpus_per_trial: expected a number in (0, 1024], got {cpus!r}"
        )
    max_failures = _int(sweep.get("max_failures", 1), f"{where}: [sweep].max_failures", 0, 100)
    max_concurrent = sweep.get("max_concurrent")
    if max_concurrent is not None:
        max_concurrent = _int(max_concurrent, f"{where}: [sweep].max_concurrent", 1, 10_000)
    metric = sweep.get("metric", DEFAULT_METRIC)
    if not isinstance(metric, str):
        raise ConfigError(f"{where}: [sweep].metric: expected a text, got {metric!r}")
    eval_spec = _eval_spec(
        _table(data.get("eval", {}), f"{where}: [eval]"), base, f"{where}: [eval]"
    )
    set_names = [n for n, _ in eval_spec.sets]
    rows_data = data.get("row", [])
    if not isinstance(rows_data, list) or not rows_data:
        raise ConfigError(f"{where}: add at least one [[row]] (name, algo, config)")
    rows = tuple(_row(r, base, f"{where}: [[row]] {i + 1}") for i, r in enumerate(rows_data))
    names = [r.name for r in rows]
    if len(set(names)) != len(names):
        raise ConfigError(
            f"{where}: two [[row]] tables are named {sorted(n for n in names if names.count(n) > 1)[0]!r}"
        )
    grid_table = _table(data.get("grid", {}), f"{where}: [grid]")
    grid = {key: _values(v, f"{where}: [grid].{key!r}") for key, v in grid_table.items()}
    search = None
    if "search" in data:
        if grid:
            raise ConfigError(f"{where}: use [grid] or [search], not both")
        search = _search_spec(
            _table(data["search"], f"{where}: [search]"), metric, f"{where}: [search]"
        )
        if len(rows) != 1:
            raise ConfigError(f"{where}: a [search] tunes one [[row]], got {len(rows)}")
        metric = search.metric
    _check_metric(metric, set_names, f"{where}: metric")
    spec = SweepSpec(
        str(path.resolve()),
        name,
        seeds,
        float(cpus),
        max_failures,
        max_concurrent,
        metric,
        eval_spec,
        rows,
        grid,
        search,
    )
    if search is None:
        trials = spec.trials()  # resolves and checks every trial
        ids = [t.trial_id for t in trials]
        duplicate = next((i for i in ids if ids.count(i) > 1), None)
        if duplicate is not None:
            raise ConfigError(f"{where}: two trials would share the run folder {duplicate!r}")
    else:
        row = rows[0]
        # Check the space's keys and both ends of each range on a real trial configuration.
        trials = [
            make_trial(row, seeds[0], {key: value}, spec.path)
            for key, (kind, values) in search.space.items()
            for value in _values_to_check(kind, values)
        ]
    _check_eval_sets(spec, trials, where)
    return spec


SMALL_INT_RANGE = 16


def _values_to_check(kind: str, values: tuple[Any, ...]) -> tuple[Any, ...]:
    """The values of a search distribution that the sweep's start checks: every choice, every
    integer of a small range (a team size of 3 and 5 may fit starts that 4 does not), else both
    ends."""
    if kind == "choice":
        return values
    if kind == "int" and values[1] - values[0] < SMALL_INT_RANGE:
        return tuple(range(values[0], values[1] + 1))
    return values[:2]


def eval_task(task: TaskConfig, scenarios: str) -> TaskConfig:
    """The trial's task on an evaluation set: its scenarios, no domain randomization (the rest,
    n_pursuers, physics and evader included, as trained)."""
    return dataclasses.replace(
        task,
        scenarios=scenarios,
        randomization=dataclasses.replace(task.randomization, enabled=False),
    )


def _check_eval_sets(spec: SweepSpec, trials: list[Trial], where: str) -> None:
    """Every evaluation set fits every trial's task (team size, vehicle), as the trial will
    evaluate it (:func:`eval_task`)."""
    checked: set[str] = set()
    for trial in trials:
        _, task = trial.configs()
        for name, scenarios in spec.eval.sets:
            key = json.dumps([dataclasses.asdict(task), scenarios], sort_keys=True, default=str)
            if key in checked:
                continue
            checked.add(key)
            try:
                ScenarioSource(eval_task(task, scenarios))
            except ScenarioError as err:
                raise ConfigError(
                    f"{where}: [eval].sets.{name} on trial {trial.trial_id}: {err}"
                ) from None


METRIC_NAMES = ("success_rate", "capture_time_s", "collision_rate")


def _check_metric(metric: str, set_names: list[str], where: str) -> None:
    choices = [f"{s}/{m}" for s in set_names for m in METRIC_NAMES]
    if metric not in choices:
        raise ConfigError(f"{where}: expected one of {', '.join(choices)}, got {metric!r}")


def _search_spec(data: dict[str, Any], metric: str, where: str) -> SearchSpec:
    _check_keys(data, ("algorithm", "num_samples", "metric", "mode", "space"), where)
    algorithm = data.get("algorithm", "optuna")
    if algorithm not in SEARCH_ALGORITHMS:
        raise ConfigError(
            f"{where}.algorithm: expected one of {', '.join(SEARCH_ALGORITHMS)}, got {algorithm!r}"
        )
    num_samples = _int(data.get("num_samples", 10), f"{where}.num_samples", 1, 100_000)
    mode = data.get(
        "mode", "min" if metric.endswith(("capture_time_s", "collision_rate")) else "max"
    )
    if mode not in ("min", "max"):
        raise ConfigError(f"{where}.mode: expected 'min' or 'max', got {mode!r}")
    space_table = _table(data.get("space", {}), f"{where}.space")
    if not space_table:
        raise ConfigError(f"{where}.space: name at least one parameter to search")
    space = {key: _distribution(v, f"{where}.space.{key!r}") for key, v in space_table.items()}
    return SearchSpec(algorithm, num_samples, data.get("metric", metric), mode, space)
