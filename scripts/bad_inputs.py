"""Run hundreds of bad or edge-case ``siege-mj`` invocations and classify what each one did.

Usage: ``python scripts/bad_inputs.py [--jobs N] [--only SUBSTRING] [--timeout S]``.

The inputs are written into a temporary folder (:func:`write_inputs`); each case is one subprocess
of ``python -m siege_mj.cli`` with a time limit. A case either is valid (it must exit 0) or names
the substrings its error must contain (the file, key, row or flag it is about). Each run is:

- ``ok``: exit 0 on a valid case;
- ``clean``: exit 2 with exactly one ``siege-mj CMD: error: ...`` line (argparse's usage lines may
  precede it) that contains every expected substring;
- ``traceback``: "Traceback" on stderr;
- ``vague``: exit 2 (or another failure) without the expected names;
- ``silent``: exit 0 on an invalid case, or a failed train that touched its ``--out`` folder;
- ``hang``: the time limit passed.

Prints the counts and the failing cases; exits 1 unless every case is ok or clean.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from siege_mj.files import sign

KINDS = ("ok", "clean", "traceback", "vague", "silent", "hang")
PY = sys.executable
ROOT = Path(__file__).resolve().parents[1]
CLI = (PY, "-m", "siege_mj.cli")


@dataclasses.dataclass(frozen=True)
class Case:
    """One invocation: ``argv`` after ``siege-mj`` (``{d}`` is the input folder)."""

    name: str
    argv: tuple[str, ...]
    expect: tuple[str, ...] | None  # substrings of the error; None: a valid input (exit 0)
    untouched: str | None = None  # a path (with {d}) that must not exist afterwards
    timeout_s: float = 60.0


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What one case did."""

    case: Case
    kind: str
    detail: str
    wall_s: float


# -- inputs ---------------------------------------------------------------------------------

LOG_HEADER = "t,vehicle,x,y,yaw,cmd_v,cmd_w"
# 12 time stamps of two vehicles (calibrate needs 10 rows per vehicle); data starts on line 2
LOG_ROWS = [
    row
    for k in range(12)
    for row in (
        f"{k / 10!r},pursuer0,{0.03 * k!r},0.0,0.0,0.3,0.0",
        f"{k / 10!r},target,{1.0 + 0.02 * k!r},0.0,{0.01 * k!r},0.2,0.1",
    )
]
LAST_LINE = f"line {len(LOG_ROWS) + 2}"  # a row appended to LOG_ROWS
SHORT_TASK = "[task]\nmax_steps = 5\n"  # MuJoCo episodes of 0.5 s keep the physics cases quick


def _log(rows: list[str], header: str = LOG_HEADER, newline: str = "\n") -> str:
    return newline.join([header, *rows]) + newline


def _replace_field(row: str, column: str, value: str) -> str:
    fields = row.split(",")
    fields[LOG_HEADER.split(",").index(column)] = value
    return ",".join(fields)


def _scenario(target: object = None, pursuers: object = None, endpoint: object = None) -> str:
    import json

    entry: dict[str, object] = {
        "target": [0.51, 0.48, 0.0] if target is None else target,
        "pursuers": (
            [[0.91, 1.0, 0.0], [-0.12, 0.52, 0.0], [0.0, 0.0, 0.0]]
            if pursuers is None
            else pursuers
        ),
    }
    if endpoint is not None:
        entry["endpoint"] = endpoint
    return json.dumps({"scenarios": [entry]})


def _inputs() -> dict[str, str | bytes]:
    """File name -> content of every input file (text is written as UTF-8)."""
    files: dict[str, str | bytes] = {"short.toml": SHORT_TASK, "good_log.csv": _log(LOG_ROWS)}
    # CSV logs
    bad_values = {
        "x_1e300": ("x", "1e300"),
        "y_neg_1e300": ("y", "-1e300"),
        "x_2e6": ("x", "2e6"),
        "yaw_1e300": ("yaw", "1e300"),  # valid: any finite angle is one heading
        "cmd_v_1e300": ("cmd_v", "1e300"),
        "cmd_w_neg_1e300": ("cmd_w", "-1e300"),
        "x_underscore": ("x", "1_0"),
        "t_underscore": ("t", "0_5"),
        "x_nan": ("x", "nan"),
        "x_NaN": ("x", "NaN"),
        "y_inf": ("y", "inf"),
        "yaw_neg_infinity": ("yaw", "-Infinity"),
        "cmd_v_nan": ("cmd_v", "nan"),
        "x_empty": ("x", ""),
        "x_word": ("x", "abc"),
        "x_hex": ("x", "0x10"),
        "x_comma_decimal": ("x", "1;5"),
        "vehicle_bad_name": ("vehicle", "pursuer x"),
        "vehicle_empty": ("vehicle", ""),
        "t_negative": ("t", "-0.5"),
    }
    for name, (column, value) in bad_values.items():
        rows = list(LOG_ROWS)
        rows[2] = _replace_field(rows[2], column, value)
        files[f"log_{name}.csv"] = _log(rows)
    last_t = {"t_last_1e300": "1e300", "t_last_100000": "100000", "t_last_3601": "3601"}
    for name, value in last_t.items():
        rows = [*LOG_ROWS, f"{value},pursuer0,0.3,0.0,0.0,0.0,0.0"]
        files[f"log_{name}.csv"] = _log(rows)
    files["log_t_decreasing.csv"] = _log([*LOG_ROWS, "0.2,pursuer0,0,0,0,0,0"])
    files["log_t_duplicate.csv"] = _log([*LOG_ROWS, "1.1,pursuer0,0,0,0,0,0"])
    files["log_bom.csv"] = "\ufeff" + _log(LOG_ROWS)
    files["log_crlf.csv"] = _log(LOG_ROWS, newline="\r\n")
    files["log_bom_crlf.csv"] = "\ufeff" + _log(LOG_ROWS, newline="\r\n")
    files["log_spaces_header.csv"] = _log(LOG_ROWS, header=LOG_HEADER.replace(",", ", "))
    files["log_columns_reordered.csv"] = (
        "vehicle,t,x,y,yaw,cmd_v,cmd_w\n"
        + "\n".join(
            ",".join([r.split(",")[1], r.split(",")[0], *r.split(",")[2:]]) for r in LOG_ROWS
        )
        + "\n"
    )
    files["log_missing_column.csv"] = _log(
        [r.rsplit(",", 1)[0] for r in LOG_ROWS], header="t,vehicle,x,y,yaw,cmd_v"
    )
    files["log_extra_column.csv"] = _log([r + ",1" for r in LOG_ROWS], header=LOG_HEADER + ",z")
    files["log_duplicate_column.csv"] = _log([r + ",1" for r in LOG_ROWS], header=LOG_HEADER + ",x")
    files["log_empty.csv"] = ""
    files["log_header_only.csv"] = LOG_HEADER + "\n"
    files["log_no_header.csv"] = "\n".join(LOG_ROWS) + "\n"
    files["log_blank_inside.csv"] = _log([*LOG_ROWS[:2], "", *LOG_ROWS[2:]])
    files["log_trailing_blank.csv"] = _log(LOG_ROWS) + "\n\n"
    files["log_short_row.csv"] = _log([*LOG_ROWS, "1.5,pursuer0,0.3"])
    files["log_long_row.csv"] = _log([*LOG_ROWS, "1.5,pursuer0,0.3,0,0,0,0,0"])
    files["log_latin1.csv"] = _log(LOG_ROWS).replace("target", "tärget").encode("latin-1")
    files["log_utf16.csv"] = _log(LOG_ROWS).encode("utf-16")
    files["log_binary.csv"] = bytes(range(256))
    files["log_unclosed_quote.csv"] = _log([*LOG_ROWS, '1.5,"pursuer0,0,0,0,0,0'])
    files["log_one_row.csv"] = _log(LOG_ROWS[:2])
    files["log_overlapping.csv"] = _log(
        [
            "0.0,pursuer0,0.0,0.0,0.0,0.0,0.0",
            "0.0,target,0.02,0.0,0.0,0.0,0.0",
            "0.5,pursuer0,0.0,0.0,0.0,0.0,0.0",
            "0.5,target,0.02,0.0,0.0,0.0,0.0",
        ]
    )
    files["log_same_spot.csv"] = _log(
        [
            "0.0,pursuer0,0.0,0.0,0.0,0.0,0.0",
            "0.0,target,0.0,0.0,0.0,0.0,0.0",
            "0.5,pursuer0,0.0,0.0,0.0,0.0,0.0",
            "0.5,target,0.0,0.0,0.0,0.0,0.0",
        ]
    )
    files["log_30hz.csv"] = _log([f"{k / 30!r},pursuer0,0.0,0.0,0.0,0.3,0.2" for k in range(10)])

    # Physics parameter files ([physics] and [vehicle])
    for key, value in PHYSICS_BAD.items():
        files[f"phys_{_slug(key, value)}.toml"] = f"[physics]\n{key} = {value}\n"
    for key, value in PHYSICS_GOOD.items():
        files[f"physgood_{_slug(key, value)}.toml"] = f"[physics]\n{key} = {value}\n"
    for key, value in VEHICLE_BAD.items():
        files[f"veh_{_slug(key, value)}.toml"] = f"[vehicle]\n{key} = {value}\n"
    files["phys_unknown_table.toml"] = "[phisics]\nwheel_friction = 1.0\n"
    files["phys_unknown_key.toml"] = "[physics]\nwheel_frction = 1.0\n"
    files["phys_syntax.toml"] = "[physics\nwheel_friction = 1.0\n"
    files["phys_physics_not_table.toml"] = "physics = 3\n"
    files["phys_empty.toml"] = ""
    # Task configs ([task])
    for key, value in TASK_BAD.items():
        files[f"task_{_slug(key, value)}.toml"] = _task_toml(key, value)
    for key, value in TASK_GOOD.items():
        short = "max_steps = 20\n"  # before a sub-table, or it would join it
        text = f"[task]\n{short}" + _task_toml(key, value) if "." in key else None
        files[f"taskgood_{_slug(key, value)}.toml"] = text or _task_toml(key, value) + short
    files["task_unknown_table.toml"] = "[tsk]\nmax_steps = 3\n"
    files["task_unknown_key.toml"] = "[task]\nmax_step = 3\n"
    files["task_reward_string.toml"] = '[task]\nreward = "shaped"\n'
    files["task_reward_bogus.toml"] = "[task.reward]\nbogus = 1\n"
    files["task_capture_list.toml"] = "[task]\ncapture = [1, 2]\n"
    # Train configs ([train]); each must fail before the run folder is made
    for key, value in TRAIN_BAD.items():
        files[f"train_{_slug(key, value)}.toml"] = f'[train]\nalgo = "sac"\n{key} = {value}\n'
    for key, value in TEAM_TRAIN_BAD.items():
        files[f"team_{_slug(key, value)}.toml"] = f'[train]\nalgo = "team_ppo"\n{key} = {value}\n'
    files["train_wrong_algo.toml"] = '[train]\nalgo = "td3"\n'
    files["train_unknown_key.toml"] = '[train]\nalgo = "sac"\ngama = 0.9\n'
    files["train_unknown_table.toml"] = '[trian]\nalgo = "sac"\n'
    files["train_bad_task.toml"] = '[train]\nalgo = "sac"\n[task]\nmax_steps = 1.5\n'
    # Encodings of TOML and JSON
    comment = "# café, 0.5 m/s\n"
    for stem, text in (("task", comment + SHORT_TASK), ("phys", comment + "[physics]\n")):
        files[f"{stem}_latin1.toml"] = text.encode("latin-1")
        files[f"{stem}_utf16.toml"] = text.encode("utf-16")
        files[f"{stem}good_bom.toml"] = "\ufeff" + text
        files[f"{stem}good_crlf.toml"] = text.replace("\n", "\r\n")
        files[f"{stem}good_bom_crlf.toml"] = "\ufeff" + text.replace("\n", "\r\n")
    files["train_latin1.toml"] = ('# café\n[train]\nalgo = "sac"\n').encode("latin-1")
    files["train_utf16.toml"] = ('[train]\nalgo = "sac"\n').encode("utf-16")
    # Scenario files
    for name, text in SCENARIOS_BAD.items():
        files[f"scen_{name}.json"] = text
    for name, text in SCENARIOS_GOOD.items():
        files[f"scengood_{name}.json"] = text
    good = _scenario()
    files["scen_latin1.json"] = good.replace("}", ', "note": "café"}', 1).encode("latin-1")
    files["scen_utf16.json"] = good.encode("utf-16")
    files["scengood_bom.json"] = "\ufeff" + good
    files["scengood_crlf.json"] = good.replace(", ", ",\r\n")
    files["scen_n4.json"] = good  # 3 pursuers, read with a 4-pursuer config
    files["task_n4.toml"] = "[task]\nn_pursuers = 4\nmax_steps = 5\n"
    files["blocker"] = "a regular file where a folder should be\n"
    return files


