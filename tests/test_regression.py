"""Success-rate regression tests (``pytest -m regression``): every shipped policy, loaded on the CPU
with no network, evaluated on 100 seeded random-scenario episodes, must reach its floor in
``baselines/regression_floors.toml``."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from siege_mj import algorithms
from siege_mj.algorithms.policy_file import read_metadata
from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import POLICY_FACTORIES, SHIPPED_POLICIES
from siege_mj.evaluation.runner import evaluate

FLOORS_FILE = Path(__file__).resolve().parents[1] / "baselines" / "regression_floors.toml"
FLOORS = tomllib.loads(FLOORS_FILE.read_text())
EPISODES = 100

pytestmark = pytest.mark.regression


def test_every_shipped_checkpoint_has_a_floor():
    # Every shipped checkpoint (each is of a registered algorithm, below) needs a floor.
    missing = sorted(set(SHIPPED_POLICIES) - set(FLOORS))
    assert not missing, f"shipped checkpoints without a floor in {FLOORS_FILE.name}: {missing}"
    for name, weights in SHIPPED_POLICIES.items():  # each names a registered algorithm
        assert read_metadata(weights)["algorithm"] in algorithms.names(), name
    # A floor of a policy that no longer exists would silently test nothing.
    stale = sorted(set(FLOORS) - set(SHIPPED_POLICIES) - set(POLICY_FACTORIES))
    assert not stale, f"floors in {FLOORS_FILE.name} for unknown policies: {stale}"


@pytest.mark.parametrize("name", sorted(FLOORS))
def test_success_rate_floor(name, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")  # nothing may come from the network
    entry = FLOORS[name]
    assert entry["floor"] <= entry["measured"]
    result = evaluate(
        name, TaskConfig(scenarios="random"), "mujoco", range(EPISODES), progress=False
    )
    success = result.summary["success_rate"]
    assert success >= entry["floor"], (
        f"{name}: success {success:.0%} < floor {entry['floor']:.0%} (measured {entry['measured']:.0%})"
    )
