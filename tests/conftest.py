"""Test order for two pytest-xdist workers (``make test``): tests that mostly wait on their
subprocesses first (a sweep's Ray trials), then the slow ones, then the rest. Each worker thus
starts on long work and ends on short tests, instead of one of them running a long test alone at
the end; the order changes no test's outcome (each builds its own state)."""

from __future__ import annotations

import pytest


def _rank(item: pytest.Item) -> int:
    if item.get_closest_marker("waits") is not None:
        return 0
    if item.get_closest_marker("slow") is not None or item.get_closest_marker("regression"):
        return 1
    return 2


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    items.sort(key=_rank)  # stable: file order within each rank