def _slug(key: str, value: str) -> str:
    keep = "".join(c if c.isalnum() else "_" for c in f"{key}_{value}")
    return keep.strip("_")[:60]


def _task_toml(key: str, value: str) -> str:
    table, _, field = key.rpartition(".")
    return f"[task{'.' + table if table else ''}]\n{field} = {value}\n"


PHYSICS_BAD = {
    "wheel_friction": "1e300",
    "wheel_friction ": "-1.0",
    "wheel_friction  ": "nan",
    "wheel_friction   ": "inf",
    "wheel_friction    ": '"high"',
    "wheel_friction     ": "1000.0",
    "vehicle_mass_kg": "1e300",
    "vehicle_mass_kg ": "0.0",
    "vehicle_mass_kg  ": "0.01",
    "vehicle_mass_kg   ": "-inf",
    "vehicle_mass_kg    ": "5000.0",
    "timestep_s": "0.5",
    "timestep_s ": "1e300",
    "timestep_s  ": "1e-9",
    "timestep_s   ": "0",
    "timestep_s    ": "-0.005",
    "timestep_s     ": "0.03",
    "timestep_s      ": "nan",
    "actuation_latency_s": "1e300",
    "actuation_latency_s ": "-0.1",
    "actuation_latency_s  ": "2.0",
    "actuation_latency_s   ": "nan",
    "actuator_kv": "1e300",
    "actuator_kv ": "0.0",
    "actuator_kv  ": "-1",
    "wheel_torque_limit_nm": "1e300",
    "wheel_torque_limit_nm ": "0",
    "wheel_rolling_friction": "1e300",
    "wheel_rolling_friction ": "-1e-3",
    "wheel_torsional_friction_m": "1e300",
    "impratio": "0.5",
    "impratio ": "1e300",
    "impratio  ": "nan",
    "noslip_iterations": "-1",
    "noslip_iterations ": "1.5",
    "noslip_iterations  ": "1000000000",
    "integrator": '"bogus"',
    "integrator ": "3",
    "cone": '"square"',
}
# Keys with trailing spaces keep the dict's entries distinct; TOML ignores the spaces.
PHYSICS_GOOD = {
    "timestep_s": "0.01",
    "timestep_s ": "0.002",
    "wheel_friction": "0.1",
    "actuation_latency_s": "0.05",
    "vehicle_mass_kg": "0.8",
    "impratio": "10",
    "noslip_iterations": "5",
}
VEHICLE_BAD = {
    "chassis_length_m": "1e300",
    "chassis_width_m": "0",
    "wheel_radius_m": "-0.03",
    "wheel_radius_m ": "1e300",
    "track_m": "nan",
    "wheel_mass_kg": "1e300",
    "max_speed_mps": "1e300",
    "max_yaw_rate_radps": "1e300",
    "min_speed_mps": "1.0",
    "caster_radius_m": '"small"',
}
TASK_BAD = {
    "collision_distance_m": "-1",
    "collision_distance_m ": "nan",
    "collision_distance_m  ": "1e300",
    "too_far_distance_m": "nan",
    "too_far_distance_m ": "-2",
    "control_dt_s": "1e-9",
    "control_dt_s ": "0",
    "control_dt_s  ": "-0.1",
    "control_dt_s   ": "1e300",
    "control_dt_s    ": "nan",
    "control_dt_s     ": "0.0123",
    "max_steps": "1.5",
    "max_steps ": "0",
    "max_steps  ": "-3",
    "max_steps   ": '"300"',
    "max_steps    ": "1000000000000",
    "n_pursuers": "2",
    "n_pursuers ": "1.5",
    "n_pursuers  ": '"3"',
    "n_pursuers   ": "1000",
    "observation": '"bogus"',
    "scenarios": "3",
    "reward.capture_reward": "nan",
    "reward.capture_reward ": "inf",
    "reward.collision_penalty": "nan",
    "reward.time_penalty": "-inf",
    "reward.distance_weight": "nan",
    "reward.angle_weight": "1e300",
    "reward.shaping_gamma": "2.0",
    "reward.shaping_gamma ": "nan",
    "reward.kind": '"bogus"',
    "reward.angle_unit": '"grad"',
    "reward.collision_credit": '"shared"',
    "capture.d_min_m": "nan",
    "capture.d_max_m": "1e300",
    "capture.d_max_m ": "0.1",
    "capture.angle_tol_deg": "nan",
    "capture.angle_tol_deg ": "-1",
    "capture.angle_tol_deg  ": "400",
    "capture.hold_steps": "0",
    "capture.hold_steps ": "1.5",
    "evader.strategy": '"run"',
    "evader.cruise_speed_mps": "nan",
    "evader.evade_speed_mps": "0.6",
    "evader.detection_radius_m": "-1",
    "evader.detection_radius_m ": "nan",
    "evader.endpoint_distance_m": "0",
    "evader.endpoint_distance_m ": "nan",
    "evader.endpoint_distance_m  ": "0.05",
    "evader.endpoint_reached_m": "0",
    "evader.endpoint_reached_m ": "nan",
    "evader.heading_gain": "nan",
    "evader.goal_weight": "inf",
    "evader.max_yaw_rate_radps": "1e300",
    "randomization.wheel_friction": "[0.3, 1e300]",
    "randomization.wheel_friction ": '["a", "b"]',
    "randomization.wheel_friction  ": "[1.0]",
    "randomization.wheel_friction   ": "[1.2, 0.3]",
    "randomization.wheel_friction    ": "[nan, 1.0]",
    "randomization.wheel_friction     ": "0.5",
    "randomization.actuation_latency_s": "[0.0, 1e300]",
    "randomization.vehicle_mass_kg": "[0.4, 1e300]",
    "randomization.actuator_kv": "[0.05, 1e300]",
    "randomization.wheel_torque_limit_nm": "[0.07, 1e300]",
    "randomization.wheel_rolling_friction": "[1e-4, 1e300]",
    "randomization.position_noise_m": "nan",
    "randomization.position_noise_m ": "-1",
    "randomization.yaw_noise_rad": "1e300",
    "randomization.enabled": '"yes"',
}
TASK_GOOD = {
    "n_pursuers": "4",
    "n_pursuers ": "6",
    "reward.capture_reward": "50.0",
    "control_dt_s": "0.05",
    "collision_distance_m": "0.2",
    "reward.kind": '"shaped"',
    "evader.strategy": '"static"',
}
TRAIN_BAD = {
    "gamma": "2.0",
    "gamma ": "0",
    "gamma  ": "nan",
    "buffer_size": "0",
    "buffer_size ": "-1",
    "eval_every_steps": "-5",
    "eval_every_steps ": "0",
    "ent_coef": '"banana"',
    "ent_coef ": "-1.0",
    "ent_coef  ": "0",
    "ent_coef   ": '"auto_x"',
    "ent_coef    ": '"auto_-1"',
    "ent_coef     ": "nan",
    "eval_episodes": "0",
    "learning_rate": "-1",
    "learning_rate ": "nan",
    "learning_rate  ": "0",
    "net_arch": '["a", "b"]',
    "net_arch ": "[]",
    "net_arch  ": "[0, 64]",
    "net_arch   ": "[-1]",
    "net_arch    ": "[64.5]",
    "batch_size": "0",
    "tau": "2.0",
    "tau ": "0",
    "train_freq": "0",
    "gradient_steps": "0",
    "learning_starts": "-1",
    "policy_delay": "0",
    "action_noise_std": "-1",
    "action_noise_std ": "nan",
    "demo_transitions": "-1",
    "demo_shrink_speed_mps": "nan",
    "demo_action_noise_std": "-0.1",
    "bc_weight": "-1",
    "bc_weight ": "nan",
    "bc_pretrain_steps": "-1",
    "critic_warmup_steps": "-1",
    "pretrain_kinematic_steps": "-1",
    "curriculum_steps": "-1",
    "curriculum_start_d_max_m": "nan",
    "curriculum_start_angle_tol_deg": "-5",
    "eval_seed": "-1",
    "checkpoint_every_steps": "0",
    "torch_threads": "0",
    "n_envs": "0",
    "total_steps": "0",
    "backend": '"bullet"',
    "critic": '"big"',
    "actor_std_head": '"wide"',
    # round three: finite ranges (1e300 passed and training died on a NaN tensor)
    "ent_coef      ": "1e300",
    "ent_coef       ": '"auto_1e300"',
    "ent_coef        ": "100.5",
    "ent_coef         ": "1e400",
    "learning_rate    ": "1e300",
    "bc_weight  ": "1e300",
}
TEAM_TRAIN_BAD = {  # team_ppo's own keys, and what it refuses
    "team_sizes": "[2]",
    "team_sizes ": "[3, 9]",
    "team_sizes  ": '["3"]',
    "n_steps": "0",
    "n_epochs": "0",
    "gae_lambda": "1.5",
    "clip_range": "0",
    "log_std_init": "nan",
    "vf_warmup_steps": "-1",
    "ent_coef": '"auto"',
    "ent_coef ": "-0.1",
    "init_policy": '"missing.agent.pt"',
    "init_policy ": '"team_bc"',
    "init_policy  ": '"baselines/team_ppo.toml"',
    "demo_transitions": "100",
    "curriculum_steps": "100",
    "safety_keep_distance_m": "-0.1",
    "safety_keep_distance_m ": "0.2\nent_coef = 0.0",  # within the collision distance
    "safety_horizon_s": "0",
    "ent_coef  ": "1e300",
    "ent_coef   ": "101.0",
    "ent_coef    ": "inf",
    # [task] after the key: fixed starts hold one team size
    "team_sizes   ": '[3, 4]\nent_coef = 0.0\n[task]\nscenarios = "paper"',
}
HUGE = "1" + "0" * 400  # a 401-digit integer: JSON reads it, float() overflows
SCENARIOS_BAD = {
    "huge_int_target": _scenario(target=[f"@{HUGE}", 0.48, 0.0]),
    "huge_int_pursuer": _scenario(
        pursuers=[[f"@{HUGE}", 1.0, 0.0], [-0.12, 0.52, 0.0], [0.0, 0.0, 0.0]]
    ),
    "huge_int_endpoint": _scenario(endpoint=[f"@{HUGE}", 0.0]),
    "huge_float": _scenario(target=["@1e400", 0.48, 0.0]),
    "nan": _scenario(target=["@NaN", 0.48, 0.0]),
    "infinity": _scenario(pursuers=[["@-Infinity", 1.0, 0.0], [-0.12, 0.52, 0.0], [0, 0, 0]]),
    "far_1e300": _scenario(target=[1e300, 0.48, 0.0]),
    "far_2e6": _scenario(endpoint=[2e6, 0.0]),
    "string": _scenario(target=["0.51", 0.48, 0.0]),
    "bool": _scenario(target=[True, 0.48, 0.0]),
    "null": _scenario(target=None).replace("[0.51, 0.48, 0.0]", "null"),
    "target_short": _scenario(target=[0.51, 0.48]),
    "target_long": _scenario(target=[0.51, 0.48, 0.0, 1.0]),
    "target_dict": _scenario(target={"x": 0.5}),
    "target_nested": _scenario(target=[[0.51], 0.48, 0.0]),
    "pursuers_two": _scenario(pursuers=[[0.91, 1.0, 0.0], [-0.12, 0.52, 0.0]]),
    "pursuers_four": _scenario(
        pursuers=[[0.91, 1.0, 0.0], [-0.12, 0.52, 0.0], [0.0, 0.0, 0.0], [1.2, 0.0, 0.0]]
    ),
    "pursuers_dict": _scenario(pursuers={"a": 1}),
    "pursuers_flat": _scenario(pursuers=[0.91, 1.0, 0.0]),
    "pursuer_short": _scenario(pursuers=[[0.91, 1.0], [-0.12, 0.52, 0.0], [0.0, 0.0, 0.0]]),
    "overlapping_pursuers": _scenario(
        pursuers=[[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.91, 1.0, 0.0]]
    ),
    "pursuer_on_target": _scenario(pursuers=[[0.52, 0.48, 0.0], [-0.12, 0.52, 0.0], [0, 0, 0]]),
    "pursuer_too_far": _scenario(pursuers=[[5.0, 5.0, 0.0], [-0.12, 0.52, 0.0], [0, 0, 0]]),
    "endpoint_at_target": _scenario(endpoint=[0.51, 0.48]),
    "endpoint_near_target": _scenario(endpoint=[0.55, 0.48]),
    "endpoint_long": _scenario(endpoint=[1.0, 2.0, 3.0]),
    "unknown_field": _scenario().replace('"target"', '"goal": 1, "target"'),
    "missing_target": '{"scenarios": [{"pursuers": [[0.91, 1.0, 0.0]]}]}',
    "empty_list": '{"scenarios": []}',
    "not_list": '{"scenarios": 3}',
    "top_list": "[1, 2]",
    "entry_list": '{"scenarios": [[1, 2]]}',
    "syntax": '{"scenarios": [',
    "empty": "",
}
SCENARIOS_GOOD = {"paper": _scenario(), "endpoint": _scenario(endpoint=[3.0, 0.0])}


