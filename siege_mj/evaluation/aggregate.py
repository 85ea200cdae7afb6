"""Statistics across training seeds with rliable (Agarwal et al., 2021): the interquartile mean and
the mean with stratified-bootstrap 95 % intervals, the probability of improvement between two
algorithms, differences of means, and performance profiles.

Scores are arrays of shape (runs, tasks): one row per training seed, one column per episode set
(e.g. the random starts and the held-out sets), each entry that run's score on that set. The
bootstrap resamples runs within each task (rliable's stratified bootstrap), with a fixed seed so a
report is reproducible. rliable is imported inside the functions: it is part of the [sweep] extra.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

# Five runs a task have only 5**5 distinct resamples, so a few thousand replications pin the
# percentiles; arch's bootstrap costs about 0.6 ms a replication (rliable's own examples use 2,000
# for the probability of improvement).
BOOTSTRAP_REPS = 5_000
PAIR_REPS = 2_000
BOOTSTRAP_SEED = 0


def _rng() -> np.random.RandomState:
    """rliable's ``random_state``; numpy's global generator is seeded too, because arch's
    bootstraps draw from it in part whatever ``random_state`` says (two calls on the same scores
    gave different intervals until it was)."""
    np.random.seed(BOOTSTRAP_SEED)
    return np.random.RandomState(BOOTSTRAP_SEED)


def _check(scores: np.ndarray, name: str) -> np.ndarray:
    scores = np.asarray(scores, dtype=float)
    if scores.ndim != 2 or scores.shape[0] < 1 or scores.shape[1] < 1:
        raise ValueError(f"{name}: expected scores of shape (runs, tasks), got {scores.shape}")
    if not np.all(np.isfinite(scores)):
        raise ValueError(f"{name}: scores must be finite (a run without data has no score)")
    return scores


def interquartile_mean(scores: np.ndarray) -> float:
    """rliable's ``aggregate_iqm`` (scipy's ``trim_mean`` of a quarter at each end, over every
    entry), in the same numpy operations, so the same bits (``tests/test_aggregate.py``). scipy's
    array-API and NaN-policy wrapper costs about 0.4 ms a call, most of a report's bootstrap: the
    scores here are checked finite, which is all the wrapper handles."""
    flat = np.ravel(scores)
    cut = int(0.25 * flat.size)
    trimmed = np.partition(flat, (cut, flat.size - cut - 1))[cut : flat.size - cut]
    return float(np.mean(trimmed))


def iqm_and_mean(
    scores: Mapping[str, np.ndarray], reps: int = BOOTSTRAP_REPS
) -> dict[str, dict[str, Any]]:
    """Per algorithm: ``{"iqm": x, "iqm_ci95": [lo, hi], "mean": x, "mean_ci95": [lo, hi], "runs": n}``."""
    from rliable import library as rly
    from rliable import metrics

    checked = {name: _check(s, name) for name, s in scores.items()}
    points, intervals = rly.get_interval_estimates(
        checked,
        lambda x: np.array([interquartile_mean(x), metrics.aggregate_mean(x)]),
        reps=reps,
        random_state=_rng(),
    )
    return {
        name: {
            "runs": int(checked[name].shape[0]),
            "iqm": float(points[name][0]),
            "iqm_ci95": [float(intervals[name][0, 0]), float(intervals[name][1, 0])],
            "mean": float(points[name][1]),
            "mean_ci95": [float(intervals[name][0, 1]), float(intervals[name][1, 1])],
        }
        for name in checked
    }


def pairwise(
    scores: Mapping[str, np.ndarray], pairs: Sequence[tuple[str, str]], reps: int = PAIR_REPS
) -> dict[str, dict[str, Any]]:
    """For each (x, y): the probability that a run of x beats a run of y on a task (ties count
    half; rliable's ``probability_of_improvement``) and the difference of means x - y, each with
    its 95 % interval from independent stratified bootstraps of the two algorithms' runs."""
    from rliable import library as rly
    from rliable import metrics

    data = {f"{x} vs {y}": [_check(scores[x], x), _check(scores[y], y)] for x, y in pairs}
    p_points, p_intervals = rly.get_interval_estimates(
        data, metrics.probability_of_improvement, reps=reps, random_state=_rng()
    )
    d_points, d_intervals = rly.get_interval_estimates(
        data,
        lambda x, y: np.array([metrics.aggregate_mean(x) - metrics.aggregate_mean(y)]),
        reps=reps,
        random_state=_rng(),
    )
    return {
        key: {
            "probability_of_improvement": float(np.squeeze(p_points[key])),
            "probability_of_improvement_ci95": [float(v) for v in np.ravel(p_intervals[key])],
            "mean_difference": float(np.squeeze(d_points[key])),
            "mean_difference_ci95": [float(v) for v in np.ravel(d_intervals[key])],
        }
        for key in data
    }


def performance_profiles(
    scores: Mapping[str, np.ndarray], thresholds: np.ndarray, reps: int = 2_000
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """rliable's score-distribution profiles: per algorithm, the fraction of (run, task) scores
    above each threshold, and its 95 % interval band (shape (2, len(thresholds)))."""
    from rliable import library as rly

    checked = {name: _check(s, name) for name, s in scores.items()}
    _rng()  # create_performance_profile takes no random state: it seeds the global generator
    return rly.create_performance_profile(checked, thresholds, reps=reps)
