"""Test order for pytest-xdist's work stealing (``make test``).

Work stealing first hands each of the k workers a contiguous share of the collected tests, then
lets an idle worker take half of the longest queue's tail. With the long tests in one place, one
worker would start on all of them and the others on short ones. So the long tests go to the heads
of the k shares: those marked ``waits`` (mostly waiting on their subprocesses, such as a sweep's
Ray trials) all to the first, the ``slow`` and ``regression`` ones round-robin; the short ones
fill each share up. Every worker starts on long work and ends on short tests. The order changes
no test's outcome (each builds its own state).
"""

from __future__ import annotations

import os
import sys

import pytest

from siege_mj.cores import THREADS_ENV, default_threads


def _rank(item: pytest.Item) -> int:
    if item.get_closest_marker("waits") is not None:
        return 0
    if item.get_closest_marker("slow") is not None or item.get_closest_marker("regression"):
        return 1
    return 2


def share_sizes(n_items: int, workers: int) -> list[int]:
    """The sizes of the contiguous shares xdist's work stealing first sends to ``workers``."""
    sizes, left = [], n_items
    for remaining in range(workers, 0, -1):
        sizes.append(left // remaining)
        left -= sizes[-1]
    return sizes


def interleaved(items: list[pytest.Item], workers: int) -> list[pytest.Item]:
    """``items`` with the long ones at the heads of ``workers`` contiguous shares."""
    ranked = sorted(items, key=_rank)  # stable: file order within each rank
    waits = [item for item in ranked if _rank(item) == 0]
    slow = [item for item in ranked if _rank(item) == 1]
    short = ranked[len(waits) + len(slow) :]
    # The waiting tests one after another (two Ray clusters at once oversubscribe the cores),
    # the slow ones round-robin from the next share on.
    shares: list[list[pytest.Item]] = [list(waits)] + [[] for _ in range(workers - 1)]
    for k, item in enumerate(slow):
        shares[(k + 1) % workers].append(item)
    for share, size in zip(shares, share_sizes(len(items), workers), strict=True):
        take = max(size - len(share), 0)
        share.extend(short[:take])
        del short[:take]
    shares[-1].extend(short)  # when the long tests outnumber a share
    return [item for share in shares for item in share]


def _workers() -> int:
    """How many xdist workers run the tests (1 without xdist)."""
    return max(int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")), 1)


def pytest_configure(config: pytest.Config) -> None:
    """Under k workers on c cores, each worker's simulations and torch (and their subprocesses')
    take c / k threads: beside a busy core, two threads cost more CPU than one for the same work
    (results/calibration/threads.txt), and torch's OpenMP threads spin: beside a busy core, 100
    episodes of team_ppo at n = 6 took 40.5 s on 2 torch threads, 19.3 s on one
    (results/perf/torch_threads.txt)."""
    if _workers() > 1:
        threads = str(max(default_threads() // _workers(), 1))
        os.environ.setdefault(THREADS_ENV, threads)
        os.environ.setdefault("OMP_NUM_THREADS", threads)  # read when torch loads
        if "torch" in sys.modules:  # a plugin loaded it first
            sys.modules["torch"].set_num_threads(int(os.environ["OMP_NUM_THREADS"]))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    items[:] = interleaved(items, _workers())