def write_inputs(d: Path) -> None:
    """Write every input file into ``d`` (``@`` marks a raw JSON number in scenario files)."""
    import re

    for name, content in _inputs().items():
        path = d / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            if name.endswith(".json"):
                content = re.sub(r'"@([^"]+)"', r"\1", content)
            path.write_bytes(content.encode("utf-8"))
    (d / "a_dir").mkdir()
    (d / "a_dir.csv").mkdir()
    (d / "a_dir.toml").mkdir()
    (d / "a_dir.json").mkdir()
    (d / "a_dir.mp4").mkdir()
    unreadable = d / "unreadable.csv"
    unreadable.write_text(_log(LOG_ROWS))
    unreadable.chmod(0)
    readonly = d / "readonly"
    readonly.mkdir()
    readonly.chmod(0o555)


# -- cases ----------------------------------------------------------------------------------

EVAL_K = ("eval", "traditional", "--episodes", "1", "--backend", "kinematic", "--no-progress")
EVAL_M = ("eval", "traditional", "--episodes", "1", "--backend", "mujoco", "--no-progress")
RENDER = ("render", "traditional", "--backend", "kinematic", "--max-frames", "2", "--hold", "0")
BENCH = ("bench", "--algos", "traditional", "--episodes", "1", "--backend", "kinematic")
BENCH += ("--no-video", "--no-progress")
GAP = ("gap", "traditional", "--episodes", "1", "--no-progress", "--scenarios", "paper")
GAP += ("--frictions", "1.0", "--latencies", "0")


def _key(spaced: str) -> str:
    return spaced.strip().rpartition(".")[2]


