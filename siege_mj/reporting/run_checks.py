"""What ``bench --runs`` checks before it pools a sweep's trials (issue 26): an aggregate is either
right or refused with the file and key that stop it, never quietly wrong.

- every ``result.json`` has the keys and value ranges the aggregate reads (:func:`check_result`);
- trials group by their row and the exact values of their grid point (:func:`group_key`), and the
  printed group names keep apart values that a rounded format would merge (:func:`group_names`);
- one row, grid point and seed is one run: a second file of the same trial is refused;
- the runs of a group trained the same algorithm and configuration (:func:`trained_as`): folders
  of two sweeps whose rows share a name are not pooled;
- runs are pooled only when they were evaluated on the same episodes (:func:`evaluated_on`);
- the trials a sweep planned but did not finish are named (:func:`unfinished_trials`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


class RunsError(ValueError):
    """The folder holds no sweep results, or results that cannot be compared."""


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _field(file: Path, data: Any, path: str) -> Any:
    """``data``'s value at the dotted ``path``; a RunsError naming the file and key if absent."""
    value = data
    for part in path.split("."):
        if not isinstance(value, dict) or part not in value:
            raise RunsError(f"{file}: no key '{path}' (not a sweep trial result of this version)")
        value = value[part]
    return value


def _require(file: Path, data: Any, path: str, ok: bool, expected: str) -> None:
    if not ok:
        raise RunsError(f"{file}: '{path}' = {_field(file, data, path)!r}: expected {expected}")


def check_result(file: Path, data: Any) -> dict[str, Any]:
    """``data`` (a trial's parsed ``result.json``), checked for every key the aggregate reads."""
    if not isinstance(data, dict):
        raise RunsError(f"{file}: expected a JSON object, got {type(data).__name__}")
    for path in ("trial.trial_id", "trial.row", "trial.algo", "model"):
        _require(file, data, path, isinstance(_field(file, data, path), str), "a string")
    _require(file, data, "trial.seed", _integer(_field(file, data, "trial.seed")), "an integer")
    overrides = data["trial"].get("overrides", {})
    if not isinstance(overrides, dict):
        raise RunsError(f"{file}: 'trial.overrides' = {overrides!r}: expected a table")
    steps = _field(file, data, "training.num_timesteps")
    _require(file, data, "training.num_timesteps", _integer(steps) and steps >= 0, "steps >= 0")
    wall = _field(file, data, "training.wall_s")
    _require(file, data, "training.wall_s", _number(wall) and wall >= 0, "seconds >= 0")
    episodes = _field(file, data, "eval.episodes")
    _require(file, data, "eval.episodes", _integer(episodes) and episodes >= 1, "an integer >= 1")
    sets = _field(file, data, "sets")
    if not isinstance(sets, dict) or not sets:
        raise RunsError(f"{file}: 'sets' = {sets!r}: expected at least one episode set")
    for name in sets:
        where = f"sets.{name}.summary"
        count = _field(file, data, f"{where}.episodes")
        _require(file, data, f"{where}.episodes", _integer(count) and count >= 1, "episodes >= 1")
        for rate in ("success_rate", "collision_rate"):
            value = _field(file, data, f"{where}.{rate}")
            _require(file, data, f"{where}.{rate}", _number(value) and 0 <= value <= 1,
                     "a rate in [0, 1]")  # fmt: skip
        time = _field(file, data, f"{where}.capture_time_s")
        _require(file, data, f"{where}.capture_time_s", time is None or (_number(time) and time >= 0),
                 "seconds >= 0, or null when nothing was captured")  # fmt: skip
    return data


def _exact(value: Any) -> str:
    """A value as it is, not rounded: the shortest repr that reads back as the same float."""
    return repr(value) if isinstance(value, float) else json.dumps(value, sort_keys=True)


def group_key(trial: dict[str, Any]) -> tuple[str, tuple[tuple[str, str], ...]]:
    """The row and the exact values of the grid point: trials with equal keys are one group."""
    overrides = trial.get("overrides") or {}
    return trial["row"], tuple(sorted((key, _exact(value)) for key, value in overrides.items()))


def group_names(keys: list[tuple[str, tuple[tuple[str, str], ...]]]) -> dict[tuple, str]:
    """A printable name per group key: ``sac``, or ``sac[learning_rate=0.0010001]`` for a grid
    point; the overrides' full keys where their last parts would make two names alike."""

    def name(key: tuple, full: bool) -> str:
        row, values = key
        if not values:
            return row
        shown = ",".join(f"{k if full else k.split('.')[-1]}={v}" for k, v in values)
        return f"{row}[{shown}]"

    short = {key: name(key, False) for key in keys}
    if len(set(short.values())) == len(short):
        return short
    return {key: name(key, True) for key in keys}


def trained_as(result: dict[str, Any]) -> dict[str, Any]:
    """What a run trained: its algorithm and resolved [train] and [task] tables (as the sweep
    recorded them). The runs of one group are pooled only when these are equal."""
    trial = result["trial"]
    return {"algo": trial["algo"], "train": trial.get("train"), "task": trial.get("task")}


def evaluated_on(result: dict[str, Any]) -> dict[str, Any]:
    """What a run was evaluated on: backend, seeds and, per set, its scenarios and episodes. Runs
    are pooled only when these are equal."""
    evaluation = result["eval"]
    return {
        "backend": evaluation.get("backend"),
        "first_seed": evaluation.get("first_seed"),
        "episodes": evaluation["episodes"],
        "sets": {
            name: {"scenarios": block.get("scenarios"), "episodes": block["summary"]["episodes"]}
            for name, block in result["sets"].items()
        },
    }


def first_difference(a: Any, b: Any, path: str = "") -> str:
    """The dotted path of the first value where ``a`` and ``b`` differ, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                return first_difference(a.get(key), b.get(key), f"{path}.{key}".lstrip("."))
    return f"{path or 'value'}: {a!r} against {b!r}"


def unfinished_trials(sweep_dir: Path, finished: set[str]) -> list[str]:
    """The trials the sweep planned (``planned_trials.json``, written when it started) or began (a
    run folder) that wrote no ``result.json``; a search's missing samples as a count."""
    from siege_mj.sweep.tune import PLANNED_FILE

    begun = {p.name for p in (sweep_dir / "runs").glob("*") if p.is_dir()}
    missing = sorted(begun - finished)
    try:
        planned = json.loads((sweep_dir / PLANNED_FILE).read_text())
    except (OSError, ValueError):
        return missing  # a sweep from before the file, or a folder of copied runs
    if isinstance(planned.get("trials"), list):
        return sorted(({str(t) for t in planned["trials"]} | begun) - finished)
    samples = planned.get("samples")
    if _integer(samples) and samples > len(finished | begun):
        missing.append(f"{samples - len(finished | begun)} samples not started")
    return missing
