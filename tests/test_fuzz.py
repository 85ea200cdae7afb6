"""Property-based tests (hypothesis) of every input boundary: each loader and the env's ``step``.

The property: an input either gives a valid result, or raises the project's own error whose message
names the file (and key, row or action) at fault; never any other exception. Inputs are
structured-but-wrong: valid keys with wrong types, extremes and NaN, unknown keys, other encodings,
CSV rows with wrong columns, scenario JSON of wrong shapes, policy JSON with missing or wrong
fields and corrupted weights.

``make test`` runs the small default profile (150 examples a test, 15 for the MuJoCo step). The
full run, 10,000 examples per test, MuJoCo step included, is::

    SIEGE_MJ_FUZZ=full MUJOCO_GL=egl .venv/bin/python -m pytest -q tests/test_fuzz.py \\
        --hypothesis-show-statistics

Hypothesis and pytest's function-scoped ``tmp_path`` do not mix (one folder for all examples), so
each example writes into its own ``tempfile.TemporaryDirectory()``.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

import siege_mj  # noqa: F401  (registers the env ids)
from siege_mj.algorithms.policy_file import PolicyFileError, load_policy_file
from siege_mj.config import (
    ConfigError,
    PhysicsParams,
    TaskConfig,
    TrainConfig,
    VehicleSpec,
    from_mapping,
    load_params_file,
    load_task_config,
    load_train_config,
    task_overrides,
)
from siege_mj.files import sign
from siege_mj.resources import checkpoint_dir
from siege_mj.sim2real.logio import COLUMNS, LogFormatError, TrajectoryLog, read_log
from siege_mj.task.scenarios import Scenario, ScenarioError, load_scenarios, paper_scenario

_COMMON = {
    "deadline": None,  # the first example pays imports and env construction
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
    "database": None,  # regressions are kept as @example, not in a local folder
}
settings.register_profile("default", max_examples=150, **_COMMON)
settings.register_profile("full", max_examples=10_000, **_COMMON)
settings.load_profile(os.environ.get("SIEGE_MJ_FUZZ", "default"))
# The MuJoCo step test runs a tenth of the default profile's examples (a step costs ~ms, an env
# ~1 s to build); the full profile runs all of them.
MUJOCO_EXAMPLES = 15 if settings().max_examples < 10_000 else settings().max_examples


# One draw in ten; st.integers(0, 9) == 0 would be far likelier, as hypothesis favours bounds.
_RARE = st.sampled_from([True] + [False] * 9)


def _fields(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


# Values a TOML field may be given: right-looking, wrong types, extremes, non-finite.
_WEIRD_FLOATS = st.sampled_from([1e300, -1e300, math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-300])
_NUMBERS = st.one_of(
    st.integers(min_value=-5, max_value=20),
    st.floats(min_value=-10, max_value=10, allow_nan=False),
    _WEIRD_FLOATS,
    st.sampled_from([10**30, -(10**30), 10**400, 2**63, -1]),
)
_SCALARS = st.one_of(
    _NUMBERS,
    st.booleans(),
    st.sampled_from(["", "banana", "auto", "auto_0.1", "mujoco", "kinematic", "paper", "shaped"]),
    st.text(max_size=8),
)
_VALUES = st.one_of(
    _SCALARS,
    st.lists(_SCALARS, max_size=4),
    st.dictionaries(st.sampled_from(["kind", "a", "low"]), _SCALARS, max_size=2),
)


def _toml_key(key: str) -> str:
    return key if key.replace("_", "").isalnum() and key.isascii() else json.dumps(key)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"


def _table(cls: type) -> st.SearchStrategy[dict[str, Any]]:
    """A table of ``cls``'s keys (some unknown) with arbitrary values; nested tables recurse."""
    keys = st.sampled_from([*_fields(cls), "bogus_key", "Timestep_s", ""])
    return st.dictionaries(keys, _VALUES, max_size=4)


_TASK_SUBTABLES = ["capture", "evader", "reward", "randomization", "physics", "vehicle"]