def cases() -> list[Case]:
    """Every case (names are unique)."""
    out: list[Case] = []

    def add(name: str, argv: tuple[str, ...], expect: tuple[str, ...] | None, **kw) -> None:
        out.append(Case(name, argv, expect, **kw))

    # File-system errors
    for flag in ("--params", "--config", "--scenarios"):
        add(f"fs eval {flag} dir", (*EVAL_K, flag, "{d}/a_dir.toml"), ("a_dir.toml", "directory"))
        add(f"fs eval {flag} missing", (*EVAL_K, flag, "{d}/nope.toml"), ("nope.toml",))
    add("fs replay csv dir", ("replay", "{d}/a_dir.csv", "--out", "{d}/o.csv"), ("a_dir.csv",))
    add("fs replay csv missing", ("replay", "{d}/nope.csv", "--out", "{d}/o.csv"), ("nope.csv",))
    add("fs replay params dir", ("replay", "{d}/good_log.csv", "--params", "{d}/a_dir.toml",
        "--out", "{d}/o.csv"), ("a_dir.toml",))  # fmt: skip
    add("fs calibrate log dir", ("calibrate", "{d}/a_dir.csv", "--out", "{d}/f.toml"), ("a_dir",))
    add("fs calibrate initial dir", ("calibrate", "{d}/good_log.csv", "--initial",
        "{d}/a_dir.toml", "--out", "{d}/f.toml"), ("a_dir.toml",))  # fmt: skip
    if os.geteuid() != 0:  # root reads mode-000 files and writes read-only folders
        add("fs replay unreadable", ("replay", "{d}/unreadable.csv", "--out", "{d}/o.csv"),
            ("unreadable.csv", "Permission denied"))  # fmt: skip
        add("fs replay out readonly", ("replay", "{d}/good_log.csv", "--out",
            "{d}/readonly/o.csv"), ("readonly", "Permission denied"))  # fmt: skip
        add("fs eval json readonly", (*EVAL_K, "--json", "{d}/readonly/r.json"), ("readonly",))
    add("fs replay out dir", ("replay", "{d}/good_log.csv", "--out", "{d}/a_dir"), ("a_dir",))
    add("fs replay out under file", ("replay", "{d}/good_log.csv", "--out", "{d}/blocker/o.csv"),
        ("blocker",))  # fmt: skip
    add("fs eval json dir", (*EVAL_K, "--json", "{d}/a_dir"), ("a_dir", "directory"))
    add("fs eval json under file", (*EVAL_K, "--json", "{d}/blocker/r.json"), ("blocker",))
    add("fs render out dir", (*RENDER, "--out", "{d}/a_dir.mp4"), ("a_dir.mp4",))
    add("fs render out under file", (*RENDER, "--out", "{d}/blocker/v.mp4"), ("blocker",))
    add("fs render still under file", (*RENDER, "--out", "{d}/v1.mp4", "--still",
        "{d}/blocker/s.png"), ("blocker",))  # fmt: skip
    add("fs calibrate out dir", ("calibrate", "{d}/good_log.csv", "--out", "{d}/a_dir"),
        ("a_dir",))  # fmt: skip
    add("fs calibrate out under file", ("calibrate", "{d}/good_log.csv", "--out",
        "{d}/blocker/f.toml"), ("blocker",))  # fmt: skip
    add("fs gap out file", (*GAP, "--out", "{d}/blocker"), ("blocker",))
    add("fs gap out under file", (*GAP, "--out", "{d}/blocker/g"), ("blocker",))
    add("fs bench out file", (*BENCH, "--out", "{d}/blocker"), ("blocker",))
    add("fs train out file", ("train", "sac", "--steps", "1", "--no-progress", "--out",
        "{d}/blocker"), ("blocker",))  # fmt: skip
    # Outputs that should just work
    add("ok replay nested out", ("replay", "{d}/good_log.csv", "--backend", "kinematic", "--out",
        "{d}/new/deeper/o.csv"), None)  # fmt: skip
    add("ok eval nested json", (*EVAL_K, "--json", "{d}/new2/x/r.json"), None)
    add("ok render nested out", (*RENDER, "--out", "{d}/new3/a/v.mp4"), None)

    # Physics values: eval in MuJoCo, replay, calibrate's --initial, gap's --params
    for key, value in PHYSICS_BAD.items():
        f = f"phys_{_slug(key, value)}.toml"
        add(f"physics eval {f}", (*EVAL_M, "--config", "{d}/short.toml", "--params", f"{{d}}/{f}"),
            (f, key.strip()))  # fmt: skip
    for key in ("wheel_friction", "vehicle_mass_kg", "timestep_s ", "actuation_latency_s"):
        f = f"phys_{_slug(key, PHYSICS_BAD[key])}.toml"
        add(f"physics replay {f}", ("replay", "{d}/good_log.csv", "--params", f"{{d}}/{f}",
            "--out", "{d}/o.csv"), (f, key.strip()))  # fmt: skip
        add(f"physics calibrate {f}", ("calibrate", "{d}/good_log.csv", "--initial", f"{{d}}/{f}",
            "--out", "{d}/fit.toml"), (f, key.strip()))  # fmt: skip
        add(f"physics gap {f}", (*GAP, "--params", f"{{d}}/{f}", "--out", "{d}/gap"),
            (f, key.strip()))  # fmt: skip
        add(f"physics train {f}", ("train", "sac", "--steps", "1", "--params", f"{{d}}/{f}",
            "--out", "{d}/run_p"), (f, key.strip()), untouched="{d}/run_p")  # fmt: skip
    for key, value in PHYSICS_GOOD.items():
        f = f"physgood_{_slug(key, value)}.toml"
        add(f"physics ok {f}", (*EVAL_M, "--config", "{d}/short.toml", "--params", f"{{d}}/{f}"),
            None)  # fmt: skip
    for key, value in VEHICLE_BAD.items():
        f = f"veh_{_slug(key, value)}.toml"
        add(f"vehicle eval {f}", (*EVAL_M, "--config", "{d}/short.toml", "--params", f"{{d}}/{f}"),
            (f, key.strip()))  # fmt: skip
    for f, what in (("phys_unknown_table.toml", "phisics"), ("phys_unknown_key.toml",
                    "wheel_frction"), ("phys_syntax.toml", "invalid TOML"),
                    ("phys_physics_not_table.toml", "physics")):  # fmt: skip
        add(f"physics eval {f}", (*EVAL_K, "--params", f"{{d}}/{f}"), (f, what))
    add("physics ok empty file", (*EVAL_K, "--params", "{d}/phys_empty.toml"), None)
    for value, what in (("1e300", "frictions"), ("-1", "frictions"), ("nan", "frictions"),
                        ("abc", "frictions"), ("", "frictions"), (",", "frictions"),
                        ("100", "frictions")):  # fmt: skip
        add(f"gap --frictions {value!r}", (*GAP[:7], "--latencies", "0", "--frictions", value,
            "--out", "{d}/gap"), (what,))  # fmt: skip
    for value in ("1e300", "5", "-0.1", "nan", "x"):
        add(f"gap --latencies {value!r}", (*GAP[:7], "--frictions", "1", "--latencies", value,
            "--out", "{d}/gap"), ("latencies",))  # fmt: skip

    # CSV logs, replayed (kinematic unless the case needs contacts) and calibrated
    csv_bad = {
        "x_1e300": ("line 4", "x"),
        "y_neg_1e300": ("line 4", "y"),
        "x_2e6": ("line 4", "x"),
        "cmd_v_1e300": ("line 4", "cmd_v"),
        "cmd_w_neg_1e300": ("line 4", "cmd_w"),
        "x_underscore": ("line 4", "x"),
        "t_underscore": ("line 4", "'t'"),
        "x_nan": ("line 4", "x"),
        "x_NaN": ("line 4", "x"),
        "y_inf": ("line 4", "y"),
        "yaw_neg_infinity": ("line 4", "yaw"),
        "cmd_v_nan": ("line 4", "cmd_v"),
        "x_empty": ("line 4", "x"),
        "x_word": ("line 4", "x"),
        "x_hex": ("line 4", "x"),
        "x_comma_decimal": ("line 4", "x"),
        "vehicle_bad_name": ("line 4", "vehicle"),
        "vehicle_empty": ("line 4", "vehicle"),
        "t_negative": ("line 4", "'t'"),
        "t_last_1e300": (LAST_LINE, "'t'"),
        "t_last_100000": (LAST_LINE, "'t'"),
        "t_last_3601": (LAST_LINE, "'t'"),
        "t_decreasing": (LAST_LINE, "'t'"),
        "t_duplicate": (LAST_LINE, "'t'"),
        "missing_column": ("line 1", "cmd_w"),
        "extra_column": ("line 1", "z"),
        "duplicate_column": ("line 1", "x"),
        "empty": ("empty",),
        "header_only": ("no data rows",),
        "no_header": ("line 1", "header"),
        "blank_inside": ("line 4", "blank"),
        "short_row": (LAST_LINE, "fields"),
        "long_row": (LAST_LINE, "fields"),
        "latin1": ("UTF-8",),
        "utf16": ("UTF-8",),
        "binary": ("UTF-8",),
        "unclosed_quote": ("log_unclosed_quote.csv",),
    }
    for name, expect in csv_bad.items():
        f = f"log_{name}.csv"
        add(f"csv replay {f}", ("replay", f"{{d}}/{f}", "--backend", "kinematic", "--out",
            "{d}/o.csv"), (f, *expect))  # fmt: skip
    for name in ("x_1e300", "t_last_1e300", "t_last_100000", "x_underscore", "x_nan"):
        f = f"log_{name}.csv"
        add(f"csv replay mujoco {f}", ("replay", f"{{d}}/{f}", "--out", "{d}/o.csv"),
            (f, *csv_bad[name]))  # fmt: skip
        add(f"csv calibrate {f}", ("calibrate", f"{{d}}/{f}", "--out", "{d}/fit.toml"),
            (f, *csv_bad[name]))  # fmt: skip
    add("csv calibrate one row", ("calibrate", "{d}/log_one_row.csv", "--out", "{d}/fit.toml"),
        ("log_one_row.csv", "row"))  # fmt: skip
    add("csv calibrate bad param", ("calibrate", "{d}/good_log.csv", "--params", "bogus",
        "--out", "{d}/fit.toml"), ("bogus",))  # fmt: skip
    add("csv calibrate empty params", ("calibrate", "{d}/good_log.csv", "--params", ",",
        "--out", "{d}/fit.toml"), ("--params",))  # fmt: skip
    for name in ("overlapping", "same_spot"):
        f = f"log_{name}.csv"
        add(f"csv replay mujoco {f}", ("replay", f"{{d}}/{f}", "--out", "{d}/o.csv"),
            (f, "apart"))  # fmt: skip
    for name in ("bom", "crlf", "bom_crlf", "spaces_header", "columns_reordered",
                 "trailing_blank", "30hz", "yaw_1e300"):  # fmt: skip
        f = f"log_{name}.csv"
        add(f"csv ok replay {f}", ("replay", f"{{d}}/{f}", "--backend", "kinematic", "--out",
            "{d}/o.csv"), None)  # fmt: skip
    add("csv ok replay mujoco", ("replay", "{d}/log_bom_crlf.csv", "--out", "{d}/o.csv"), None)

    # Scenario files
    scen_expect = {
        "huge_int_target": "target",
        "huge_int_pursuer": "pursuers[0]",
        "huge_int_endpoint": "endpoint",
        "huge_float": "target",
        "nan": "target",
        "infinity": "pursuers[0]",
        "far_1e300": "target",
        "far_2e6": "endpoint",
        "string": "target",
        "bool": "target",
        "null": "target",
        "target_short": "target",
        "target_long": "target",
        "target_dict": "target",
        "target_nested": "target",
        "pursuers_two": "pursuers",
        "pursuers_four": "pursuers",
        "pursuers_dict": "pursuers",
        "pursuers_flat": "pursuers[0]",
        "pursuer_short": "pursuers[0]",
        "overlapping_pursuers": "pursuers[0]",
        "pursuer_on_target": "pursuers[0]",
        "pursuer_too_far": "pursuers[0]",
        "endpoint_at_target": "endpoint",
        "endpoint_near_target": "endpoint",
        "endpoint_long": "endpoint",
        "unknown_field": "goal",
        "missing_target": "target",
        "empty_list": "scenarios",
        "not_list": "scenarios",
        "top_list": "scenarios",
        "entry_list": "scenarios[0]",
        "syntax": "invalid JSON",
        "empty": "invalid JSON",
    }
    for name, what in scen_expect.items():
        f = f"scen_{name}.json"
        index = () if what in ("invalid JSON", "scenarios") else ("scenarios[0]",)
        add(f"scenario eval {f}", (*EVAL_K, "--scenarios", f"{{d}}/{f}"), (f, *index, what))
    for f in ("scen_huge_int_target.json", "scen_overlapping_pursuers.json",
              "scen_endpoint_at_target.json"):  # fmt: skip
        add(f"scenario bench {f}", (*BENCH, "--scenarios", f"{{d}}/{f}", "--out", "{d}/b"), (f,))
        add(f"scenario render {f}", (*RENDER, "--scenarios", f"{{d}}/{f}", "--out", "{d}/v.mp4"),
            (f,))  # fmt: skip
    add("scenario wrong n", (*EVAL_K, "--scenarios", "{d}/scen_n4.json", "--config",
        "{d}/task_n4.toml"), ("scen_n4.json", "scenarios[0]", "pursuers"))  # fmt: skip
    for f, what in (("scen_latin1.json", "UTF-8"), ("scen_utf16.json", "UTF-8")):
        add(f"scenario eval {f}", (*EVAL_K, "--scenarios", f"{{d}}/{f}"), (f, what))
    for f in ("scengood_paper.json", "scengood_endpoint.json", "scengood_bom.json",
              "scengood_crlf.json"):  # fmt: skip
        add(f"scenario ok {f}", (*EVAL_K, "--scenarios", f"{{d}}/{f}"), None)
    add("scenario ok mujoco", (*EVAL_M, "--config", "{d}/short.toml", "--scenarios",
        "{d}/scengood_bom.json"), None)  # fmt: skip
    add("scenario builtin bogus", (*EVAL_K, "--scenarios", "bogus"), ("bogus",))

    # TOML / JSON encodings
    for stem, flag in (("task", "--config"), ("phys", "--params")):
        for enc in ("latin1", "utf16"):
            f = f"{stem}_{enc}.toml"
            add(f"encoding eval {f}", (*EVAL_K, flag, f"{{d}}/{f}"), (f, "UTF-8"))
        for enc in ("bom", "crlf", "bom_crlf"):
            add(f"encoding ok {stem} {enc}", (*EVAL_K, flag, f"{{d}}/{stem}good_{enc}.toml"), None)
    for enc in ("latin1", "utf16"):
        f = f"train_{enc}.toml"
        add(f"encoding train {f}", ("train", "sac", "--steps", "1", "--config", f"{{d}}/{f}",
            "--out", "{d}/run_e"), (f, "UTF-8"), untouched="{d}/run_e")  # fmt: skip

    # Task values
    for key, value in TASK_BAD.items():
        f = f"task_{_slug(key, value)}.toml"
        add(f"task eval {f}", (*EVAL_K, "--config", f"{{d}}/{f}"), (f, _key(key)))
    for f, what in (("task_unknown_table.toml", "tsk"), ("task_unknown_key.toml", "max_step"),
                    ("task_reward_string.toml", "reward"), ("task_reward_bogus.toml", "bogus"),
                    ("task_capture_list.toml", "capture")):  # fmt: skip
        add(f"task eval {f}", (*EVAL_K, "--config", f"{{d}}/{f}"), (f, what))
    for key, value in TASK_GOOD.items():
        f = f"taskgood_{_slug(key, value)}.toml"
        add(f"task ok {f}", (*EVAL_K, "--config", f"{{d}}/{f}"), None)
    add("task ok n4 mujoco", (*EVAL_M, "--config", "{d}/task_n4.toml"), None)
    for scen in ("random", "paper", "wide"):
        add(f"task n10 {scen}", (*EVAL_K, "--config", "{d}/task_n10.toml", "--scenarios", scen),
            ("n_pursuers",))  # fmt: skip
    for f in ("task_control_dt_s_1e_9.toml", "task_max_steps_1_5.toml"):
        add(f"task bench {f}", (*BENCH, "--config", f"{{d}}/{f}", "--out", "{d}/b"), (f,))
        add(f"task render {f}", (*RENDER, "--config", f"{{d}}/{f}", "--out", "{d}/v.mp4"), (f,))

    # Train values: each must fail on loading, before the run folder exists
    for key, value in TRAIN_BAD.items():
        f = f"train_{_slug(key, value)}.toml"
        add(f"train {f}", ("train", "sac", "--steps", "1", "--config", f"{{d}}/{f}", "--out",
            "{d}/run_t"), (f, key.strip()), untouched="{d}/run_t")  # fmt: skip
    for key, value in TEAM_TRAIN_BAD.items():
        f = f"team_{_slug(key, value)}.toml"
        add(f"train {f}", ("train", "team_ppo", "--steps", "1", "--config", f"{{d}}/{f}", "--out",
            "{d}/run_t"), (f, key.strip()) if "init_policy" not in key else ("init_policy",),
            untouched="{d}/run_t")  # fmt: skip
    for f, what in (
        ("train_wrong_algo.toml", "td3"),
        ("train_unknown_key.toml", "gama"),
        ("train_unknown_table.toml", "trian"),
        ("train_bad_task.toml", "max_steps"),
    ):
        add(f"train {f}", ("train", "sac", "--steps", "1", "--config", f"{{d}}/{f}", "--out",
            "{d}/run_t"), (f, what), untouched="{d}/run_t")  # fmt: skip
    add("train bogus algo", ("train", "bogus", "--steps", "1", "--out", "{d}/run_t"), ("bogus",),
        untouched="{d}/run_t")  # fmt: skip
    add("train --steps 0", ("train", "sac", "--steps", "0", "--out", "{d}/run_t"), ("--steps",),
        untouched="{d}/run_t")  # fmt: skip
    add("train --seed -5", ("train", "sac", "--steps", "1", "--seed", "-5", "--out",
        "{d}/run_t"), ("--seed",), untouched="{d}/run_t")  # fmt: skip

    # CLI flags
    for cmd, base in (("eval", EVAL_K), ("bench", (*BENCH, "--out", "{d}/b")),
                      ("render", (*RENDER, "--out", "{d}/v.mp4")),
                      ("gap", (*GAP, "--out", "{d}/gap"))):  # fmt: skip
        for value in ("-5", "abc", "1.5", "nan"):
            add(f"flag {cmd} --seed {value}", (*base, "--seed", value), ("--seed",))
    for cmd, base in (
        ("eval", EVAL_K[:2] + EVAL_K[4:]),
        ("bench", (*BENCH[:3], *BENCH[5:], "--out", "{d}/b")),
        ("gap", (*GAP[:2], *GAP[4:], "--out", "{d}/gap")),
    ):
        for value in ("0", "-1", "abc", "1e3"):
            add(f"flag {cmd} --episodes {value}", (*base, "--episodes", value), ("--episodes",))
    for value in ("nan", "inf", "0", "-1", "abc", "1e300"):
        add(f"flag render --fps {value}", (*RENDER, "--out", "{d}/v.mp4", "--fps", value),
            ("--fps",))  # fmt: skip
    for value in ("-5", "nan", "inf", "abc", "1e300"):
        add(f"flag render --hold {value}", (*RENDER, "--out", "{d}/v.mp4", "--hold", value),
            ("--hold",))  # fmt: skip
    for flag in ("--size", "--tile-size"):
        for value in ("0x0", "1x1", "481x360", "-2x2", "abc", "480", "480x360x2", "100000x100000"):
            add(f"flag render {flag} {value}", (*RENDER, "--out", "{d}/v.mp4", flag, value),
                (flag,))  # fmt: skip
    for value in ("0", "-1", "abc"):
        add(f"flag render --max-frames {value}", (*RENDER[:4], "--max-frames", value, "--out",
            "{d}/v.mp4"), ("--max-frames",))  # fmt: skip
        add(f"flag demo --max-frames {value}", ("demo", "--max-frames", value, "--out",
            "{d}/demo"), ("--max-frames",))  # fmt: skip
    add("flag demo --episodes -1", ("demo", "--episodes", "-1", "--out", "{d}/demo"),
        ("--episodes",))  # fmt: skip
    for value in ("a.txt", "a", "a.png", "a.MP4x"):
        add(f"flag render --out {value}", (*RENDER, "--out", f"{{d}}/{value}"), ("--out", value))
    add("flag render --still a.txt", (*RENDER, "--out", "{d}/v2.mp4", "--still", "{d}/s.txt"),
        ("--still",))  # fmt: skip
    add("flag render bogus policy", ("render", "bogus", "--backend", "kinematic", "--max-frames",
        "2", "--out", "{d}/v.mp4"), ("bogus",))  # fmt: skip
    add("flag eval bogus policy", ("eval", "bogus", "--episodes", "1"), ("bogus",))
    add("flag bench bogus algo", (*BENCH[:1], "--algos", "bogus", *BENCH[3:], "--out", "{d}/b"),
        ("bogus",))  # fmt: skip
    add("flag bench --gap-episodes 0", (*BENCH, "--gap", "--gap-episodes", "0", "--out",
        "{d}/b"), ("--gap-episodes",))  # fmt: skip
    add("flag eval --backend bullet", (*EVAL_K[:4], "--backend", "bullet"), ("--backend",))
    add("flag replay --backend bullet", ("replay", "{d}/good_log.csv", "--backend", "bullet",
        "--out", "{d}/o.csv"), ("--backend",))  # fmt: skip
    add("flag calibrate kinematic", ("calibrate", "{d}/good_log.csv", "--backend", "kinematic",
        "--out", "{d}/fit.toml"), ("--backend",))  # fmt: skip
    for flag in ("--worlds", "--threads"):
        for value in ("0", "-1", "abc", "1.5"):
            add(f"flag eval {flag} {value}", (*EVAL_K, flag, value), (flag,))
    add("ok eval batched worlds", (*EVAL_K[:3], "3", *EVAL_K[4:], "--worlds", "2", "--threads",
        "1"), None)  # fmt: skip
    add("flag perf --only bogus", ("perf", "--only", "bogus"), ("--only", "bogus"))
    for value in ("0", "abc"):
        add(f"flag perf --repeats {value}", ("perf", "--repeats", value), ("--repeats",))
    # Calibration by multiple shooting and its excitation logs (issue 14)
    for value in ("0", "-1", "abc", "nan", "100"):
        add(f"flag calibrate --horizon-s {value}", ("calibrate", "{d}/good_log.csv",
            "--horizon-s", value, "--out", "{d}/fit.toml"), ("--horizon-s",))  # fmt: skip
    for flag, value in (
        ("--duration-s", "0"),
        ("--duration-s", "1e9"),
        ("--rate-hz", "abc"),
        ("--rate-hz", "1000"),
        ("--space-m", "-1"),
        ("--space-m", "0.01"),
    ):
        add(f"flag excite {flag} {value}", ("excite", "--params", "wheel_friction", flag, value,
            "--out", "{d}/cmds.csv"), (flag,))  # fmt: skip
    add("flag excite unknown param", ("excite", "--params", "wheel_grip", "--out",
        "{d}/cmds.csv"), ("wheel_grip",))  # fmt: skip
    add("fs excite out dir", ("excite", "--params", "wheel_friction", "--out", "{d}/a_dir"),
        ("a_dir",))  # fmt: skip
    add("ok excite", ("excite", "--params", "wheel_friction", "--out", "{d}/cmds.csv"), None)
    # Sweeps and their seed aggregate (issue 16): every problem is found before Ray starts
    for name, expect in (
        ("sweep_typo.toml", ("seedz",)),
        ("sweep_algo.toml", ("ppo9",)),
        ("sweep_no_row.toml", ("[[row]]",)),
        ("sweep_bad_value.toml", ("tau",)),
        ("sweep_grid_key.toml", ("gamma",)),
        ("sweep_broken.toml", ("sweep_broken.toml", "invalid TOML")),
    ):
        add(f"sweep file {name}", ("sweep", f"{{d}}/{name}", "--out", "{d}/sw"), expect)
    add("fs sweep missing", ("sweep", "{d}/nope.toml"), ("nope.toml",))
    add("fs sweep file dir", ("sweep", "{d}/a_dir.toml"), ("a_dir.toml",))
    add("sweep resume nothing", ("sweep", "{d}/sweep_ok.toml", "--out", "{d}/sw_none",
        "--resume"), ("--resume", "sw_none"))  # fmt: skip
    add("sweep address refused", ("sweep", "{d}/sweep_ok.toml", "--address", "127.0.0.1:1",
        "--out", "{d}/sw_addr"), ("127.0.0.1:1",))  # fmt: skip
    add("sweep address malformed", ("sweep", "{d}/sweep_ok.toml", "--address", "nonsense",
        "--out", "{d}/sw_addr"), ("nonsense",))  # fmt: skip
    add("fs bench runs missing", ("bench", "--runs", "{d}/nope_dir"), ("nope_dir",))
    add("bench runs empty", ("bench", "--runs", "{d}/a_dir"), ("a_dir", "no finished trial"))
    add("bench runs broken result", ("bench", "--runs", "{d}/runs_broken"), ("result.json",))
    add("bench runs with algos", ("bench", "--runs", "{d}/a_dir", "--algos", "traditional"),
        ("--algos",))  # fmt: skip
    # The shared per-agent actor (issue 15): any team size; a damaged file is refused by name
    add("ok eval team_bc n5", ("eval", "team_bc", "--episodes", "1", "--backend", "kinematic",
        "--no-progress", "--config", "{d}/task_n5.toml"), None)  # fmt: skip
    add("agent file bad checksum", ("eval", "{d}/bad.agent.pt", "--episodes", "1", "--backend",
        "kinematic"), ("bad.agent.pt", "checksum"))  # fmt: skip
    add("agent file no json", ("eval", "{d}/lonely.agent.pt", "--episodes", "1", "--backend",
        "kinematic"), ("lonely.agent.json",))  # fmt: skip
    add("agent file bad safety layer", ("eval", "{d}/unsafe.agent.pt", "--episodes", "1",
        "--backend", "kinematic"), ("unsafe.agent.json", "horizon_s"))  # fmt: skip
    add("ok render mp4 upper", (*RENDER, "--out", "{d}/V.MP4"), None)
    add("ok eval seed large", (*EVAL_K, "--seed", "123456789012"), None)
    add("ok gap", (*GAP, "--out", "{d}/gap_ok"), None)
    _round_three(add)
    _round_four(add)
    return out


