r"""The stationarity diagnostic of a series read in chunks (:mod:`symfall.learning.stationarity`).

A trajectory of at most ``memory_samples`` samples is read whole and tested by the one-shot
functions (the same numbers).  A longer one is tested from sums over chunks: the drift test from
each half's mean and its lagged products Σ xc_i xc_{i−j} (j ≤ the bandwidth), the ADF regression
from its normal equations (the sums of products of y_t and the lagged differences, which is how
the one-shot regresses a long trajectory too), the residual recomputed in a further pass when the
normal equations would cancel.  Sums over chunks equal the one-shot's to rounding.
"""

from __future__ import annotations

import numpy as np

from .stationarity import (adf_result, adf_test, bandwidth, drift_result, drift_test,
                           long_run_variance, normal_equations_solution, summary,
                           trajectory_record)

__all__ = ["MEMORY_SAMPLES", "stream_stationarity"]

#: Samples of a trajectory up to which it is read whole and tested by the one-shot functions.
MEMORY_SAMPLES = 1 << 23


def _dot(a, b) -> float:
    return float(np.einsum("i,i->", a, b))


def _mean(read, lo: int, hi: int, size: int) -> float:
    return float(sum(float(read(a, min(hi, a + size)).sum()) for a in range(lo, hi, size))
                 / (hi - lo))


def _lagged(read, lo: int, hi: int, lags: int, shift: float, size: int) -> np.ndarray:
    """S_j = Σ_{i = lo + j}^{hi − 1} (x_i − shift)(x_{i−j} − shift), j = 0 … lags."""
    out = np.zeros(lags + 1)
    for a in range(lo, hi, size):
        b = min(hi, a + size)
        x = read(max(lo, a - lags), b) - shift
        off = a - max(lo, a - lags)  # samples before the chunk
        for j in range(lags + 1):
            start = max(off, j)  # i − j ≥ lo
            out[j] += _dot(x[start:], x[start - j:x.size - j])
    return out


def _drift(read, n: int, size: int) -> dict:
    h = n // 2
    halves = ((0, h), (h, n))
    means = [_mean(read, a, b, size) for a, b in halves]
    bw = bandwidth(h)
    la = long_run_variance(_lagged(read, 0, h, bw, means[0], size), h, bw)
    bw2 = bandwidth(n - h)
    lb = long_run_variance(_lagged(read, h, n, bw2, means[1], size), n - h, bw2)
    return drift_result(means[0], means[1], la, lb, h, n - h, bw)


class _Standardised:
    """ys = (y − ȳ)/sd and its differences dy, read by ranges (the ADF regression's inputs)."""

    def __init__(self, read, n: int, size: int):
        self.read_y, self.n = read, n
        mean = _mean(read, 0, n, size)
        ss = sum(float(np.square(read(a, min(n, a + size)) - mean).sum())
                 for a in range(0, n, size))
        sd = float(np.sqrt(ss / n))
        self.mean, self.sd = mean, (sd if sd > 0 else 1.0)

    def ys(self, lo: int, hi: int) -> np.ndarray:
        return (self.read_y(lo, hi) - self.mean) / self.sd

    def dy(self, lo: int, hi: int) -> np.ndarray:
        """Δy_t = ys_{t+1} − ys_t for t = lo … hi − 1."""
        return np.diff(self.ys(lo, hi + 1))


def _normal_equations(z: _Standardised, p: int, start: int, size: int):
    """XᵀX, Xᵀ(Δy) and Σ Δy² of the ADF design with p lags, rows t = start … n − 2."""
    k, hi = p + 2, z.n - 1
    xtx, xty, yty = np.zeros((k, k)), np.zeros(k), 0.0
    for a in range(start, hi, size):
        b = min(hi, a + size)
        ys, dy = z.ys(a, b), z.dy(a - p, b)
        target = dy[p:]
        cols = [np.ones(b - a), ys] + [dy[p - i:dy.size - i] for i in range(1, p + 1)]
        for i in range(k):
            xty[i] += _dot(cols[i], target)
            for j in range(i, k):
                xtx[i, j] += _dot(cols[i], cols[j])
        yty += _dot(target, target)
    xtx = np.triu(xtx) + np.triu(xtx, 1).T
    return xtx, xty, yty


def _regression(z: _Standardised, p: int, start: int, size: int):
    """:func:`symfall.learning.stationarity._adf_regression` from sums over chunks."""
    xtx, xty, yty = _normal_equations(z, p, start, size)

    def residual(coef) -> float:
        rss = 0.0
        for a in range(start, z.n - 1, size):
            b = min(z.n - 1, a + size)
            ys, dy = z.ys(a, b), z.dy(a - p, b)
            x = np.column_stack([np.ones(b - a), ys] +
                                [dy[p - i:dy.size - i] for i in range(1, p + 1)])
            e = dy[p:] - x @ coef
            rss += float(e @ e)
        return rss

    return normal_equations_solution(xtx, xty, lambda: yty, z.n - 1 - start, residual)


def stream_stationarity(stream, size: int, memory_samples: int = MEMORY_SAMPLES) -> dict:
    """The model file's stationarity diagnostic of the stream's one trajectory."""
    n = stream.n
    if n <= memory_samples:
        y = stream.read(0, n)
        if np.ptp(y) == 0:
            return summary([trajectory_record(None, n, None, None)])
        return summary([trajectory_record(None, n, drift_test(y), adf_test(y))])
    z = _Standardised(stream.read, n, size)
    adf = adf_result(n, lambda p, start: _regression(z, p, start, size))
    return summary([trajectory_record(None, n, _drift(stream.read, n, size), adf)])
