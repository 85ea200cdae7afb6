"""How many threads the simulation uses by default: ``SIEGE_MJ_THREADS``, else every core this
process may run on."""

from __future__ import annotations

import os

THREADS_ENV = "SIEGE_MJ_THREADS"


def default_threads() -> int:
    """Threads of the batched MuJoCo simulation, replay and calibration when none is given.

    ``SIEGE_MJ_THREADS`` (a positive integer) caps them, as ``OMP_NUM_THREADS`` does for OpenMP:
    for several processes sharing a machine, such as parallel test workers. Without it, the cores
    of this process's CPU affinity (a ``taskset`` or container limit), not all of the machine's.
    Results do not depend on it: each world is simulated alone.
    """
    text = os.environ.get(THREADS_ENV, "").strip()
    if text:
        try:
            value = int(text)
        except ValueError:
            value = 0
        if value < 1:
            raise ValueError(f"{THREADS_ENV} must be a positive integer, got {text!r}")
        return value
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # no affinity on this platform (macOS)
        return os.cpu_count() or 1