# -- round three (issue 25): signed policy files, every JSON field, seeds of any size, caps,
# outputs over inputs, locks, vehicles that do not fit, the Python API ---------------------------

SHIPPED = ROOT / "baselines" / "checkpoints"
EVAL_A = ("--episodes", "1", "--backend", "kinematic", "--no-progress")
# (file stem, change to the shipped team_ppo actor's JSON, re-signed?, expected substrings)
AGENT_BAD: dict[str, tuple[Any, bool, tuple[str, ...]]] = {
    "own_neg": (("actor", "own_features", -1), True, ("actor.own_features", "[1, 1024]")),
    "own_zero": (("actor", "own_features", 0), True, ("actor.own_features",)),
    "own_float": (("actor", "own_features", 7.5), True, ("actor.own_features", "expected int")),
    "own_string": (("actor", "own_features", "7"), True, ("actor.own_features",)),
    "own_bool": (("actor", "own_features", True), True, ("actor.own_features",)),
    "own_null": (("actor", "own_features", None), True, ("actor.own_features",)),
    "own_huge": (("actor", "own_features", 2000), True, ("actor.own_features",)),
    "own_6": (("actor", "own_features", 6), True, ("own_features",)),
    "mate_neg": (("actor", "mate_features", -1), True, ("actor.mate_features",)),
    "mate_float": (("actor", "mate_features", 8.5), True, ("actor.mate_features",)),
    "emb_neg": (("actor", "embedding", -3), True, ("actor.embedding", "a layer width")),
    "emb_float": (("actor", "embedding", 64.5), True, ("actor.embedding", "expected int")),
    "emb_zero": (("actor", "embedding", 0), True, ("actor.embedding",)),
    "emb_1e9": (("actor", "embedding", 10**9), True, ("actor.embedding",)),
    "emb_65536": (("actor", "embedding", 65536), True, ("actor.embedding", "largest dimension")),
    "emb_null": (("actor", "embedding", None), True, ("actor.embedding",)),
    "emb_huge": (("actor", "embedding", 10**400), True, ("actor.embedding",)),
    "hidden_neg": (("actor", "hidden", -1), True, ("actor.hidden",)),
    "hidden_float": (("actor", "hidden", 64.0), True, ("actor.hidden", "expected int")),
    "hidden_65": (("actor", "hidden", 65), True, ("team_ppo_hidden_65.agent.pt", "cannot")),
    "hidden_1e5": (("actor", "hidden", 100_000), True, ("actor.hidden",)),
    "hidden_list": (("actor", "hidden", [64]), True, ("actor.hidden",)),
    "squash_relu": (("actor", "squash", "relu"), True, ("actor.squash",)),
    "squash_int": (("actor", "squash", 3), True, ("actor.squash",)),
    "squash_null": (("actor", "squash", None), True, ("actor.squash",)),
    "actor_bogus": (("actor", "bogus", 1), True, ("actor", "bogus")),
    "keep_1e300": (("actor", "safety", "keep_distance_m", 1e300), True, ("keep_distance_m",)),
    "keep_neg": (("actor", "safety", "keep_distance_m", -1), True, ("keep_distance_m",)),
    "keep_zero": (("actor", "safety", "keep_distance_m", 0), True, ("keep_distance_m",)),
    "keep_string": (("actor", "safety", "keep_distance_m", "x"), True, ("keep_distance_m",)),
    "keep_null": (("actor", "safety", "keep_distance_m", None), True, ("keep_distance_m",)),
    "keep_0_6": (("actor", "safety", "keep_distance_m", 0.6), True, ("keep_distance_m", "capture")),
    "horizon_zero": (("actor", "safety", "horizon_s", 0), True, ("actor.safety.horizon_s",)),
    "horizon_1e300": (("actor", "safety", "horizon_s", 1e300), True, ("horizon_s",)),
    "speed_100": (("actor", "safety", "max_speed_mps", 100), True, ("max_speed_mps",)),
    "speed_zero": (("actor", "safety", "max_speed_mps", 0), True, ("max_speed_mps",)),
    "safety_own_6": (("actor", "safety", "own_features", 6), True, ("safety.own_features",)),
    "safety_bogus": (("actor", "safety", "bogus", 1), True, ("actor.safety", "bogus")),
    "safety_list": (("actor", "safety", [1]), True, ("actor.safety",)),
    "actor_null": (("actor", None), True, ("'actor'", "object")),
    "actor_list": (("actor", []), True, ("'actor'", "object")),
    "actor_missing": (("actor", "DELETE"), True, ("'actor'",)),
    "hidden_missing": (("actor", "hidden", "DELETE"), True, ("missing key 'hidden'",)),
    "trained_null": (("trained_on", None), True, ("'trained_on'",)),
    "command_int": (("command", 3), True, ("'command'",)),
    "extra_key": (("extra", 1), True, ("unknown key 'extra'",)),
    "sha_short": (("weights_sha256", "ab"), True, ("checksum",)),
    # edited and not re-signed: the reader's hand edits
    "edit_hidden": (("actor", "hidden", 65), False, ("'signature' does not match", "--resign")),
    "edit_keep": (("actor", "safety", "keep_distance_m", 0.3), False, ("'signature'",)),
    "edit_trained": (("trained_on", "seed", 7), False, ("'signature'",)),
    "edit_command": (("command", "x"), False, ("'signature'",)),
    "no_signature": (("signature", "DELETE"), False, ("'signature' must be a JSON string",)),
    "signature_int": (("signature", 3), False, ("'signature'",)),
    "format_old": (("format", "siege_mj.agent_actor/1"), False, ("unsigned", "--resign")),
    "format_other": (("format", "x/1"), False, ("'format'",)),
    "format_missing": (("format", "DELETE"), False, ("'format'",)),
}
POLICY_BAD: dict[str, tuple[Any, bool, tuple[str, ...]]] = {
    "act_100": (("action_space", "high", [100.0] * 6), False, ("'signature' does not match",)),
    "act_100_signed": (("action_space", "high", [100.0] * 6), True, ("action_space", "[-1, 1]")),
    "act_low_0": (("action_space", "low", [0.0] * 6), True, ("action_space",)),
    "act_short": (("action_space", "high", [1.0] * 5), True, ("action_space.high",)),
    "obs_shape_neg": (("observation_space", "shape", [-1]), True, ("observation_space.shape",)),
    "obs_shape_zero": (("observation_space", "shape", [0]), True, ("observation_space.shape",)),
    "obs_shape_str": (("observation_space", "shape", "24"), True, ("observation_space.shape",)),
    "obs_shape_2d": (("observation_space", "shape", [24, 1]), True, ("observation_space.shape",)),
    "obs_dtype_obj": (("observation_space", "dtype", "object"), True, ("observation_space.dtype",)),
    "obs_dtype_int": (("observation_space", "dtype", "int8"), True, ("observation_space.dtype",)),
    "obs_low_1e300": (("observation_space", "low", [1e300] * 24), True, ("observation_space.low",)),
    "obs_low_str": (("observation_space", "low", ["a"] * 24), True, ("observation_space.low",)),
    "obs_swapped": (("observation_space", "low", [100.0] * 24), True, ("space.low must be <=",)),
    "obs_missing": (("observation_space", "DELETE"), True, ("'observation_space'",)),
    "n_zero": (("trained_on", "n_pursuers", 0), True, ("trained_on.n_pursuers",)),
    "n_float": (("trained_on", "n_pursuers", 3.5), True, ("trained_on.n_pursuers",)),
    "n_100": (("trained_on", "n_pursuers", 100), True, ("trained_on.n_pursuers",)),
    "obs_kind": (("trained_on", "observation", "bogus"), True, ("trained_on.observation",)),
    "reward_kind": (("trained_on", "reward", "bogus"), True, ("trained_on.reward",)),
    "reward_missing": (("trained_on", "reward", "DELETE"), True, ("missing key 'reward'",)),
    "options_null": (("policy_options", None), True, ("'policy_options'",)),
    "kwargs_list": (("policy_kwargs", []), True, ("'policy_kwargs'",)),
    "arch_1e9": (("policy_options", "net_arch", [10**9]), True, ("net_arch",)),
    "algo_unknown": (("algorithm", "ppo9"), True, ("ppo9",)),
    "algo_int": (("algorithm", 3), True, ("'algorithm'",)),
    "contents": (("contents", "critic"), True, ("'contents'",)),
    "sha_x": (("weights_sha256", "x"), True, ("checksum",)),
    "unknown": (("bogus", 1), True, ("unknown key 'bogus'",)),
    "format_old": (("format", "siege_mj.policy/1"), False, ("unsigned", "--resign")),
    "no_signature": (("signature", "DELETE"), False, ("'signature'",)),
}