@st.composite
def toml_texts(draw: st.DrawFn, tables: list[str]) -> str:
    """A TOML document of the given tables and ``[task.<sub>]`` tables, plus stray lines."""
    lines: list[str] = []
    classes = {"task": TaskConfig, "train": TrainConfig, "physics": PhysicsParams}
    classes["vehicle"] = VehicleSpec
    for name in draw(st.lists(st.sampled_from([*tables, "bogus"]), unique=True, max_size=3)):
        lines.append(f"[{name}]")
        table = draw(_table(classes.get(name, TaskConfig)))
        lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()]
        if name == "task":
            for sub in draw(st.lists(st.sampled_from(_TASK_SUBTABLES), unique=True, max_size=2)):
                cls = type(getattr(TaskConfig(), sub))
                lines.append(f"[task.{sub}]")
                lines += [
                    f"{_toml_key(k)} = {_toml_value(v)}" for k, v in draw(_table(cls)).items()
                ]
    if draw(st.booleans()):
        lines.insert(draw(st.integers(0, len(lines))), draw(st.text(max_size=20)))
    return "\n".join(lines) + "\n"


_ENCODINGS = st.sampled_from(["utf-8", "utf-8", "utf-8", "utf-8-sig", "utf-16", "latin-1"])


def _encode(text: str, encoding: str) -> bytes:
    try:
        return text.encode(encoding)
    except UnicodeEncodeError:  # Latin-1 cannot hold every character: keep the rest of the text
        return text.encode(encoding, errors="replace")


def _check_config(load: Callable[[Path], Any], text: str, encoding: str, valid: type) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.toml"
        path.write_bytes(_encode(text, encoding))
        try:
            result = load(path)
        except ConfigError as err:
            event(f"refused: {type(err).__name__}")
            assert str(path) in str(err)
        else:
            event("accepted")
            assert isinstance(result, valid)


@given(text=toml_texts(["task"]), encoding=_ENCODINGS)
@example(text="[task.physics]\ntimestep_s = 1e300\n", encoding="utf-8")
@example(text="[task]\nn_pursuers = 1e300\n", encoding="utf-16")
def test_load_task_config(text: str, encoding: str) -> None:
    """``load_task_config``: a TaskConfig or a ConfigError naming the file."""
    _check_config(load_task_config, text, encoding, TaskConfig)


@given(text=toml_texts(["train", "task"]), encoding=_ENCODINGS)
@example(text='[train]\nnet_arch = ["a", "b"]\n', encoding="utf-8")
@example(text="[train]\ngamma = nan\nbuffer_size = 0\n", encoding="latin-1")
def test_load_train_config(text: str, encoding: str) -> None:
    """``load_train_config``: (TrainConfig, TaskConfig) or a ConfigError naming the file."""
    _check_config(load_train_config, text, encoding, tuple)


@given(text=toml_texts(["physics", "vehicle"]), encoding=_ENCODINGS)
@example(text="[physics]\nvehicle_mass_kg = 1e300\n", encoding="utf-8-sig")
def test_load_params_file(text: str, encoding: str) -> None:
    """``load_params_file``: a ParamsFile or a ConfigError naming the file."""
    from siege_mj.config import ParamsFile

    _check_config(load_params_file, text, encoding, ParamsFile)


@given(
    cls=st.sampled_from([TaskConfig, TrainConfig, PhysicsParams, VehicleSpec]),
    data=st.data(),
)
def test_from_mapping(cls: type, data: st.DataObject) -> None:
    """``from_mapping``: an instance of ``cls`` or a ConfigError naming ``where``."""
    mapping = data.draw(st.one_of(_table(cls), _VALUES))
    try:
        result = from_mapping(cls, mapping, "fuzz-source")
    except ConfigError as err:
        event(f"refused: {type(err).__name__}")
        assert "fuzz-source" in str(err)
    else:
        event("accepted")
        assert isinstance(result, cls)


_OVERRIDE_KEYS = [*_fields(TaskConfig), "bogus"]


