"""The chain's simulated labels (regime_bootstrap.chain_path): the same path as spelling out
every dwell time, in memory of the path's own length even where a dwell lasts 10⁹ steps."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from symfall.learning.regime_bootstrap import chain_path


def _spelled_out(n, p, q, rng):
    """The path with every dwell spelled out in full (the definition), then cut at n."""
    high = bool(rng.random() >= q / (p + q))
    pieces, done = [], 0
    while done < n:
        cycles = int(n / (1 / p + 1 / q)) + 8
        low_d, high_d = rng.geometric(p, cycles), rng.geometric(q, cycles)
        pairs = np.column_stack([high_d, low_d] if high else [low_d, high_d]).ravel()
        pieces.append(np.repeat(np.tile([high, not high], cycles), pairs))
        done += int(pairs.sum())
    return np.concatenate(pieces)[:n]


@pytest.mark.parametrize("n, p, q", [(1, 0.5, 0.5), (1000, 0.01, 0.3), (5000, 0.2, 0.9),
                                     (3000, 1e-4, 1e-3), (200, 0.999, 0.999)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_same_labels_as_every_dwell_spelled_out(n, p, q, seed):
    got = chain_path(n, p, q, np.random.default_rng(seed))
    want = _spelled_out(n, p, q, np.random.default_rng(seed))
    np.testing.assert_array_equal(got, want)


def test_a_dwell_of_a_billion_steps_costs_the_path_only():
    tracemalloc.start()
    try:
        labels = chain_path(2000, 1e-9, 1e-9, np.random.default_rng(5))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert labels.shape == (2000,)
    assert peak < 10 << 20  # spelled out, 8 cycles of ~1e9 labels: gigabytes
