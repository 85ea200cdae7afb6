"""The named robots of ``--vehicle NAME`` (assets/vehicles/*.toml) and how the CLI combines them
with a parameter file."""

from __future__ import annotations

import argparse
import re

import pytest

from siege_mj.cli import main
from siege_mj.cli.args import UsageError, params_from_args
from siege_mj.config import PhysicsParams, VehicleSpec, load_params_file, physics_to_toml
from siege_mj.resources import VEHICLES, vehicle_path
from siege_mj.sim2real.logio import read_log


def test_paper_ugv_is_the_default_robot():
    paper = load_params_file(vehicle_path("paper_ugv"))
    assert paper.vehicle == VehicleSpec() and paper.physics == PhysicsParams()


@pytest.mark.parametrize("name", VEHICLES)
def test_every_number_of_a_named_robot_has_its_source(name):
    text = vehicle_path(name).read_text()
    params = load_params_file(vehicle_path(name))  # loads: bounds and the mass check pass
    assert params.vehicle is not None
    if name == "paper_ugv":
        return  # its sources are those of VehicleSpec and PhysicsParams
    for line in text.splitlines():
        if re.match(r"\w+ = ", line) and "#" not in line:
            # The source is on the line or in the comment block just above it.
            above = text[: text.index(line)].rstrip().splitlines()[-1]
            assert above.startswith("#"), f"{name}: no source for {line!r}"


def test_unknown_vehicle_lists_the_names():
    with pytest.raises(ValueError, match="expected one of paper_ugv, create, gritsbot_x"):
        vehicle_path("roomba")


def test_params_and_vehicle_combine(tmp_path):
    fitted = tmp_path / "fit.toml"
    fitted.write_text(physics_to_toml(PhysicsParams(wheel_friction=0.5, vehicle_mass_kg=5.0)))
    both = params_from_args(argparse.Namespace(params=str(fitted), vehicle="create"))
    create = load_params_file(vehicle_path("create"))
    assert both.vehicle == create.vehicle and both.physics.wheel_friction == 0.5
    assert params_from_args(argparse.Namespace(params=None, vehicle="create")) == create
    assert params_from_args(argparse.Namespace(params=None, vehicle=None)) is None
    other = tmp_path / "other.toml"
    other.write_text(physics_to_toml(PhysicsParams(), VehicleSpec()))
    with pytest.raises(UsageError, match="other than --vehicle create's"):
        params_from_args(argparse.Namespace(params=str(other), vehicle="create"))


def test_replay_with_a_named_robot(tmp_path, capsys):
    commands = tmp_path / "cmds.csv"
    commands.write_text(
        "t,vehicle,x,y,yaw,cmd_v,cmd_w\n0,pursuer0,0,0,0,0.4,0\n1,pursuer0,,,,0,0\n"
    )
    out = tmp_path / "traj.csv"
    argv = ["replay", str(commands), "--backend", "kinematic", "--out", str(out)]
    assert main([*argv, "--vehicle", "gritsbot_x"]) == 0
    # The GRITSbot-X's envelope caps 0.4 m/s at 0.2 m/s.
    assert read_log(out).track("pursuer0").pose[1, 0] == pytest.approx(0.2)
    assert main([*argv, "--vehicle", "create"]) == 0
    assert read_log(out).track("pursuer0").pose[1, 0] == pytest.approx(0.4)
