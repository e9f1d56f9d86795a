"""The ADF and drift tests on long series (docs/paper.md §1: the stationary regime the fit
assumes): the regression from sums of lagged products equals the one on the design matrix."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.signal import lfilter

from symfall.learning.stationarity import adf_test, drift_test


def _direct_adf(y: np.ndarray, p: int) -> tuple[float, float]:
    """(ρ, t statistic) of the ADF regression with p lags, by QR of the explicit design."""
    ys = (y - y.mean()) / y.std()
    dy = np.diff(ys)
    x = np.column_stack([np.ones(dy.size - p), ys[p:-1]]
                        + [dy[p - i:dy.size - i] for i in range(1, p + 1)])
    q, r = np.linalg.qr(x)
    c = np.linalg.solve(r, q.T @ dy[p:])
    e = dy[p:] - x @ c
    rinv = np.linalg.inv(r)
    se = math.sqrt(e @ e / (len(e) - x.shape[1]) * (rinv[1] @ rinv[1]))
    return float(c[1]), float(c[1] / se)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), a1=st.floats(-0.9, 0.9), a2=st.floats(-0.5, 0.0),
       unit_root=st.booleans())
def test_long_series_adf_equals_the_design_matrix_regression(seed, a1, a2, unit_root):
    # n = 200 000: the design is 2·10⁵ × (p + 2) > 4·10⁵ entries, the sufficient-statistics path
    rng = np.random.default_rng(seed)
    x = lfilter([1.0], [1.0, -a1, -a2], rng.normal(size=200_000))
    y = np.cumsum(x) if unit_root else 3.0 + x
    r = adf_test(y)
    rho, stat = _direct_adf(y, r["lags"])
    assert r["rho"] == pytest.approx(rho, rel=1e-10)
    assert r["statistic"] == pytest.approx(stat, rel=1e-10)


def test_long_series_adf_picks_the_lag_of_smallest_aic():
    # AR(3) differences need lags: AIC over q ≤ p on the common sample t = p..n−2
    rng = np.random.default_rng(11)
    y = np.cumsum(lfilter([1.0], [1.0, -0.5, 0.3, -0.2], rng.normal(size=150_000)))
    r = adf_test(y)
    p = r["max_lags"]
    ys = (y - y.mean()) / y.std()
    dy = np.diff(ys)
    aic = []
    for q in range(p + 1):
        x = np.column_stack([np.ones(dy.size - p), ys[p:-1]]
                            + [dy[p - i:dy.size - i] for i in range(1, q + 1)])
        c, *_ = np.linalg.lstsq(x, dy[p:], rcond=None)
        e = dy[p:] - x @ c
        aic.append(len(e) * math.log(e @ e / len(e)) + 2 * (q + 2))
    assert r["lags"] == int(np.argmin(aic)) >= 3
    assert not r["passed"]  # a unit root


def test_long_series_drift_z_equals_the_newey_west_formula():
    rng = np.random.default_rng(2)
    y = 1.0 + lfilter([1.0], [1.0, -0.7], rng.normal(size=400_000))
    r = drift_test(y)

    def lrv(x):
        xc = x - x.mean()
        bw = int(4.0 * (x.size / 100.0) ** (2.0 / 9.0))
        acov = [np.dot(xc[j:], xc[:x.size - j]) / x.size for j in range(bw + 1)]
        return acov[0] + 2.0 * sum((1.0 - j / (bw + 1.0)) * acov[j] for j in range(1, bw + 1))

    a, b = y[:200_000], y[200_000:]
    z = (b.mean() - a.mean()) / math.sqrt(lrv(a) / a.size + lrv(b) / b.size)
    assert r["z"] == pytest.approx(z, rel=1e-10)
