"""The physics profiles: "reference" (every shipped result) and "fast" (issue 29).

benchmarks/fast_profile.py measures the fast profile against the reference at length (the physics
checks, 200 episodes per shipped policy, the speed at 64 worlds: results/physics/fast_profile.txt);
these tests pin what the profile sets and a short drive that must stay within its tolerance.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from siege_mj.config import (
    PHYSICS_PROFILES,
    ConfigError,
    PhysicsParams,
    RandomizationConfig,
    TaskConfig,
    load_params_file,
)
from siege_mj.sim.scene import build_model, vehicle_names
from siege_mj.sim2real.replay import drive_from_rest


def test_fast_sets_its_settings_and_refuses_others() -> None:
    fast = PhysicsParams(profile="fast")
    assert (fast.timestep_s, fast.sensors, fast.solver_tolerance) == (0.01, False, 1e-5)
    assert (fast.wheel_condim, fast.wheel_rolling_friction) == (4, 0.0)
    assert PHYSICS_PROFILES["reference"] == {} and PhysicsParams() == PhysicsParams(
        profile="reference"
    )
    # the profile's own values, or the field's default, are accepted; anything else is refused
    assert PhysicsParams(profile="fast", timestep_s=0.01) == fast
    with pytest.raises(ConfigError, match=r"physics\.timestep_s = 0\.002: profile 'fast' sets"):
        PhysicsParams(profile="fast", timestep_s=0.002)
    with pytest.raises(ConfigError, match=r"physics\.profile must be one of"):
        PhysicsParams(profile="turbo")
    # other settings combine with it
    assert dataclasses.replace(fast, wheel_friction=0.5).timestep_s == 0.01


def test_a_params_file_names_the_profile(tmp_path) -> None:
    path = tmp_path / "fast.toml"
    path.write_text('[physics]\nprofile = "fast"\nwheel_friction = 0.8\n')
    task = load_params_file(path).apply(TaskConfig())
    assert task.physics.timestep_s == 0.01 and task.physics.wheel_friction == 0.8


def test_the_fast_model_changes_its_settings_only() -> None:
    reference = build_model(vehicle_names(3), PhysicsParams())
    fast = build_model(vehicle_names(3), PhysicsParams(profile="fast"))
    sensor_bit = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    assert not reference.opt.disableflags & sensor_bit and fast.opt.disableflags & sensor_bit
    assert (reference.opt.timestep, fast.opt.timestep) == (0.005, 0.01)
    assert fast.opt.disableflags & ~sensor_bit == reference.opt.disableflags
    # the reference keeps MuJoCo's own solver tolerance (arena.xml sets none) and ugv.xml's
    # condim 6, so its model is the one it always was
    assert reference.opt.tolerance == mujoco.MjModel.from_xml_string("<mujoco/>").opt.tolerance
    assert fast.opt.tolerance == 1e-5
    wheels = [
        g
        for g in range(reference.ngeom)
        if mujoco.mj_id2name(reference, mujoco.mjtObj.mjOBJ_GEOM, g).endswith("_wheel_contact")
    ]
    assert len(wheels) == 8
    assert set(reference.geom_condim[wheels]) == {6} and set(fast.geom_condim[wheels]) == {4}
    assert (fast.geom_friction[wheels, 2] == 0).all()
    others = np.setdiff1d(np.arange(reference.ngeom), wheels)
    np.testing.assert_array_equal(fast.geom_condim[others], reference.geom_condim[others])


def test_a_condim_without_rolling_friction_refuses_one() -> None:
    with pytest.raises(ConfigError, match=r"wheel_rolling_friction = 0\.0003: wheel_condim 4"):
        PhysicsParams(wheel_condim=4)
    with pytest.raises(ConfigError, match=r"wheel_torsional_friction_m = 0\.001: wheel_condim 3"):
        PhysicsParams(wheel_condim=3, wheel_rolling_friction=0.0)
    with pytest.raises(ConfigError, match=r"physics\.wheel_condim must be one of"):
        PhysicsParams(wheel_condim=5)
    # the fast profile draws no rolling friction under domain randomization either
    randomized = RandomizationConfig(enabled=True)
    with pytest.raises(ConfigError, match=r"randomization\.wheel_rolling_friction = \[0\.0001"):
        TaskConfig(physics=PhysicsParams(profile="fast"), randomization=randomized)
    pinned = dataclasses.replace(randomized, wheel_rolling_friction=(0.0, 0.0))
    TaskConfig(physics=PhysicsParams(profile="fast"), randomization=pinned)


def test_a_straight_drive_keeps_its_speed_under_fast() -> None:
    # benchmarks/fast_profile.py's tolerance for the steady speed: 0.5 % of the 0.3 m/s command
    speeds = [
        drive_from_rest((0.3, 0.0), 2.0, physics).velocities[-5:, 0].mean()
        for physics in (PhysicsParams(), PhysicsParams(profile="fast"))
    ]
    assert abs(speeds[1] - speeds[0]) <= 0.0015


def test_the_cli_runs_a_task_on_the_fast_profile(tmp_path) -> None:
    import json
    import subprocess
    import sys

    def cli(*words: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "siege_mj.cli", *words],
            capture_output=True, text=True, cwd=tmp_path, timeout=300,
        )  # fmt: skip

    out = tmp_path / "fast.json"
    done = cli("eval", "traditional", "--physics-profile", "fast", "--episodes", "2",
               "--no-progress", "--json", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    physics = json.loads(out.read_text())["config"]["physics"]
    assert (physics["profile"], physics["timestep_s"]) == ("fast", 0.01)
    wrong = cli("eval", "traditional", "--physics-profile", "turbo")
    assert wrong.returncode == 2 and "--physics-profile" in wrong.stderr
