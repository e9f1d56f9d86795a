"""symfall.patterns.dwell.pooled_acf: the pooled autocorrelation of several trajectories is
γ(k)/γ(0) with γ(k) = Σ_j Σ_n (x_jn − m)(x_j,n+k − m) / Σ_j max(n_j − k, 0), m the pooled mean
(the FFT computes it), for trajectories of any length, shorter than the lags included."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from symfall.patterns.dwell import pooled_acf


def _direct(xs, max_lag):
    m = np.concatenate(xs).mean()
    num, den = np.zeros(max_lag + 1), np.zeros(max_lag + 1)
    for x in xs:
        d = x - m
        for k in range(max_lag + 1):
            if k < d.size:
                num[k] += np.dot(d[:d.size - k], d[k:])
                den[k] += d.size - k
    g = num / np.maximum(den, 1)
    return g / g[0]


@settings(max_examples=60, deadline=None)
@given(lengths=st.lists(st.integers(1, 90), min_size=1, max_size=4), max_lag=st.integers(1, 60),
       seed=st.integers(0, 2**32 - 1))
def test_pooled_acf_is_its_definition_for_any_lengths(lengths, max_lag, seed):
    rng = np.random.default_rng(seed)
    xs = [rng.normal(size=n).cumsum() for n in lengths]
    if np.ptp(np.concatenate(xs)) == 0:
        return
    got = pooled_acf(xs, max_lag)
    assert got.shape == (max_lag + 1,)
    np.testing.assert_allclose(got, _direct(xs, max_lag), rtol=1e-9, atol=1e-9)