@given(
    overrides=st.dictionaries(
        st.sampled_from(_OVERRIDE_KEYS),
        st.one_of(_VALUES, *(_table(type(getattr(TaskConfig(), s))) for s in _TASK_SUBTABLES)),
        min_size=1,
        max_size=3,
    )
)
@example(overrides={"reward": "shaped"})
@example(overrides={"n_pursuers": "3"})
@example(overrides={"reward": {"bogus": 1}})
def test_task_overrides(overrides: dict[str, Any]) -> None:
    """``task_overrides``: a TaskConfig or a ConfigError naming one of the given keys."""
    try:
        result = task_overrides(TaskConfig(), overrides)
    except ConfigError as err:
        event(f"refused: {type(err).__name__}")
        assert any(key in str(err) for key in overrides), str(err)
    else:
        event("accepted")
        assert isinstance(result, TaskConfig)


# Scenario files: the shape {"scenarios": [{"target": [x, y, yaw], "pursuers": [...]}]}.
_COORDS = st.one_of(
    st.floats(min_value=-8, max_value=8, allow_nan=False),
    st.integers(-8, 8),
    _WEIRD_FLOATS,
    st.sampled_from([10**400, True, None, "1", [1.0]]),
)
_POSES = st.one_of(
    st.lists(_COORDS, min_size=3, max_size=3),
    st.lists(_COORDS, max_size=5),
    _COORDS,
)


@st.composite
def scenario_entries(draw: st.DrawFn) -> Any:
    """One scenario object: the paper's start, jittered, with up to two fields made wrong."""
    if draw(_RARE):
        return draw(_VALUES)
    base = paper_scenario(TaskConfig()).to_json()
    jitter = st.floats(-0.3, 0.3)
    entry: dict[str, Any] = {
        "target": [v + draw(jitter) for v in base["target"]],
        "pursuers": [[v + draw(jitter) for v in pose] for pose in base["pursuers"]],
    }
    if draw(st.booleans()):
        entry["endpoint"] = [v + draw(jitter) for v in base["endpoint"]]
    for _ in range(draw(st.integers(0, 2))):
        how = draw(st.sampled_from(["target", "pursuer", "coordinate", "endpoint", "drop", "add"]))
        if how == "target":
            entry["target"] = draw(_POSES)
        elif how == "endpoint":
            entry["endpoint"] = draw(st.one_of(st.lists(_COORDS, min_size=2, max_size=2), _POSES))
        elif how == "drop" and entry:
            del entry[draw(st.sampled_from(sorted(entry)))]
        elif how == "add":
            entry[draw(st.sampled_from(["extra", "pursuers"]))] = draw(_VALUES)
        elif isinstance(entry.get("pursuers"), list) and entry["pursuers"]:
            i = draw(st.integers(0, len(entry["pursuers"]) - 1))
            if how == "pursuer":
                entry["pursuers"][i] = draw(_POSES)
            elif isinstance(entry["pursuers"][i], list) and entry["pursuers"][i]:
                entry["pursuers"][i][draw(st.integers(0, len(entry["pursuers"][i]) - 1))] = draw(
                    _COORDS
                )
    return entry


def _json_text(value: Any) -> str:
    return json.dumps(value)  # NaN and Infinity: Python's json reads them back