def _mutate(metadata: dict[str, Any], change: tuple[Any, ...]) -> dict[str, Any]:
    """``metadata`` (a deep copy) with ``change`` = (key, ..., value) applied; value "DELETE"
    removes the key."""
    import copy

    metadata = copy.deepcopy(metadata)
    *path, value = change
    table = metadata
    for key in path[:-1]:
        table = table[key]
    if value == "DELETE":
        table.pop(path[-1], None)
    else:
        table[path[-1]] = value
    return metadata


def _round_three_inputs(d: Path) -> None:
    """The files of :func:`_round_three`'s cases."""
    import hashlib
    import socket

    agent = json.loads((SHIPPED / "team_ppo.agent.json").read_text())
    agent_pt = (SHIPPED / "team_ppo.agent.pt").read_bytes()
    for stem, (change, signed, _) in AGENT_BAD.items():
        weights = d / f"team_ppo_{stem}.agent.pt"
        weights.write_bytes(agent_pt)
        metadata = _mutate(agent, change)
        if signed and isinstance(metadata, dict):
            metadata = sign(weights, metadata)
        weights.with_name(f"team_ppo_{stem}.agent.json").write_text(json.dumps(metadata))
    policy = json.loads((SHIPPED / "sac.policy.json").read_text())
    policy_pt = (SHIPPED / "sac.policy.pt").read_bytes()
    for stem, (change, signed, _) in POLICY_BAD.items():
        weights = d / f"sac_{stem}.policy.pt"
        weights.write_bytes(policy_pt)
        metadata = _mutate(policy, change)
        if signed:
            metadata = sign(weights, metadata)
        weights.with_name(f"sac_{stem}.policy.json").write_text(json.dumps(metadata))
    # weights the checksum and signature vouch for, which torch cannot read
    for stem, data in (("empty", b""), ("noise", b"\x00not a torch file" * 10)):
        for kind, meta, suffix in (("agent", agent, ".agent"), ("policy", policy, ".policy")):
            weights = d / f"{stem}_{kind}{suffix}.pt"
            weights.write_bytes(data)
            changed = {**meta, "weights_sha256": hashlib.sha256(data).hexdigest()}
            weights.with_name(f"{stem}_{kind}{suffix}.json").write_text(
                json.dumps(sign(weights, changed))
            )
    for stem, text in (("syntax", "{not json"), ("list", "[]"), ("nan", '{"format": NaN}')):
        (d / f"json_{stem}.agent.pt").write_bytes(agent_pt)
        (d / f"json_{stem}.agent.json").write_text(text)
    (d / "a_copy.agent.pt").write_bytes(agent_pt)
    (d / "a_copy.agent.json").write_text((SHIPPED / "team_ppo.agent.json").read_text())
    # vehicles that do not fit the starts
    vehicles = {
        "veh_2m": "chassis_length_m = 2.0\nchassis_width_m = 2.0",
        "veh_0_6m": "chassis_length_m = 0.6\nchassis_width_m = 0.6",
        "veh_track_1m": "track_m = 1.0",
        "veh_wheel_0_5": "wheel_radius_m = 0.5",
        "veh_ok_0_2m": "chassis_length_m = 0.2\nchassis_width_m = 0.15",
    }
    for stem, body in vehicles.items():
        (d / f"{stem}.toml").write_text(f"[vehicle]\n{body}\n")
    (d / "task_veh_2m.toml").write_text(
        "[task]\nmax_steps = 5\n[task.vehicle]\nchassis_length_m = 2.0\nchassis_width_m = 2.0\n"
    )
    (d / "scen_close.json").write_text(
        _scenario(pursuers=[[0.91, 1.0, 0.0], [0.1, 0.48, 0.0], [0.0, 0.0, 0.0]])
    )
    # inputs that commands are asked to write over
    (d / "own_log.csv").write_text(_log(LOG_ROWS))
    (d / "own_cmds.csv").write_text(_log(LOG_ROWS))
    (d / "own_phys.toml").write_text("[physics]\nwheel_friction = 0.9\n")
    (d / "own_task.toml").write_text(SHORT_TASK)
    (d / "own_scen.json").write_text(_scenario())
    (d / "own_link.csv").symlink_to(d / "own_log.csv")
    (d / "fit_pursuer0.csv").write_text(_log(LOG_ROWS))  # calibrate --per-vehicle's output name
    # a run folder held by a live process (this harness) and its config
    locked = d / "run_locked"
    locked.mkdir()
    (locked / "run.lock").write_text(f"{os.getpid()} {socket.gethostname()}\n")
    (d / "team_init_bad.toml").write_text(
        f'[train]\nalgo = "team_ppo"\nent_coef = 0.0\ninit_policy = "{d}/team_ppo_edit_hidden.agent.pt"\n'
    )
    (d / "team_init_keep.toml").write_text(
        f'[train]\nalgo = "team_ppo"\nent_coef = 0.0\ninit_policy = "{d}/team_ppo_keep_1e300.agent.pt"\n'
    )
    (d / "bench_old").mkdir()
    for name in ("results.json", "index.html", "episode.mp4", "notes.txt"):
        (d / "bench_old" / name).write_text("old")


# The Python API, one subprocess a case: an error must be ValueError or TypeError naming the
# argument (printed as the CLI prints its errors), anything else is a traceback.
API_TEMPLATE = """
import sys, warnings
warnings.simplefilter("ignore")
import gymnasium as gym
import numpy as np
import siege_mj
gym.logger.min_level = 50  # the -v0 ids' deprecation notice is not the case's output
from siege_mj.envs.vector import SiegeVectorEnv, SiegeVecEnv
from siege_mj.envs.pettingzoo_env import SiegeParallelEnv
K = "siege_mj/SiegeKinematic-v1"
try:
{code}
except (ValueError, TypeError) as err:
    print(f"siege-mj api: error: {{type(err).__name__}}: {{err}}", file=sys.stderr)
    sys.exit(2)
"""
API_CASES: dict[str, tuple[str, tuple[str, ...] | None]] = {
    "make task string": (
        "gym.make(K, task='paper')",
        ("unknown task 'paper'", "scenarios='paper'"),
    ),
    "make task dict": ("gym.make(K, task={'n_pursuers': 4})", ("task must be",)),
    "make task int": ("gym.make(K, task=3)", ("task must be",)),
    "make backend int": ("gym.make('siege_mj/Siege-v1', backend=3)", ("backend",)),
    "make unknown option": ("gym.make(K, bogus=1)", ("bogus",)),
    "make n_pursuers 2": ("gym.make(K, n_pursuers=2)", ("n_pursuers",)),
    "make n_pursuers bool": ("gym.make(K, n_pursuers=True)", ("n_pursuers",)),
    "make reward string": ("gym.make(K, reward='shaped')", ("reward",)),
    "make vehicle 2m": (
        "gym.make(K, vehicle={'chassis_length_m': 2.0, 'chassis_width_m': 2.0})",
        ("footprint", "chassis_length_m"),
    ),
    "make vehicle 1e300": ("gym.make(K, vehicle={'track_m': 1e300})", ("vehicle", "track_m")),
    "make info_format": ("gym.make(K, info_format='x')", ("info_format",)),
    "make render_mode": ("gym.make(K, render_mode='bogus')", ("render_mode",)),
    "make v0 task string": ("gym.make('siege_mj/SiegeKinematic-v0', task='paper')", ("task",)),
    "ok reset seed 2**70": ("e = gym.make(K); e.reset(seed=2**70); e.step(np.zeros(6))", None),
    "ok reset seed 2**63-1": (
        "e = gym.make(K); e.reset(seed=2**63 - 1); e.step(np.zeros(6))",
        None,
    ),
    "ok reset seed 2**64": ("e = gym.make(K); e.reset(seed=2**64)", None),
    "ok reset seed np.uint64": ("e = gym.make(K); e.reset(seed=np.uint64(2**64 - 1))", None),
    "reset seed -1": ("gym.make(K).reset(seed=-1)", ("seed", ">= 0")),
    "reset seed float": ("gym.make(K).reset(seed=1.5)", ("seed", "1.5")),
    "reset seed bool": ("gym.make(K).reset(seed=True)", ("seed", "True")),
    "reset seed string": ("gym.make(K).reset(seed='3')", ("seed",)),
    "step bool array": ("e = gym.make(K); e.reset(seed=0); e.step(np.ones(6, bool))", ("bool",)),
    "step bool list": ("e = gym.make(K); e.reset(seed=0); e.step([True] * 6)", ("bool",)),
    "step complex": ("e = gym.make(K); e.reset(seed=0); e.step(np.ones(6, complex))", ("complex",)),
    "step nan": ("e = gym.make(K); e.reset(seed=0); e.step(np.full(6, np.nan))", ("action",)),
    "step short": ("e = gym.make(K); e.reset(seed=0); e.step(np.zeros(4))", ("shape",)),
    "step strings": ("e = gym.make(K); e.reset(seed=0); e.step(['a'] * 6)", ("action",)),
    "ok vector seed 2**70": ("SiegeVectorEnv(2, 'kinematic').reset(seed=2**70)", None),
    "vector seed -1": ("SiegeVectorEnv(2, 'kinematic').reset(seed=-1)", ("seed", ">= 0")),
    "vector seed float": ("SiegeVectorEnv(2, 'kinematic').reset(seed=1.5)", ("seed",)),
    "vector seed list bad": ("SiegeVectorEnv(2, 'kinematic').reset(seed=[0, -3])", ("seed",)),
    "vector bool actions": (
        "e = SiegeVectorEnv(2, 'kinematic'); e.reset(seed=0); e.step(np.ones((2, 6), bool))",
        ("bool",),
    ),
    "ok sb3 vec seed 2**70": ("SiegeVecEnv(2, 'kinematic', seed=2**70).reset()", None),
    "ok parallel seed 2**70": ("SiegeParallelEnv(backend='kinematic').reset(seed=2**70)", None),
    "parallel seed -1": ("SiegeParallelEnv(backend='kinematic').reset(seed=-1)", ("seed",)),
}


