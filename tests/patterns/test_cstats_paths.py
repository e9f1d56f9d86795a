"""The fast paths of the C statistics (symfall_stats.h) against their definitions.

The histogram on a uniform grid takes a bin from the bin width alone unless the guess is within
2^-16 of a bin's edge; it must still be ``numpy.histogram`` exactly, for values on the edges,
one ulp either side, just inside the margin, outside the grid and not finite, and on grids that
are not uniform (where every value is placed by the edges).  The range is the exact min/max and
the first non-finite index.  A block whose sum overflows is not a non-finite value.  With a
given threshold and a W1 target the array pass takes the range in the accumulators' pass; the
errors come in the same order as before (the data's, then the threshold's).  Integer counts and
ranges are exact, so the tests compare exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symfall.errors import SymfallError
from symfall.patterns.cstats import HIST, CRunAccumulator, c_histogram, c_range
from symfall.patterns.statistics import pattern_statistics


def _adversarial(edges: np.ndarray, rng, n: int = 3000) -> np.ndarray:
    lo, hi = float(edges[0]), float(edges[-1])
    width = np.diff(edges)
    x = np.concatenate([
        rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), n),
        edges, np.nextafter(edges, np.inf), np.nextafter(edges, -np.inf),
        edges[:-1] + width * rng.uniform(0, 2e-5, width.size),   # inside the 2^-16 margin
        edges[1:] - width * rng.uniform(0, 2e-5, width.size),
        [np.nan, np.inf, -np.inf, 1e300, -1e300]])
    rng.shuffle(x)
    return x


def _numpy_counts(x, edges):
    return np.histogram(x[np.isfinite(x)], bins=edges)[0]


@settings(max_examples=40, deadline=None)
@given(st.floats(-1e6, 1e6), st.floats(-9, 4), st.sampled_from([1, 2, 3, 7, 64, 4096]),
       st.integers(0, 2**32 - 1), st.booleans())
def test_the_histogram_on_a_uniform_grid_is_numpys(lo, log_span, bins, seed, sort):
    edges = np.linspace(lo, lo + 10.0 ** log_span, bins + 1)
    if not edges[-1] > edges[0]:
        return
    rng = np.random.default_rng(seed)
    x = _adversarial(edges, rng)
    if sort:
        x.sort()
    counts = np.zeros(bins, dtype=np.int64)
    c_histogram(np.ascontiguousarray(x), edges, counts)
    assert np.array_equal(counts, _numpy_counts(x, edges))
    acc = CRunAccumulator(x.size, 0.0, 0.0, 1, 10, HIST, edges)
    acc.feed(x[:1001])
    acc.feed(x[1001:])
    wide = (edges[-1] - edges[0]) / bins > (abs(edges[0]) + abs(edges[-1])) * 2.0**-28
    assert acc.state.hist_uniform == 1 or not wide  # a degenerate grid: by the edges
    assert np.array_equal(acc.hist_counts, _numpy_counts(x, edges))


@pytest.mark.parametrize("kind", ["geometric", "random"])
def test_a_grid_that_is_not_uniform_is_placed_by_its_edges(kind):
    rng = np.random.default_rng(3)
    edges = (np.geomspace(1.0, 1e3, 301) if kind == "geometric"
             else np.cumsum(rng.exponential(size=301)))
    x = _adversarial(edges, rng)
    counts = np.zeros(300, dtype=np.int64)
    c_histogram(x, edges, counts)
    assert np.array_equal(counts, _numpy_counts(x, edges))
    acc = CRunAccumulator(x.size, 0.0, 0.0, 1, 10, HIST, edges)
    acc.feed(x)
    assert acc.state.hist_uniform == 0
    assert np.array_equal(acc.hist_counts, _numpy_counts(x, edges))


def test_the_range_is_exact_and_finds_the_first_non_finite_value():
    rng = np.random.default_rng(4)
    x = rng.normal(size=10_003) * 1e3
    x[[17, 5000]] = [-0.0, 0.0]
    lo, hi, bad = c_range(x, np.inf, -np.inf)
    assert (lo, hi, bad) == (x.min(), x.max(), -1)
    for where, value in [(0, np.nan), (10_002, np.inf), (4097, -np.inf)]:
        y = x.copy()
        y[where] = value
        assert c_range(y, np.inf, -np.inf)[2] == where


def test_an_overflowing_sum_is_not_a_non_finite_value():
    x = np.full(4096 * 3, 1e308)
    x[::2] = 1.7e308
    acc = CRunAccumulator(x.size, 0.0, 0.0, 1, 10)
    acc.feed(x)
    assert acc.state.bad == -1
    assert acc.value_range == (1e308, 1.7e308)
    with pytest.raises(SymfallError, match="too wide"):
        pattern_statistics(x, threshold=1.0, target=x[:10])
    x[5000] = np.nan
    acc = CRunAccumulator(x.size, 0.0, 0.0, 1, 10)
    acc.feed(x)
    assert acc.state.bad == 5000


def test_a_given_threshold_with_a_target_keeps_the_order_of_the_errors():
    x = np.linspace(0.0, 1.0, 1000)
    x[123] = np.nan
    for engine in ("c", "python"):
        with pytest.raises(SymfallError, match="non-finite value at step 123"):
            pattern_statistics(x, threshold="high", target=x[:10], engine=engine)
    y = np.linspace(0.0, 1.0, 1000)
    for engine in ("c", "python"):
        with pytest.raises(SymfallError, match="threshold must be a number"):
            pattern_statistics(y, threshold="high", target=y[:10], engine=engine)
    with pytest.raises(SymfallError, match="threshold must be a number"):
        pattern_statistics(x, threshold="high", engine="c")  # no target: the threshold first
