"""Validation at the boundary: each kind of input is checked where it enters, with an error naming
the file, key, row or flag; scripts/bad_inputs.py runs hundreds of such inputs through the CLI."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from siege_mj.cli import build_parser, main
from siege_mj.config import (
    CaptureConfig,
    ConfigError,
    EvaderConfig,
    PhysicsParams,
    RandomizationConfig,
    RewardConfig,
    TaskConfig,
    TrainConfig,
    VehicleSpec,
    load_params_file,
    load_task_config,
    task_overrides,
)
from siege_mj.sim.errors import PhysicsDivergenceError
from siege_mj.sim2real.logio import LogFormatError, read_log
from siege_mj.task.scenarios import ScenarioError, ScenarioSource, load_scenarios

ROOT = Path(__file__).resolve().parents[1]

# -- config fields: type, range and the reason ----------------------------------------------

BAD_FIELDS = [
    (PhysicsParams, {"timestep_s": 0.5}, r"physics.timestep_s must be in \[0.0001, 0.02\] s"),
    (PhysicsParams, {"timestep_s": 1e300}, "physics.timestep_s"),
    (PhysicsParams, {"timestep_s": 1e-9}, "physics.timestep_s"),
    (PhysicsParams, {"wheel_friction": 1e300}, r"physics.wheel_friction must be in \[0, 10\]"),
    (PhysicsParams, {"wheel_friction": math.nan}, "physics.wheel_friction"),
    (PhysicsParams, {"vehicle_mass_kg": 1e300}, "physics.vehicle_mass_kg"),
    (PhysicsParams, {"actuation_latency_s": 1e300}, r"actuation_latency_s must be in \[0, 1\] s"),
    (PhysicsParams, {"noslip_iterations": 1.5}, "physics.noslip_iterations: expected int"),
    (PhysicsParams, {"wheel_friction": "high"}, "physics.wheel_friction: expected float"),
    (PhysicsParams, {"integrator": "bogus"}, "physics.integrator must be one of"),
    (VehicleSpec, {"chassis_length_m": 1e300}, "vehicle.chassis_length_m"),
    (VehicleSpec, {"min_speed_mps": 1.0}, "vehicle.min_speed_mps"),
    (CaptureConfig, {"hold_steps": 1.5}, "capture.hold_steps: expected int"),
    (CaptureConfig, {"angle_tol_deg": math.nan}, "capture.angle_tol_deg"),
    (EvaderConfig, {"endpoint_distance_m": 0.05}, "evader.endpoint_reached_m must be <"),
    (EvaderConfig, {"detection_radius_m": -1.0}, "evader.detection_radius_m"),
    (RewardConfig, {"capture_reward": math.nan}, "reward.capture_reward must be in"),
    (RewardConfig, {"shaping_gamma": 2.0}, "reward.shaping_gamma"),
    (RandomizationConfig, {"wheel_friction": (0.3, 1e300)}, "randomization.wheel_friction"),
    (RandomizationConfig, {"actuation_latency_s": (0.0, 1e300)}, "actuation_latency_s"),
    (RandomizationConfig, {"wheel_friction": ("a", "b")}, "randomization.wheel_friction: exp"),
    (RandomizationConfig, {"wheel_friction": (1.2, 0.3)}, "low <= high"),
    (TaskConfig, {"collision_distance_m": -1.0}, "task.collision_distance_m"),
    (TaskConfig, {"too_far_distance_m": math.nan}, "task.too_far_distance_m"),
    (TaskConfig, {"control_dt_s": 1e-9}, r"task.control_dt_s must be in \[0.01, 1\] s"),
    (TaskConfig, {"control_dt_s": 0.0123}, "whole multiple of physics.timestep_s"),
    (TaskConfig, {"max_steps": 1.5}, "task.max_steps: expected int"),
    (TaskConfig, {"n_pursuers": "3"}, "task.n_pursuers: expected int"),
    (TaskConfig, {"n_pursuers": 1000}, "task.n_pursuers"),
    (TaskConfig, {"reward": "shaped"}, "task.reward: expected RewardConfig"),
    (TrainConfig, {"gamma": 2.0}, r"train.gamma must be in \(0, 1\]"),
    (TrainConfig, {"buffer_size": 0}, "train.buffer_size"),
    (TrainConfig, {"eval_every_steps": -5}, "train.eval_every_steps"),
    (TrainConfig, {"eval_episodes": 0}, "train.eval_episodes"),
    (TrainConfig, {"learning_rate": -1.0}, "train.learning_rate"),
    (TrainConfig, {"ent_coef": "banana"}, "train.ent_coef"),
    (TrainConfig, {"ent_coef": "auto_-1"}, "train.ent_coef"),
    (TrainConfig, {"net_arch": ("a", "b")}, "train.net_arch: expected"),
    (TrainConfig, {"net_arch": (0, 64)}, "train.net_arch"),
    (TrainConfig, {"net_arch": ()}, "train.net_arch"),
    (TrainConfig, {"eval_seed": -1}, "train.eval_seed"),
]


@pytest.mark.parametrize(("cls", "kwargs", "message"), BAD_FIELDS)
def test_a_bad_field_names_its_key_and_range(cls, kwargs, message):
    with pytest.raises(ConfigError, match=message):
        cls(**kwargs)


GOOD_FIELDS = [
    (PhysicsParams, {"timestep_s": 0.01}),  # benchmarks/bench_physics.py
    (PhysicsParams, {"timestep_s": 0.002}),  # tests/test_scene.py
    (PhysicsParams, {"wheel_friction": 0.0}),
    (PhysicsParams, {"vehicle_mass_kg": np.float64(0.8)}),  # numpy scalars are numbers too
    (TaskConfig, {"n_pursuers": np.int64(4)}),
    (TaskConfig, {"control_dt_s": 0.05}),
    (TrainConfig, {"ent_coef": "auto"}),
    (TrainConfig, {"ent_coef": "auto_0.1"}),
    (TrainConfig, {"ent_coef": 0.01}),
    (RandomizationConfig, {"wheel_friction": (1, 2)}),
]


@pytest.mark.parametrize(("cls", "kwargs"), GOOD_FIELDS)
def test_valid_fields_still_build(cls, kwargs):
    cls(**kwargs)


def test_a_toml_error_keeps_the_file_and_table(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("[physics]\ntimestep_s = 0.5\n")
    with pytest.raises(ConfigError) as err:
        load_params_file(path)
    assert str(err.value) == (
        f"{path}: [physics]: physics.timestep_s must be in [0.0001, 0.02] s "
        "(the wheel servos and contacts need small steps), got 0.5"
    )


def test_a_huge_toml_integer_is_a_config_error(tmp_path):
    path = tmp_path / "t.toml"
    path.write_text(f"[task]\ncontrol_dt_s = 1{'0' * 400}\n")
    with pytest.raises(ConfigError, match="control_dt_s"):
        load_task_config(path)


@pytest.mark.parametrize(
    "path",
    sorted((ROOT / "baselines").rglob("*.toml")) + sorted((ROOT / "results").rglob("*.toml")),
)
def test_every_committed_config_still_loads(path):
    from siege_mj.config import load_train_config, read_toml

    tables = set(read_toml(path))
    if "train" in tables:
        load_train_config(path)
    elif tables and tables <= {"task"}:
        load_task_config(path)
    elif tables and tables <= {"physics", "vehicle"}:
        load_params_file(path)


# -- gym.make keywords -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"reward": "shaped"}, "task option 'reward': expected a dict"),
        ({"reward": {"bogus": 1}}, "task option 'reward': unknown key 'bogus'"),
        ({"reward": {"kind": 3}}, "task option 'reward'.kind: expected str"),
        ({"n_pursuers": "3"}, "task.n_pursuers: expected int"),
        ({"physics": {"timestep_s": 0.5}}, "physics.timestep_s must be in"),
        ({"bogus": 1}, "unknown task option 'bogus'"),
    ],
)
def test_task_overrides_are_as_strict_as_toml(overrides, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(".", r"\.")):
        task_overrides(TaskConfig(), overrides)


def test_gym_make_with_a_string_for_a_table():
    import gymnasium as gym

    import siege_mj.envs  # noqa: F401  (registers the environments)

    with pytest.raises(ConfigError, match="reward"):
        gym.make("siege_mj/SiegeKinematic-v0", reward="shaped")
    env = gym.make("siege_mj/SiegeKinematic-v0", reward={"kind": "shaped"})
    assert env.unwrapped.task.config.reward.kind == "shaped"


# -- encodings of TOML and JSON -------------------------------------------------------------


@pytest.mark.parametrize("encoding", ["latin-1", "utf-16"])
def test_a_toml_file_not_in_utf8_is_named(tmp_path, encoding):
    path = tmp_path / "t.toml"
    path.write_bytes("# café\n[task]\nmax_steps = 5\n".encode(encoding))
    with pytest.raises(ConfigError, match="not UTF-8") as err:
        load_task_config(path)
    assert str(path) in str(err.value)


@pytest.mark.parametrize("prefix", ["", "\ufeff"])
def test_utf8_toml_with_or_without_a_bom_and_crlf(tmp_path, prefix):
    path = tmp_path / "t.toml"
    path.write_bytes((prefix + "# café\r\n[task]\r\nmax_steps = 5\r\n").encode())
    assert load_task_config(path).max_steps == 5


def test_json_scenarios_with_a_bom_or_in_latin1(tmp_path):
    text = '{"scenarios": [{"target": [0.51, 0.48, 0], "pursuers": [[0.91, 1, 0], [-0.12, 0.52, 0], [0, 0, 0]]}]}'
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_bytes(("\ufeff" + text).encode())
    bad.write_bytes(text.replace("}]}", ', "é": 1}]}').encode("latin-1"))
    assert len(load_scenarios(good, TaskConfig())) == 1
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenarios(bad, TaskConfig())


# -- scenarios: values and cross-field checks -----------------------------------------------

PURSUERS = [[0.91, 1.0, 0.0], [-0.12, 0.52, 0.0], [0.0, 0.0, 0.0]]


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"target": [int("1" + "0" * 400), 0.48, 0.0]}, r"scenarios\[0\].target: 1000"),
        ({"target": [1e300, 0.48, 0.0]}, r"scenarios\[0\].target:.*within"),
        ({"target": [math.nan, 0.48, 0.0]}, r"scenarios\[0\].target"),
        ({"target": ["0.5", 0.48, 0.0]}, r"scenarios\[0\].target: non-numeric"),
        ({"endpoint": [0.51, 0.48]}, r"scenarios\[0\]: endpoint is 0.000 m from the target"),
        ({"pursuers": [[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.91, 1.0, 0.0]]}, "pursuers.0. and"),
    ],
)
def test_a_bad_scenario_names_the_file_index_and_key(tmp_path, entry, message):
    import json

    path = tmp_path / "s.json"
    path.write_text(
        json.dumps({"scenarios": [{"target": [0.51, 0.48, 0.0], "pursuers": PURSUERS, **entry}]})
    )
    with pytest.raises(ScenarioError, match=message) as err:
        load_scenarios(path, TaskConfig())
    assert str(path) in str(err.value)


@pytest.mark.parametrize("kind", ["paper", "random", "wide"])
def test_ten_pursuers_do_not_fit_the_builtin_starts(kind):
    with pytest.raises(ScenarioError, match="n_pursuers = 10"):
        ScenarioSource(TaskConfig(n_pursuers=10, scenarios=kind))


def test_nine_pursuers_still_fit():
    ScenarioSource(TaskConfig(n_pursuers=9, scenarios="paper")).get(0)


# -- CSV logs ---------------------------------------------------------------------------------

HEADER = "t,vehicle,x,y,yaw,cmd_v,cmd_w\n"


@pytest.mark.parametrize(
    ("row", "column"),
    [
        ("0.1,pursuer0,1_0,0,0,0,0", "x"),  # float() reads 1_0 as 10
        ("0.1,pursuer0,1e300,0,0,0,0", "x"),
        ("0.1,pursuer0,0,2e6,0,0,0", "y"),
        ("100000,pursuer0,0,0,0,0,0", "t"),
        ("1e300,pursuer0,0,0,0,0,0", "t"),
        ("0.1,pursuer0,nan,0,0,0,0", "x"),
        ("0.1,pursuer0,0,0,0,infinity,0", "cmd_v"),
        ("0.1,pursuer0,0,0,0,0,0x1", "cmd_w"),
    ],
)
def test_a_bad_log_value_names_row_and_column(tmp_path, row, column):
    path = tmp_path / "log.csv"
    path.write_text(HEADER + "0.0,pursuer0,0,0,0,0,0\n" + row + "\n")
    with pytest.raises(LogFormatError) as err:
        read_log(path)
    assert (err.value.line, err.value.column) == (3, column)


def test_plain_decimals_still_read(tmp_path):
    path = tmp_path / "log.csv"
    path.write_bytes(
        (
            "\ufeff" + HEADER + "0,pursuer0,+1.,-.5,1E-3, 0.2 ,0\r\n3600,pursuer0,0,0,0,0,0\r\n"
        ).encode()
    )
    log = read_log(path)
    assert log.track("pursuer0").pose[0].tolist() == [1.0, -0.5, 0.001]


def test_replay_of_interpenetrating_vehicles(tmp_path, capsys):
    path = tmp_path / "log.csv"
    path.write_text(HEADER + "0,pursuer0,0,0,0,0,0\n0,target,0.02,0,0,0,0\n")
    out = tmp_path / "o.csv"
    assert main(["replay", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "interpenetrate" in err
    assert main(["replay", str(path), "--backend", "kinematic", "--out", str(out)]) == 0


# -- the CLI: divergence and flags ----------------------------------------------------------


def test_physics_divergence_is_one_line(tmp_path, capsys, monkeypatch):
    from siege_mj.cli import replay

    def diverge(args):
        raise PhysicsDivergenceError("MuJoCo warning during step: mjWARN_BADQACC")

    monkeypatch.setattr(replay, "run", diverge)
    assert main(["replay", "x.csv", "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mjWARN_BADQACC" in err and "--params" in err
    with pytest.raises(PhysicsDivergenceError):
        main(["--debug", "replay", "x.csv", "--out", str(tmp_path / "o.csv")])


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["eval", "traditional", "--seed", "-5"], "--seed"),
        (["bench", "--seed", "-1"], "--seed"),
        (["gap", "traditional", "--seed", "-1"], "--seed"),
        (["gap", "traditional", "--episodes", "0"], "--episodes"),
        (["render", "traditional", "--fps", "nan"], "--fps"),
        (["render", "traditional", "--fps", "1e300"], "--fps"),
        (["render", "traditional", "--hold", "-5"], "--hold"),
        (["render", "traditional", "--hold", "inf"], "--hold"),
        (["render", "traditional", "--out", "a.txt"], "--out"),
        (["render", "traditional", "--still", "a.txt"], "--still"),
    ],
)
def test_flags_are_checked_by_argparse(capsys, argv, flag):
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args(argv)
    assert exit_.value.code == 2
    assert f"error: argument {flag}" in capsys.readouterr().err


@pytest.mark.parametrize(("flag", "value"), [("--size", "0x0"), ("--tile-size", "481x360")])
def test_render_sizes_name_their_flag(tmp_path, capsys, flag, value):
    argv = ["render", "traditional", "--backend", "kinematic", "--out", str(tmp_path / "v.mp4")]
    assert main([*argv, flag, value]) == 2
    assert f"error: {flag}" in capsys.readouterr().err


def test_gap_frictions_within_the_physics_range(capsys):
    argv = ["gap", "traditional", "--episodes", "1", "--frictions", "1e300", "--out", "unused"]
    assert main(argv) == 2
    assert "--frictions: 1e+300 is not in [0, 10]" in capsys.readouterr().err


def test_randomized_draws_stay_valid_physics():
    from siege_mj.sim.randomization import episode_rng, sample_physics

    config = dataclasses.replace(RandomizationConfig(), enabled=True, wheel_friction=(0.0, 10.0))
    physics, latency = sample_physics(config, PhysicsParams(), 4, episode_rng(0))
    assert len(physics) == 4 and 0 <= latency <= 1


# -- the harness ------------------------------------------------------------------------------


def _harness():
    spec = importlib.util.spec_from_file_location("bad_inputs", ROOT / "scripts" / "bad_inputs.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["bad_inputs"] = module
    spec.loader.exec_module(module)
    return module


QUICK_CASES = [
    "fs eval --params dir",
    "ok eval nested json",
    "physics eval phys_wheel_friction_1e300.toml",
    "csv replay log_x_underscore.csv",
    "csv replay log_t_last_1e300.csv",
    "csv ok replay log_bom_crlf.csv",
    "scenario eval scen_huge_int_target.json",
    "scenario eval scen_endpoint_at_target.json",
    "encoding eval task_latin1.toml",
    "encoding ok task bom_crlf",
    "task eval task_max_steps_1_5.toml",
    "task n10 random",
    "flag eval --seed -5",
    "flag render --out a.txt",
    "r4 eval task with --scenarios",
    "r4 user policy buggy",
]


@pytest.mark.slow
def test_the_harness_on_a_quick_subset(tmp_path):
    harness = _harness()
    cases = {case.name: case for case in harness.cases()}
    assert len(cases) >= 250 and set(QUICK_CASES) <= set(cases)
    harness.prepare(tmp_path)
    outcomes = harness.run_all([cases[name] for name in QUICK_CASES], 2, tmp_path)
    assert [
        (o.case.name, o.kind, o.detail) for o in outcomes if o.kind not in ("ok", "clean")
    ] == []


# -- round three (issue 25): layouts, API arguments, finite train keys ------------------------


@pytest.mark.parametrize("kind", ["paper", "random", "wide"])
def test_a_vehicle_too_large_for_the_builtin_starts_is_refused(kind):
    """A 2 m robot (within [vehicle]'s bounds) started inside its teammates: every episode ended
    too_far at step 1."""
    big = VehicleSpec(chassis_length_m=2.0, chassis_width_m=2.0)
    with pytest.raises(ScenarioError, match=r"footprint of the vehicle.*chassis_length_m = 2"):
        ScenarioSource(TaskConfig(scenarios=kind, vehicle=big))
    ScenarioSource(TaskConfig(scenarios=kind))  # the paper's robot fits
    ScenarioSource(TaskConfig(scenarios=kind, vehicle=VehicleSpec(chassis_length_m=0.3)))


def test_a_vehicle_too_large_for_a_scenario_file_names_the_scenario(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(
        '{"scenarios": [{"target": [0.5, 0.5, 0], '
        '"pursuers": [[0.9, 1.0, 0], [-0.1, 0.5, 0], [0.0, 0.0, 0]]}]}'
    )
    load_scenarios(path, TaskConfig())
    wide = VehicleSpec(chassis_length_m=0.6, chassis_width_m=0.6)
    with pytest.raises(ScenarioError, match=r"s\.json: scenarios\[0\]: .* footprint"):
        load_scenarios(path, TaskConfig(vehicle=wide))


def test_the_footprint_covers_chassis_and_wheels():
    spec = VehicleSpec()
    assert spec.footprint_radius_m == pytest.approx(math.hypot(0.11975, 0.10501) / 2)
    wheels = VehicleSpec(track_m=0.4, wheel_radius_m=0.05)
    assert wheels.footprint_radius_m == pytest.approx(0.25)  # track / 2 + the contact sphere


@pytest.mark.parametrize(
    ("algo", "value"),
    [("sac", 1e300), ("sac", "auto_1e300"), ("team_ppo", 1e300), ("team_ppo", 101.0)],
)
def test_ent_coef_has_a_finite_range(algo, value):
    with pytest.raises(ConfigError, match=r"train\.ent_coef.*100"):
        TrainConfig(algo=algo, ent_coef=value)
    TrainConfig(algo=algo, ent_coef=0.01 if algo == "sac" else 0.0)


def test_the_algorithm_narrows_ent_coef():
    # SAC's is "auto" or above 0, PPO's a fixed number that may be 0: each algorithm's own config
    with pytest.raises(ConfigError, match=r"train\.ent_coef must be \"auto\".*got 0\.0"):
        TrainConfig(algo="sac", ent_coef=0.0)
    with pytest.raises(ConfigError, match=r"train\.ent_coef: PPO takes a fixed number"):
        TrainConfig(algo="team_ppo", ent_coef="auto")
    TrainConfig(algo="team_ppo", ent_coef=0.0)
    TrainConfig(algo="sac", ent_coef="auto_0.1")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "paper"}, r"unknown task 'paper' \(known: Paper, .*scenarios='paper'"),
        ({"task": {"n_pursuers": 4}}, r"task must be a siege_mj\.config\.TaskConfig"),
        ({"backend": 3}, r"backend must be a string"),
    ],
)
def test_gym_make_names_the_bad_argument(kwargs, message):
    import gymnasium as gym

    import siege_mj.envs  # noqa: F401  (registers the environments)

    # a string is a task's name: an unknown one is a ConfigError (a ValueError), not a TypeError
    with pytest.raises((TypeError, ValueError), match=message):
        gym.make("siege_mj/SiegeKinematic-v0", **kwargs)


def test_bool_actions_are_refused():
    import gymnasium as gym

    import siege_mj.envs  # noqa: F401  (registers the environments)

    env = gym.make("siege_mj/SiegeKinematic-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be numbers, got an array of bool"):
        env.step(np.ones(6, dtype=bool))
    env.step(np.ones(6, dtype=np.int64))  # whole numbers are numbers


def test_reset_takes_a_seed_beyond_64_bits():
    import gymnasium as gym

    import siege_mj.envs  # noqa: F401  (registers the environments)

    env = gym.make("siege_mj/SiegeKinematic-v0")
    obs, info = env.reset(seed=2**70)
    assert info["seed"] == 2**70 and np.isfinite(obs).all()
    again, _ = env.reset(seed=2**70)
    assert again.tobytes() == obs.tobytes()
    with pytest.raises(ValueError, match=r"reset\(seed=\.\.\.\) must be >= 0"):
        env.reset(seed=-1)
