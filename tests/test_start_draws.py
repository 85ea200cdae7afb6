"""The compiled start draws (siege_mj/task/start_draws.py) are numpy's draws, bit for bit.

A vector env resets many worlds a step; their starts come from one compiled call that re-creates
numpy's SeedSequence, PCG64 and Generator draws. Every value must equal the numpy reference
(``random_scenario``/``wide_scenario`` on ``np.random.default_rng(seed)``), rejections included.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from siege_mj.config import TaskConfig
from siege_mj.task import start_draws
from siege_mj.task.scenarios import (
    ScenarioError,
    ScenarioSource,
    random_scenario,
    wide_scenario,
)

SEEDS = [0, 1, 2, 7, 12345, 2**31, 2**32 - 1, 2**32, 2**40 + 3, 2**63, 2**64 - 1]


@pytest.mark.parametrize("seed", SEEDS)
def test_pcg64_from_a_seed_is_numpys(seed: int) -> None:
    state = np.empty(4, dtype=np.uint64)
    start_draws.seed_pcg64(np.uint64(seed), state)
    ours = [start_draws.next_double(state) for _ in range(40)]
    assert ours == np.random.default_rng(seed).random(40).tolist()


@pytest.mark.parametrize(
    ("kind", "reference"), [("random", random_scenario), ("wide", wide_scenario)]
)
@pytest.mark.parametrize("n", [3, 4, 5, 6, 7])
def test_every_start_equals_the_numpy_draw(kind, reference, n) -> None:
    task = dataclasses.replace(TaskConfig(), scenarios=kind, n_pursuers=n)
    seeds = [*range(400), *SEEDS, 2**64, 2**70 + 1]  # the last two: numpy's path, in order
    for seed, start in zip(seeds, ScenarioSource(task).get_many(seeds), strict=True):
        expected = reference(task, np.random.default_rng(seed))
        for field in ("target", "pursuers", "endpoint"):
            np.testing.assert_array_equal(getattr(start, field), getattr(expected, field))
            assert getattr(start, field).tobytes() == getattr(expected, field).tobytes()


def test_rejected_draws_are_redrawn_as_numpy_does(monkeypatch) -> None:
    # a wide collision distance rejects many draws of 5 pursuers: the kernel walks the same stream
    from siege_mj.task import scenarios

    task = dataclasses.replace(
        TaskConfig(), scenarios="random", n_pursuers=5, collision_distance_m=0.25
    )
    verdicts: list[bool] = []
    valid = scenarios._start_is_valid

    def counted(*args):
        verdicts.append(valid(*args))
        return verdicts[-1]

    monkeypatch.setattr(scenarios, "_start_is_valid", counted)
    starts = ScenarioSource(task).get_many(list(range(60)))
    for seed in range(60):
        expected = random_scenario(task, np.random.default_rng(seed))
        np.testing.assert_array_equal(starts[seed].pursuers, expected.pursuers)
        np.testing.assert_array_equal(starts[seed].target, expected.target)
    assert verdicts.count(False) > 30  # many starts took more than one draw


def test_a_crowded_task_fails_with_the_same_message() -> None:
    task = dataclasses.replace(TaskConfig(), scenarios="wide", n_pursuers=3)
    crowded = dataclasses.replace(task, too_far_distance_m=0.31)  # every pursuer drawn "too far"
    with pytest.raises(ScenarioError) as python_error:
        wide_scenario(crowded, np.random.default_rng(5))
    with pytest.raises(ScenarioError) as compiled_error:
        ScenarioSource(crowded).get_many([5])
    assert str(compiled_error.value) == str(python_error.value)


def test_one_seed_and_many_give_the_same_start() -> None:
    source = ScenarioSource(dataclasses.replace(TaskConfig(), scenarios="wide", n_pursuers=4))
    many = source.get_many(list(range(50)))
    for seed in range(50):
        np.testing.assert_array_equal(source.get(seed).pursuers, many[seed].pursuers)