def _round_three(add: Any) -> None:
    """The cases of issue 25's third round (inputs: :func:`_round_three_inputs`)."""
    # every field of a shared actor's JSON, edited (signature) or signed (its own check)
    for stem, (_, _, expect) in AGENT_BAD.items():
        add(f"r3 agent eval {stem}", ("eval", f"{{d}}/team_ppo_{stem}.agent.pt", *EVAL_A),
            (f"team_ppo_{stem}.agent", *expect))  # fmt: skip
    for stem in ("keep_1e300", "edit_hidden", "format_old", "emb_65536", "actor_null"):
        _, _, expect = AGENT_BAD[stem]
        add(f"r3 agent bench {stem}", (*BENCH[:2], f"{{d}}/team_ppo_{stem}.agent.pt", *BENCH[3:],
            "--out", "{d}/b_r3"), (f"team_ppo_{stem}.agent", *expect),
            untouched="{d}/b_r3")  # fmt: skip
        add(f"r3 agent render {stem}", ("render", f"{{d}}/team_ppo_{stem}.agent.pt", *RENDER[2:],
            "--out", "{d}/v_r3.mp4"), (f"team_ppo_{stem}.agent", *expect))  # fmt: skip
    for stem, (_, _, expect) in POLICY_BAD.items():
        add(f"r3 policy eval {stem}", ("eval", f"{{d}}/sac_{stem}.policy.pt", *EVAL_A),
            (f"sac_{stem}.policy", *expect))  # fmt: skip
    for stem in ("act_100", "format_old", "obs_dtype_obj"):
        _, _, expect = POLICY_BAD[stem]
        add(f"r3 policy bench {stem}", (*BENCH[:2], f"{{d}}/sac_{stem}.policy.pt", *BENCH[3:],
            "--out", "{d}/b_r3"), (f"sac_{stem}.policy", *expect),
            untouched="{d}/b_r3")  # fmt: skip
    for stem in ("empty", "noise"):
        for kind in ("agent", "policy"):
            name = f"{stem}_{kind}.{kind}.pt"
            add(f"r3 weights {stem} {kind}", ("eval", f"{{d}}/{name}", *EVAL_A),
                (name, "cannot load the actor weights"))  # fmt: skip
    for stem, what in (("syntax", "unreadable"), ("list", "not a"), ("nan", "'format'")):
        add(f"r3 agent json {stem}", ("eval", f"{{d}}/json_{stem}.agent.pt", *EVAL_A),
            (f"json_{stem}.agent.json", what))  # fmt: skip
    add("r3 ok eval agent copy", ("eval", "{d}/a_copy.agent.pt", *EVAL_A), None)
    add("r3 ok bench team_ppo agent file", (*BENCH[:2], f"{SHIPPED}/team_ppo.agent.pt",
        *BENCH[3:], "--out", "{d}/b_agent"), None)  # fmt: skip
    add("r3 ok bench agent copy", (*BENCH[:2], "{d}/a_copy.agent.pt", *BENCH[3:], "--out",
        "{d}/b_copy"), None)  # fmt: skip
    add("r3 ok bench over an old report", (*BENCH, "--out", "{d}/bench_old"), None)
    add("r3 train init_policy edited", ("train", "team_ppo", "--steps", "1", "--config",
        "{d}/team_init_bad.toml", "--out", "{d}/run_r3"), ("init_policy", "signature"),
        untouched="{d}/run_r3")  # fmt: skip
    add("r3 train init_policy keep 1e300", ("train", "team_ppo", "--steps", "1", "--config",
        "{d}/team_init_keep.toml", "--out", "{d}/run_r3"), ("init_policy", "keep_distance_m"),
        untouched="{d}/run_r3")  # fmt: skip

    # seeds of any size; caps with reasons
    big = {"2**70": str(2**70), "2**63-1": str(2**63 - 1), "2**64": str(2**64),
           "2**128-1": str(2**128 - 1)}  # fmt: skip
    for label, value in big.items():
        add(f"r3 ok eval seed {label}", (*EVAL_K, "--episodes", "2", "--seed", value), None)
    add("r3 ok eval seed 2**70 mujoco randomized", (*EVAL_M, "--config", "{d}/short.toml",
        "--randomize", "--episodes", "2", "--worlds", "2", "--seed", str(2**70)), None)  # fmt: skip
    add("r3 ok eval seed 2**63-1 worlds", (*EVAL_K, "--episodes", "3", "--worlds", "3", "--seed",
        str(2**63 - 1)), None)  # fmt: skip
    add("r3 ok bench seed 2**70", (*BENCH, "--seed", str(2**70), "--out", "{d}/b_seed"), None)
    add("r3 ok gap seed 2**70", (*GAP, "--seed", str(2**70), "--out", "{d}/gap_seed"), None)
    add("r3 ok render seed 2**70", (*RENDER, "--seed", str(2**70), "--out", "{d}/v_seed.mp4"),
        None)  # fmt: skip
    for label, value, what in (
        ("2**128", str(2**128), "SeedSequence"),
        ("10**5000", "1" * 5000, "whole number"),
        ("-1", "-1", "must be in"),
        ("1e3", "1e3", "whole number"),
        ("0x10", "0x10", "whole number"),
        ("empty", "", "whole number"),
    ):
        for command in (EVAL_K, BENCH, GAP, RENDER):
            add(f"r3 seed {command[0]} {label}", (*command, "--seed", value), ("--seed", what))
    for label, value in (("2**32", str(2**32)), ("2**70", str(2**70)), ("-1", "-1")):
        add(f"r3 train seed {label}", ("train", "sac", "--steps", "1", "--seed", value, "--out",
            "{d}/run_seed"), ("--seed",), untouched="{d}/run_seed")  # fmt: skip
    for value in ("1000000000", "1000001", "0", str(2**70)):
        add(f"r3 eval episodes {value[:12]}", (*EVAL_K[:3], value, *EVAL_K[4:]), ("--episodes",))
        add(f"r3 bench episodes {value[:12]}", (*BENCH[:4], value, *BENCH[5:]), ("--episodes",))
        add(f"r3 gap episodes {value[:12]}", (*GAP[:3], value, *GAP[4:]), ("--episodes",))
    add("r3 bench gap-episodes 1e9", (*BENCH, "--gap-episodes", "1000000000"), ("--gap-episodes",))
    add("r3 demo episodes 1e9", ("demo", "--episodes", "1000000000"), ("--episodes",))
    for value in ("0", "1025", "5000", str(2**70)):
        add(f"r3 eval worlds {value[:12]}", (*EVAL_K, "--worlds", value), ("--worlds",))
        add(f"r3 eval threads {value[:12]}", (*EVAL_K, "--threads", value), ("--threads",))
    add("r3 ok eval worlds 1024", (*EVAL_K, "--worlds", "1024"), None)
    for value in ("0", "101", str(2**70), "-1", "x"):
        add(f"r3 perf repeats {value[:12]}", ("perf", "--repeats", value), ("--repeats",))
    for value in ("", ",", " , "):
        add(f"r3 perf only {value!r}", ("perf", "--only", value), ("--only",))

    # no command writes over its own input
    log, cmds, phys = "{d}/own_log.csv", "{d}/own_cmds.csv", "{d}/own_phys.toml"
    own = {
        "calibrate out=log": (("calibrate", log, "--out", log), ("--out", "LOG.csv")),
        "calibrate out=./log": (("calibrate", log, "--out", "{d}/./own_log.csv"), ("LOG.csv",)),
        "calibrate out=link": (("calibrate", log, "--out", "{d}/own_link.csv"), ("LOG.csv",)),
        "calibrate plot=log": (("calibrate", log, "--out", "{d}/f.toml", "--plot", log),
                               ("--plot", "LOG.csv")),
        "calibrate out=initial": (("calibrate", log, "--initial", phys, "--out", phys),
                                  ("--initial",)),
        "calibrate per-vehicle": (("calibrate", "{d}/fit_pursuer0.csv", "--per-vehicle",
                                   "--out", "{d}/fit.csv"), ("fit_pursuer0.csv",)),
        "replay out=commands": (("replay", cmds, "--out", cmds), ("COMMANDS.csv",)),
        "replay out=relative": (("replay", cmds, "--out", "own_cmds.csv"), ("COMMANDS.csv",)),
        "replay out=params": (("replay", cmds, "--params", phys, "--out", phys), ("--params",)),
        "excite out=initial": (("excite", "--params", "wheel_friction", "--initial", phys,
                                "--out", phys), ("--initial",)),
        "eval json=config": ((*EVAL_K, "--config", "{d}/own_task.toml", "--json",
                              "{d}/own_task.toml"), ("--config",)),
        "eval json=params": ((*EVAL_K, "--params", phys, "--json", phys), ("--params",)),
        "eval json=scenarios": ((*EVAL_K, "--scenarios", "{d}/own_scen.json", "--json",
                                 "{d}/own_scen.json"), ("--scenarios",)),
        "eval json=agent json": (("eval", "{d}/a_copy.agent.pt", *EVAL_A, "--json",
                                  "{d}/a_copy.agent.json"), ("POLICY's JSON",)),
        "eval json=agent pt": (("eval", "{d}/a_copy.agent.pt", *EVAL_A, "--json",
                                "{d}/a_copy.agent.pt"), ("POLICY",)),
    }  # fmt: skip
    for name, (argv, expect) in own.items():
        add(f"r3 own input {name}", argv, ("would write over its own input", *expect))

    # two runs in one folder
    add(
        "r3 train locked folder",
        ("train", "sac", "--steps", "1", "--out", "{d}/run_locked"),
        ("run_locked/run.lock", "locked by another siege-mj train", str(os.getpid())),
    )
    add("r3 train team locked folder", ("train", "team_ppo", "--steps", "1", "--out",
        "{d}/run_locked"), ("run.lock", "pid"))  # fmt: skip

    # vehicles that do not fit the start layout
    for stem in ("veh_2m", "veh_0_6m", "veh_track_1m", "veh_wheel_0_5"):
        for scenarios in ("paper", "random", "wide"):
            add(f"r3 {stem} eval {scenarios}", (*EVAL_K, "--params", f"{{d}}/{stem}.toml",
                "--scenarios", scenarios), ("footprint", scenarios))  # fmt: skip
        add(f"r3 {stem} eval mujoco", (*EVAL_M, "--config", "{d}/short.toml", "--params",
            f"{{d}}/{stem}.toml"), ("footprint",))  # fmt: skip
    add("r3 veh_2m scenario file", (*EVAL_K, "--params", "{d}/veh_2m.toml", "--scenarios",
        "{d}/own_scen.json"), ("own_scen.json", "scenarios[0]", "footprint"))  # fmt: skip
    add("r3 veh_0_6m close scenario file", (*EVAL_K, "--params", "{d}/veh_0_6m.toml",
        "--scenarios", "{d}/scen_close.json"), ("scen_close.json", "footprint"))  # fmt: skip
    add("r3 veh_2m task config", (*EVAL_K, "--config", "{d}/task_veh_2m.toml"), ("footprint",))
    add("r3 veh_2m bench", (*BENCH, "--params", "{d}/veh_2m.toml", "--out", "{d}/b_veh"),
        ("footprint",), untouched="{d}/b_veh")  # fmt: skip
    add("r3 veh_2m gap", (*GAP, "--params", "{d}/veh_2m.toml", "--out", "{d}/g_veh"),
        ("footprint",))  # fmt: skip
    add("r3 veh_2m render", (*RENDER, "--params", "{d}/veh_2m.toml", "--out", "{d}/v_veh.mp4"),
        ("footprint",))  # fmt: skip
    add("r3 veh_2m train", ("train", "sac", "--steps", "1", "--params", "{d}/veh_2m.toml",
        "--out", "{d}/run_veh"), ("footprint",), untouched="{d}/run_veh")  # fmt: skip
    add("r3 ok veh_ok_0_2m eval", (*EVAL_M, "--config", "{d}/short.toml", "--params",
        "{d}/veh_ok_0_2m.toml"), None)  # fmt: skip

    # the Python API
    for name, (code, expect) in API_CASES.items():
        add(f"r3 api {name}", ("api", code), expect)


# -- round four (issue 27): named tasks (--task, task=NAME) and your own policy (module:function)

