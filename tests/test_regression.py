"""Success-rate regression tests (``pytest -m regression``): every shipped policy, loaded on the CPU
with no network, evaluated on 100 seeded random-scenario episodes at n = 3 (50 at n = 4..6), must
reach its floor in ``baselines/regression_floors.toml``, and play each episode exactly as recorded:
the n = 3 policies as the code did before the package layout changed (``results/layout/``), the team
policies at every n as ``benchmarks/team_bench.py --json`` recorded them
(``results/teams/episodes_mujoco.json``, seeds 0..99).

Seeds 0..49 at n = 4..6, where an episode costs up to twice as much (issue 25: `make test` within
10 minutes): every episode is pinned exactly, so a change that moves the success rate moves some
episode long before it crosses a floor. The first 50 recorded episodes of each team size are at
least 0.09 above its floor (traditional_team at n = 5, team_ppo at n = 6)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from siege_mj import algorithms
from siege_mj.algorithms.policy_file import read_metadata
from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import (
    POLICY_FACTORIES,
    SHIPPED_AGENT_POLICIES,
    SHIPPED_POLICIES,
)
from siege_mj.evaluation.runner import evaluate

ROOT = Path(__file__).resolve().parents[1]
FLOORS_FILE = ROOT / "baselines" / "regression_floors.toml"
FLOORS = tomllib.loads(FLOORS_FILE.read_text())
# The bench of the code before the package was split (results/layout/README.md).
BEFORE_MOVE = json.loads((ROOT / "results" / "layout" / "bench_before_move.json").read_text())
# Every episode of the team policies at n = 3..6 (results/teams/README.md has the command).
TEAM_EPISODES = json.loads((ROOT / "results" / "teams" / "episodes_mujoco.json").read_text())
EPISODES = 100
TEAM_SIZE_EPISODES = 50  # at n = 4..6: seeds 0..49 of the recorded 100


def recorded_episodes(name: str, n: int) -> list[dict] | None:
    """The recorded episodes of ``name`` on random starts 0..99 at ``n`` pursuers, if any."""
    if n == 3 and name in BEFORE_MOVE["algorithms"]:
        return BEFORE_MOVE["algorithms"][name]["per_episode"]
    return TEAM_EPISODES["episodes"].get(name, {}).get(f"n={n} random")


pytestmark = pytest.mark.regression


def test_every_shipped_checkpoint_has_a_floor():
    # Every shipped checkpoint (each is of a registered algorithm, below) needs a floor.
    missing = sorted({*SHIPPED_POLICIES, *SHIPPED_AGENT_POLICIES} - set(FLOORS))
    assert not missing, f"shipped checkpoints without a floor in {FLOORS_FILE.name}: {missing}"
    for name, weights in SHIPPED_POLICIES.items():  # each names a registered algorithm
        assert read_metadata(weights)["algorithm"] in algorithms.names(), name
    # A floor of a policy that no longer exists would silently test nothing.
    stale = sorted(
        set(FLOORS) - set(SHIPPED_POLICIES) - set(SHIPPED_AGENT_POLICIES) - set(POLICY_FACTORIES)
    )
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
    reference = recorded_episodes(name, 3)
    if reference is not None:
        assert_same_episodes(name, result.per_episode, reference)


def assert_same_episodes(name: str, episodes: list[dict], reference: list[dict]) -> None:
    """Every episode ends as it did before: outcome, steps and times exactly, path length to 1 µm.

    Path lengths sum float32 policy outputs, whose last bits differ between CPUs (two machines
    differed by up to 2e-7 m); everything the episode's outcome depends on matched exactly.
    """
    assert len(episodes) == len(reference)
    exact = [key for key in reference[0] if key != "path_length_m"]
    for new, old in zip(episodes, reference, strict=True):
        where = f"{name}, seed {old['seed']}"
        assert {k: new[k] for k in exact} == {k: old[k] for k in exact}, where
        assert abs(new["path_length_m"] - old["path_length_m"]) < 1e-6, f"{where}: path length"


TEAM_SIZES = [
    (name, int(n), floor)
    for name, entry in sorted(FLOORS.items())
    for n, floor in entry.get("team_sizes", {}).items()
]


def test_every_policy_is_pinned_episode_by_episode_at_every_team_size():
    unpinned = [
        f"{name} at n = {n}"
        for name in FLOORS
        for n in (3, *(int(k) for k in FLOORS[name].get("team_sizes", {})))
        if recorded_episodes(name, n) is None
    ]
    assert not unpinned, f"no recorded episodes for {unpinned}"
    assert TEAM_EPISODES["backend"] == "mujoco" and TEAM_EPISODES["seeds"] == [0, EPISODES]


@pytest.mark.parametrize(("name", "n", "floor"), TEAM_SIZES)
def test_team_size_floor(name, n, floor):
    # A shared per-agent actor is one checkpoint for every team size: each has a floor, and each
    # episode must end as recorded.
    task = TaskConfig(scenarios="random", n_pursuers=n)
    result = evaluate(name, task, "mujoco", range(TEAM_SIZE_EPISODES), progress=False)
    success = result.summary["success_rate"]
    assert success >= floor, f"{name} at n = {n}: success {success:.0%} < floor {floor:.0%}"
    reference = recorded_episodes(name, n)
    assert reference is not None
    assert_same_episodes(f"{name} at n = {n}", result.per_episode, reference[:TEAM_SIZE_EPISODES])