@given(
    document=_RARE.flatmap(  # mostly the right outline, sometimes anything
        lambda rare: (
            _VALUES
            if rare
            else st.fixed_dictionaries(
                {"scenarios": st.lists(scenario_entries(), min_size=1, max_size=3)}
            )
        )
    ),
    encoding=_ENCODINGS,
    truncate=_RARE,
)
@example(
    document={"scenarios": [{"target": [10**400, 0, 0], "pursuers": [[0, 0, 0]] * 3}]},
    encoding="utf-8",
    truncate=False,
)
def test_load_scenarios(document: Any, encoding: str, truncate: bool) -> None:
    """``load_scenarios``: a list of Scenario or a ScenarioError naming the file."""
    text = _json_text(document)
    if truncate:
        text = text[: len(text) // 2]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scenarios.json"
        path.write_bytes(_encode(text, encoding))
        try:
            result = load_scenarios(path, TaskConfig())
        except ScenarioError as err:
            event(f"refused: {type(err).__name__}")
            assert str(path) in str(err)
        else:
            event("accepted")
            assert result and all(isinstance(s, Scenario) for s in result)


# CSV logs: a header of (mostly) the canonical columns and rows of (mostly) numbers.
_CSV_NUMBERS = st.one_of(
    st.floats(min_value=-5, max_value=5, allow_nan=False).map(repr),
    st.integers(-5, 5).map(str),
    st.sampled_from(["1_0", "nan", "NaN", "inf", "-Infinity", "1e300", "1e999", "", " ", "x"]),
    st.sampled_from(["1e6", "1e7", "3600", "3601", "١", "0x10", "1,5", '"2"']),
)
_NAMES = st.sampled_from(["target", "pursuer0", "pursuer1", "pursuer01", "Target", "", "p0"])


_GOOD_NUMBERS = st.one_of(
    st.floats(min_value=-5, max_value=5, allow_nan=False).map(repr), st.integers(-5, 5).map(str)
)


@st.composite
def csv_texts(draw: st.DrawFn) -> str:
    """A log whose header, row lengths, names, numbers and times may each be wrong."""
    header = list(COLUMNS)
    if draw(_RARE):
        header = draw(st.lists(st.sampled_from([*COLUMNS, "cmd_W", "z", ""]), max_size=8))
    elif draw(st.booleans()):
        header = draw(st.permutations(header))
    lines = [",".join(header)]
    times: dict[str, float] = {}
    names = draw(st.lists(st.sampled_from(["target", "pursuer0", "pursuer1"]), min_size=1))
    for _ in range(draw(st.integers(0, 8)) or 4):
        name = draw(st.sampled_from(names)) if not draw(_RARE) else draw(_NAMES)
        step = draw(st.sampled_from([0.1] * 6 + [0.05, 0.0, -0.1, 1e5]))
        start = draw(st.sampled_from([0.0] * 8 + [-1.0, 3599.99]))
        t = times[name] + step if name in times else start
        times[name] = t
        values = {c: draw(_GOOD_NUMBERS) for c in COLUMNS}
        values["t"] = repr(t)
        values["vehicle"] = name
        if draw(_RARE):  # one wrong field in this row
            values[draw(st.sampled_from(COLUMNS))] = draw(_CSV_NUMBERS)
        row = [values.get(c, "0") for c in header]
        if draw(_RARE):
            row = row[: draw(st.integers(0, len(row)))] or [*row, "extra"]
        lines.append(",".join(row))
    if draw(_RARE):
        lines.insert(draw(st.integers(1, len(lines))), draw(st.sampled_from(["", '"', "a\x00b"])))
    newline = draw(st.sampled_from(["\n", "\r\n"]))
    return newline.join(lines) + newline


@given(text=csv_texts(), encoding=_ENCODINGS)
@example(text="t,vehicle,x,y,yaw,cmd_v,cmd_w\n0,target,1_0,0,0,0,0\n0.1,target,0,0,0,0,0\n",
         encoding="utf-8")  # fmt: skip
@example(text="t,vehicle,x,y,yaw,cmd_v,cmd_w\n0,target,0,0,0,0,0\n1e300,target,0,0,0,0,0\n",
         encoding="utf-8")  # fmt: skip
def test_read_log(text: str, encoding: str) -> None:
    """``read_log``: a TrajectoryLog or a LogFormatError naming the file."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "log.csv"
        path.write_bytes(_encode(text, encoding))
        try:
            result = read_log(path)
        except LogFormatError as err:
            event(f"refused: {type(err).__name__}")
            assert str(err).startswith(str(path))
        else:
            event("accepted")
            assert isinstance(result, TrajectoryLog)


# Policy-only files: the shipped SAC policy with its JSON fields or its weights' bytes corrupted.
_SHIPPED = ("sac", "td3", "attn_sac")
_POLICY_KEYS = [
    "trained_on",
    "algorithm",
    "policy_options",
    "policy_kwargs",
    "weights_sha256",
    "observation_space",
    "action_space",
]
_NESTED = [  # (table, key) of values inside the JSON's objects
    ("policy_options", "net_arch"),
    ("policy_kwargs", "net_arch"),
    ("policy_kwargs", "use_sde"),
    ("policy_kwargs", "bogus"),
    ("observation_space", "shape"),
    ("observation_space", "dtype"),
    ("observation_space", "low"),
    ("action_space", "high"),
    ("trained_on", "n_pursuers"),
    ("trained_on", "observation"),
    ("format", ""),
]
_JSON_VALUES = st.one_of(
    _VALUES,
    st.sampled_from(
        [
            {"net_arch": [10**9]},
            {"net_arch": [10**400]},
            {"net_arch": ["a"]},
            {"net_arch": []},
            {"net_arch": [0]},
            {"net_arch": [8, 8]},
            {"shape": [24], "dtype": "float32", "low": [0.0], "high": [1.0]},
            {"shape": [-1], "dtype": "float32", "low": [], "high": []},
            {"shape": [6], "dtype": "object", "low": [0] * 6, "high": [1] * 6},
            {"shape": [6], "dtype": "float32", "low": [math.nan] * 6, "high": [1] * 6},
            {"shape": 6, "dtype": "bogus", "low": 0, "high": 1},
            {"net_arch": [256, 128], "use_sde": "yes"},
            {"net_arch": [256, 128], "bogus": 1},
        ]
    ),
)


@functools.cache
def _shipped_policy(name: str) -> tuple[bytes, dict[str, Any]]:
    weights = checkpoint_dir() / f"{name}.policy.pt"
    meta = json.loads(weights.with_name(f"{name}.policy.json").read_text())
    return weights.read_bytes(), meta


@given(
    name=st.sampled_from(_SHIPPED),
    changes=st.dictionaries(st.sampled_from(_POLICY_KEYS), _JSON_VALUES, max_size=2),
    deep=st.one_of(st.none(), st.tuples(st.sampled_from(_NESTED), _JSON_VALUES)),
    deletions=st.lists(st.sampled_from(_POLICY_KEYS), max_size=2),
    corruption=st.one_of(
        st.none(),
        st.tuples(
            st.sampled_from(["flip", "truncate", "append", "replace"]), st.integers(0, 10**6)
        ),
    ),
    fix_checksum=st.sampled_from([True, True, True, False]),
)
@example(
    name="sac",
    changes={"trained_on": {"a": 1}},
    deep=(("trained_on", "bogus"), {"a": 1}),
    deletions=[],
    corruption=None,
    fix_checksum=True,
)
@example(  # 1e300 as a float32 bound was cast to inf with only a RuntimeWarning
    name="sac",
    changes={},
    deep=(("action_space", "high"), [1e300] * 6),
    deletions=[],
    corruption=None,
    fix_checksum=True,
)
@example(name="attn_sac", changes={}, deep=None, deletions=[], corruption=None, fix_checksum=True)
@example(
    name="sac",
    changes={},
    deep=None,
    deletions=["policy_options"],
    corruption=None,
    fix_checksum=True,
)
@example(
    name="sac",
    changes={"policy_options": {"net_arch": ["a"]}},
    deep=None,
    deletions=[],
    corruption=None,
    fix_checksum=True,
)
@example(
    name="sac",
    changes={"policy_options": {"net_arch": [10**9]}},
    deep=None,
    deletions=[],
    corruption=None,
    fix_checksum=True,
)
@example(
    name="sac",
    changes={},
    deep=None,
    deletions=[],
    corruption=("truncate", 1000),
    fix_checksum=True,
)
def test_load_policy_file(
    name: str,
    changes: dict[str, Any],
    deep: tuple[tuple[str, str], Any] | None,
    deletions: list[str],
    corruption: tuple[str, int] | None,
    fix_checksum: bool,
) -> None:
    """``load_policy_file`` (and ``read_metadata``): a policy or a PolicyFileError naming a file."""
    data, meta = _shipped_policy(name)
    # Deep copies: the cached metadata and sampled_from's shared constants must stay intact, and
    # one constant drawn twice must not end up inside itself.
    changes, deep = copy.deepcopy(changes), copy.deepcopy(deep)
    meta = {**copy.deepcopy(meta), **changes}
    if deep is not None:
        (table, key), value = deep
        if isinstance(meta.get(table), dict):
            meta[table][key] = value
        else:
            meta[table] = value
    for key in deletions:
        meta.pop(key, None)
    if corruption is not None:
        how, at = corruption
        at %= len(data)
        if how == "flip":
            data = data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1 :]
        elif how == "truncate":
            data = data[:at]
        elif how == "append":
            data += b"\x00" * (at % 100 + 1)
        else:
            data = hashlib.sha256(str(at).encode()).digest() * (at % 32)  # deterministic noise
    if fix_checksum:  # past the checksum (and the signature), to reach torch.load and the rebuild
        meta["weights_sha256"] = hashlib.sha256(data).hexdigest()
    with tempfile.TemporaryDirectory() as folder:
        weights = Path(folder) / f"{name}.policy.pt"
        weights.write_bytes(data)
        if fix_checksum and isinstance(meta, dict):  # and past the signature
            # NaN, which JSON has not, cannot be signed: the loader refuses it unsigned too
            with contextlib.suppress(ValueError):
                meta = sign(weights, meta)
        weights.with_name(f"{name}.policy.json").write_text(json.dumps(meta))
        try:
            policy, loaded = load_policy_file(weights)
        except PolicyFileError as err:
            event(f"refused: {type(err).__name__}")
            assert folder in str(err)
        else:
            event("accepted")
            assert loaded["algorithm"] == meta["algorithm"]
            assert policy.predict(np.zeros(policy.observation_space.shape, np.float32))[0].shape


# Actions: arrays of every shape and dtype, non-finite values, lists of strings, ragged lists.
_ACTION_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**70), 2**70),
    st.sampled_from(["a", "1", None, True, b"x"]),
)
_ACTIONS = st.one_of(
    st.lists(st.floats(-2, 2), min_size=6, max_size=6).map(np.array),
    st.lists(_ACTION_VALUES, max_size=8),
    st.lists(st.lists(st.floats(-1, 1), max_size=3), max_size=3),
    st.integers(0, 3).flatmap(
        lambda n: st.lists(st.floats(-1, 1), min_size=n * 2, max_size=n * 2).map(
            lambda v: np.array(v, dtype=np.float32).reshape(-1, 2)
        )
    ),
    _ACTION_VALUES,
    st.sampled_from([np.zeros((3, 2)), np.zeros((1, 6)), np.zeros(6, dtype=np.complex64)]),
)


@functools.cache
def _env(env_id: str) -> gym.Env:
    env = gym.make(env_id)
    env.reset(seed=0)
    return env


def _check_step(env_id: str, action: Any) -> None:
    env = _env(env_id)
    try:
        _obs, _reward, terminated, truncated, _info = env.step(action)
    except ValueError as err:
        event(f"refused: {type(err).__name__}")
        assert "action" in str(err), str(err)
    else:
        event("accepted")
        if terminated or truncated:
            env.reset(seed=0)


@given(action=_ACTIONS)
@example(action=[[1.0, 0.0], [1.0]])  # ragged: numpy's own message named no action
@example(action=np.zeros(2))
@example(action=["a"] * 6)
def test_kinematic_step(action: Any) -> None:
    """The kinematic env's ``step``: steps, or a ValueError naming the action."""
    _check_step("siege_mj/SiegeKinematic-v0", action)


@pytest.mark.slow
@settings(max_examples=MUJOCO_EXAMPLES)
@given(action=_ACTIONS)
@example(action=[[1.0, 0.0], [1.0]])
def test_mujoco_step(action: Any) -> None:
    """The MuJoCo env's ``step``: steps, or a ValueError naming the action."""
    _check_step("siege_mj/Siege-v0", action)