USER_POLICIES = """import numpy as np
raise_on_import = False
def ok(task):
    return lambda obs: np.zeros(2 * task.n_pursuers, np.float32)
def short(task):
    return lambda obs: np.zeros(3, np.float32)
def nan(task):
    return lambda obs: np.full(2 * task.n_pursuers, np.nan, np.float32)
def words(task):
    return lambda obs: "go"
def buggy(task):
    return lambda obs: 1 / 0
def needs_two(task, other):
    return None
def returns_int(task):
    return 3
def fails(task):
    raise RuntimeError("no policy for you")
not_callable = 3
"""


def _round_four_inputs(d: Path) -> None:
    (d / "user_policies.py").write_text(USER_POLICIES)
    (d / "user_broken.py").write_text("import numpy as np\ndef broken(:\n")
    (d / "user_raises.py").write_text("raise ImportError('a missing dependency')\n")


def _round_four(add: Any) -> None:
    """The cases of the suite's surfaces (inputs: :func:`_round_four_inputs`)."""
    user = "{d}/user_policies.py"
    tasks = ("tasks", "--json")
    add("r4 ok tasks json", tasks, None)
    add("r4 tasks tier hard", ("tasks", "--tier", "hard"), ("--tier", "hard"))
    add("r4 tasks tier empty", ("tasks", "--tier", ""), ("--tier",))
    for option, value, expect in (
        ("--task", "Nope", ("unknown task 'Nope'", "Random3")),
        ("--task", "random3", ("unknown task 'random3'",)),
        ("--task", "", ("unknown task ''",)),
    ):
        add(f"r4 eval task {value or 'empty'}", (*EVAL_K, option, value), expect)
    for extra, expect in (
        (("--scenarios", "paper"), ("--task Random3", "--scenarios")),
        (("--config", "{d}/short.toml"), ("--task Random3", "--config")),
        (("--params", "{d}/veh_ok_0_2m.toml"), ("--task Random3", "--params")),
        (("--randomize",), ("--task Random3", "--randomize")),
    ):
        add(f"r4 eval task with {extra[0]}", (*EVAL_K, "--task", "Random3", *extra), expect)
    mujoco_only = ("LowFriction", "mujoco backend only")
    add("r4 eval physics task kinematic", (*EVAL_K, "--task", "LowFriction"), mujoco_only)
    add("r4 bench physics task kinematic", (*BENCH, "--task", "Latency", "--out", "{d}/b_r4"),
        ("Latency", "mujoco backend only"), untouched="{d}/b_r4")  # fmt: skip
    add("r4 render task scenarios", (*RENDER, "--task", "Random4", "--scenarios", "paper",
        "--out", "{d}/v_r4.mp4"), ("--scenarios",))  # fmt: skip
    add("r4 gap task scenarios", (*GAP, "--task", "Random4", "--out", "{d}/g_r4"),
        ("--task Random4", "--scenarios"))  # fmt: skip
    add("r4 train task unknown", ("train", "sac", "--steps", "1", "--task", "Nope", "--out",
        "{d}/run_r4"), ("unknown task 'Nope'",), untouched="{d}/run_r4")  # fmt: skip
    add("r4 train physics task kinematic", ("train", "team_ppo", "--steps", "1", "--task",
        "HeavyPayload", "--out", "{d}/run_r4b"), ("HeavyPayload", "mujoco backend only"),
        untouched="{d}/run_r4b")  # fmt: skip
    add("r4 train task params", ("train", "sac", "--steps", "1", "--task", "Random3",
        "--params", "{d}/veh_ok_0_2m.toml", "--out", "{d}/run_r4c"), ("--params",),
        untouched="{d}/run_r4c")  # fmt: skip
    add("r4 ok eval task kinematic", (*EVAL_K, "--task", "Random5"), None)
    add("r4 ok eval user policy", ("eval", f"{user}:ok", *EVAL_A, "--task", "Random4"), None)
    for name, expect in (
        ("short", ("action must have shape (6,)",)),
        ("nan", ("is nan",)),
        ("words", ("action must be numbers",)),
        ("buggy", ("user_policies.py:buggy", "ZeroDivisionError")),
        ("needs_two", ("needs_two(task) raised TypeError",)),
        ("returns_int", ("returned a int",)),
        ("fails", ("fails(task) raised RuntimeError", "no policy for you")),
        ("not_callable", ("has no function 'not_callable'",)),
        ("missing", ("has no function 'missing'",)),
    ):
        add(f"r4 user policy {name}", ("eval", f"{user}:{name}", *EVAL_A), expect)
    add("r4 user file missing", ("eval", "{d}/nowhere.py:ok", *EVAL_A), ("no file",))
    add("r4 user file syntax", ("eval", "{d}/user_broken.py:ok", *EVAL_A),
        ("user_broken.py", "SyntaxError"))  # fmt: skip
    add("r4 user file import error", ("eval", "{d}/user_raises.py:ok", *EVAL_A),
        ("user_raises.py", "a missing dependency"))  # fmt: skip
    add("r4 user module missing", ("eval", "no_such_module_r4:ok", *EVAL_A),
        ("no_such_module_r4", "ModuleNotFoundError"))  # fmt: skip
    add("r4 user policy bench", (*BENCH[:2], f"traditional,{user}:short", *BENCH[3:], "--out",
        "{d}/b_r4u"), ("action must have shape",), untouched="{d}/b_r4u")  # fmt: skip
    for name, (code, expect) in API_SUITE_CASES.items():
        add(f"r4 api {name}", ("api", code), expect)


API_SUITE_CASES: dict[str, tuple[str, tuple[str, ...] | None]] = {
    "make physics task kinematic": (
        "gym.make('siege_mj/LowFriction-v1', backend='kinematic')",
        ("LowFriction", "mujoco backend only"),
    ),
    "make task unknown": ("gym.make(K, task='Nope')", ("unknown task 'Nope'",)),
    "parallel task unknown": ("SiegeParallelEnv(task='Nope')", ("unknown task 'Nope'",)),
    "ok make named task": (
        "gym.make('siege_mj/Random4-v1', backend='kinematic').reset(seed=0)",
        None,
    ),
}


def _extra_inputs(d: Path) -> None:
    (d / "task_n10.toml").write_text("[task]\nn_pursuers = 10\nmax_steps = 5\n")
    row = f'[[row]]\nname = "sac"\nalgo = "sac"\nconfig = "{ROOT}/baselines/sac.toml"\n'
    sweeps = {
        "sweep_ok.toml": row,
        "sweep_typo.toml": "[sweep]\nseedz = [0]\n" + row,
        "sweep_algo.toml": row.replace('algo = "sac"', 'algo = "ppo9"'),
        "sweep_no_row.toml": "[sweep]\nseeds = [0]\n",
        "sweep_bad_value.toml": row + "train = { tau = 2.0 }\n",
        "sweep_grid_key.toml": row + '[grid]\n"gamma" = [0.9]\n',
        "sweep_broken.toml": "[sweep\n",
    }
    for name, text in sweeps.items():
        (d / name).write_text(text)
    (d / "task_n5.toml").write_text("[task]\nn_pursuers = 5\nmax_steps = 20\n")
    shipped = ROOT / "baselines" / "checkpoints"
    (d / "bad.agent.pt").write_bytes((shipped / "team_bc.agent.pt").read_bytes()[:-10])
    (d / "bad.agent.json").write_text((shipped / "team_bc.agent.json").read_text())
    (d / "lonely.agent.pt").write_bytes(b"weights")
    # a consistent file whose safety layer has a horizon of -1 s
    (d / "unsafe.agent.pt").write_bytes((shipped / "team_bc.agent.pt").read_bytes())
    unsafe = json.loads((shipped / "team_bc.agent.json").read_text())
    unsafe["actor"]["safety"] = {"keep_distance_m": 0.24, "horizon_s": -1, "max_speed_mps": 0.5}
    # signed, as a file written with that layer would be: the field check names the key
    (d / "unsafe.agent.json").write_text(json.dumps(sign(d / "unsafe.agent.pt", unsafe)))
    broken = d / "runs_broken" / "runs" / "t"
    broken.mkdir(parents=True)
    (broken / "result.json").write_text("{not json")


# -- running --------------------------------------------------------------------------------


def classify(case: Case, rc: int | None, stderr: str, d: Path) -> tuple[str, str]:
    """(kind, detail) of a finished run (``rc`` None: it hit the time limit)."""
    last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
    if rc is None:
        return "hang", f"no exit after {case.timeout_s:g} s"
    if "Traceback" in stderr:
        return "traceback", last
    if case.untouched and Path(case.untouched.format(d=d)).exists():
        return "silent", f"exit {rc} but {case.untouched.format(d=d)} was created"
    if case.expect is None:
        return ("ok", "") if rc == 0 else ("vague", f"exit {rc}: {last}")
    if rc == 0:
        return "silent", "exit 0"
    command = case.argv[0]
    lines = [line for line in stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith(f"siege-mj {command}: error: ")]
    # argparse prints its usage lines before the error line; nothing else may appear
    others = [line for line in lines if line not in errors and not _usage_line(line)]
    missing = [s for s in case.expect if s.format(d=d) not in "".join(errors)]
    if rc != 2 or len(errors) != 1 or others or missing:
        why = f"exit {rc}, {len(errors)} error line(s), missing {missing}, other {others[:2]}"
        return "vague", f"{why}: {last}"
    return "clean", errors[0]


def _usage_line(line: str) -> bool:
    return line.startswith("usage: ") or line.startswith(" ")


def run_case(case: Case, d: Path) -> Outcome:
    """Run one case as a subprocess with its time limit."""
    if case.argv[0] == "api":  # a Python API case: its code in a subprocess
        code = "\n".join(f"    {line}" for line in case.argv[1].split("; "))
        argv = [PY, "-c", API_TEMPLATE.format(code=code)]
    else:
        argv = [*CLI, *(a.format(d=d) for a in case.argv)]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    start = time.perf_counter()
    try:
        proc = subprocess.run(
            argv, capture_output=True, text=True, timeout=case.timeout_s, env=env, cwd=d
        )
        rc: int | None = proc.returncode
        stderr = proc.stderr
    except subprocess.TimeoutExpired as err:
        rc, stderr = None, err.stderr.decode() if isinstance(err.stderr, bytes) else ""
    kind, detail = classify(case, rc, stderr, d)
    return Outcome(case, kind, detail, time.perf_counter() - start)


def run_all(selected: list[Case], jobs: int, d: Path) -> list[Outcome]:
    """Run ``selected`` cases ``jobs`` at a time, in the given folder."""
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(lambda c: run_case(c, d), selected))


def prepare(d: Path) -> None:
    """Write every input of :func:`cases` into ``d``."""
    write_inputs(d)
    _extra_inputs(d)
    _round_three_inputs(d)
    _round_four_inputs(d)


def main() -> int:
    """Run the cases and print the counts; exit 1 unless all are ok or clean."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=2, help="parallel runs (default 2)")
    parser.add_argument("--only", help="run the cases whose name contains this")
    parser.add_argument("--timeout", type=float, help="time limit per case (default 60 s)")
    parser.add_argument("-v", "--verbose", action="store_true", help="print every case")
    args = parser.parse_args()
    all_cases = cases()
    names = [c.name for c in all_cases]
    assert len(names) == len(set(names)), "case names must be unique"
    selected = [c for c in all_cases if not args.only or args.only in c.name]
    if args.timeout:
        selected = [dataclasses.replace(c, timeout_s=args.timeout) for c in selected]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="siege_bad_inputs_") as tmp:
        d = Path(tmp)
        prepare(d)
        try:
            outcomes = run_all(selected, args.jobs, d)
        finally:
            (d / "readonly").chmod(0o755)
            (d / "unreadable.csv").chmod(0o644)
    counts = collections.Counter(o.kind for o in outcomes)
    for o in outcomes:
        if args.verbose or o.kind not in ("ok", "clean"):
            print(f"{o.kind:9s} {o.case.name}: {o.detail}")
    total = sum(counts.values())
    print(f"{total} cases in {time.perf_counter() - start:.0f} s: " + ", ".join(
        f"{counts.get(k, 0)} {k}" for k in KINDS))  # fmt: skip
    return 0 if counts["ok"] + counts["clean"] == total else 1


if __name__ == "__main__":
    sys.exit(main())
