"""Eval JSON metrics from per-episode records: the Wilson interval, summaries, key orders.

Metric definitions (the paper gives none):

- ``success_rate``: fraction of episodes ending in ``captured``, with the 95% Wilson score interval;
- ``capture_time_s``: mean time to capture over the successful episodes;
- ``formation_time_s``: mean, over the episodes where it occurred, of the first time the
  encirclement holds (every neighbour angle within 360°/n ± tolerance with T inside the
  pursuers' polygon, :func:`siege_mj.task.capture.encircled`) — not merely "T inside the polygon":
  the paper scenario starts with T inside the triangle;
- ``path_length_m``: mean over episodes of the mean path length driven per pursuer;
- ``collision_rate``, ``escape_rate``, ``timeout_rate``, ``too_far_rate``: fractions of episodes
  with that outcome.

A time with no data (no success, no formation) is ``None`` (``null`` in JSON).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

Z_95 = 1.959963984540054  # two-sided 95% standard-normal quantile

# Keys of the Eval JSON, in the order they are written.
SUMMARY_KEYS = (
    "episodes",
    "success_rate",
    "success_rate_ci95",
    "capture_time_s",
    "formation_time_s",
    "path_length_m",
    "collision_rate",
    "escape_rate",
    "timeout_rate",
    "too_far_rate",
)
PER_EPISODE_KEYS = (
    "seed",
    "outcome",
    "success",
    "capture_time_s",
    "formation_time_s",
    "path_length_m",
    "steps",
)
# Outcome (task.OUTCOMES) counted by each rate key.
RATE_OUTCOMES = {
    "collision_rate": "collision",
    "escape_rate": "escaped",
    "timeout_rate": "timeout",
    "too_far_rate": "too_far",
}


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``successes / n`` (z = 1.96: 95%).

    0/n gives a lower bound of exactly 0 and n/n an upper bound of exactly 1.
    """
    if n <= 0:
        raise ValueError(f"the Wilson interval needs n >= 1 trials, got {n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, {n}], got {successes}")
    p = successes / n
    z2 = z * z
    denominator = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def _mean_or_none(values: Iterable[float | None]) -> float | None:
    data = [float(v) for v in values if v is not None]
    return float(np.mean(data)) if data else None


def episode_record(metrics: dict[str, Any]) -> dict[str, Any]:
    """One ``per_episode`` entry from a task's ``info["episode"]`` metrics (JSON-ready types)."""
    paths = metrics["path_length_m"]
    path = float(np.mean(paths)) if np.ndim(paths) else float(paths)
    capture = metrics["capture_time_s"]
    formation = metrics["formation_time_s"]
    return {
        "seed": int(metrics["seed"]),
        "outcome": str(metrics["outcome"]),
        "success": bool(metrics["success"]),
        "capture_time_s": None if capture is None else float(capture),
        "formation_time_s": None if formation is None else float(formation),
        "path_length_m": path,
        "steps": int(metrics["steps"]),
    }


def summarize(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The Eval JSON's summary keys (:data:`SUMMARY_KEYS`) from ``per_episode`` records."""
    n = len(records)
    if n == 0:
        raise ValueError("cannot summarize zero episodes")
    successes = sum(bool(r["success"]) for r in records)
    low, high = wilson_interval(successes, n)
    summary: dict[str, Any] = {
        "episodes": n,
        "success_rate": successes / n,
        "success_rate_ci95": [low, high],
        "capture_time_s": _mean_or_none(r["capture_time_s"] for r in records if r["success"]),
        "formation_time_s": _mean_or_none(r["formation_time_s"] for r in records),
        "path_length_m": float(np.mean([r["path_length_m"] for r in records])),
    }
    for key, outcome in RATE_OUTCOMES.items():
        summary[key] = sum(r["outcome"] == outcome for r in records) / n
    return summary
