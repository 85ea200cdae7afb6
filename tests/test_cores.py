"""The simulation's default thread count: SIEGE_MJ_THREADS, else the cores this process may use."""

from __future__ import annotations

import os

import pytest

from siege_mj.cores import THREADS_ENV, default_threads
from siege_mj.sim2real.shooting import ShootingProblem


def test_the_variable_caps_the_threads_and_a_bad_value_is_named(monkeypatch):
    monkeypatch.setenv(THREADS_ENV, "1")
    assert default_threads() == 1
    assert ShootingProblem([]).nthread == 1  # the calibration's simulations
    for bad in ("0", "-2", "two"):
        monkeypatch.setenv(THREADS_ENV, bad)
        with pytest.raises(
            ValueError, match=f"{THREADS_ENV} must be a positive integer, got '{bad}'"
        ):
            default_threads()


def test_without_it_the_cores_of_the_affinity(monkeypatch):
    monkeypatch.delenv(THREADS_ENV, raising=False)
    assert default_threads() == len(os.sched_getaffinity(0))
