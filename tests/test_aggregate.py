"""The seed statistics' own interquartile mean is rliable's, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from siege_mj.evaluation.aggregate import interquartile_mean

metrics = pytest.importorskip("rliable.metrics", reason="the [sweep] extra is not installed")


@pytest.mark.parametrize("shape", [(1, 1), (2, 1), (3, 2), (5, 3), (7, 4), (10, 1)])
def test_the_interquartile_mean_is_rliables_to_the_bit(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(sum(shape))
    for scores in (
        rng.uniform(size=shape),
        rng.integers(0, 3, size=shape) / 2.0,  # ties, as success rates of few episodes have
        np.round(rng.normal(size=shape), 1),
    ):
        assert interquartile_mean(scores) == metrics.aggregate_iqm(scores)
