r"""Dwell times above and below a split, their laws, distances between them, and the acf.

A *burst* is a maximal run of consecutive samples above the threshold; its duration is its number
of samples (steps); a *gap* is a maximal run at or below the threshold between two bursts.  Runs
cut by either end of a trajectory are censored and left out of the duration and gap samples
(they are counted in the burst rate, as :func:`symfall.patterns.statistics.pattern_statistics`
counts them).  Several trajectories (a list of arrays) are pooled: their runs together, the rate
over their steps together, and the autocorrelation γ(k)/γ(0) with γ(k) the mean of the lag-k
products of deviations from the pooled mean within each trajectory (the pattern statistics'
definition).

A geometric dwell law (the two-state chain's) of mean m has the coefficient of variation
√(1 − 1/m): near 1 for long dwells; :func:`dwell_summary` gives the sample's CV beside it.

Distances between two samples of dwell times: Wasserstein-1 (the mean absolute difference of
their quantile functions, in steps) and Kolmogorov–Smirnov (the largest difference of their
empirical distribution functions), both :mod:`scipy.stats`'.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["QUANTILES", "runs", "dwell_times", "burst_rate", "pooled_acf", "dwell_summary",
           "distances"]

#: The quantiles of the dwell-time tables.
QUANTILES: tuple[float, ...] = (0.1, 0.25, 0.5, 0.75, 0.9)


def _trajectories(v) -> list[np.ndarray]:
    if isinstance(v, np.ndarray) and v.ndim == 1:
        return [v.astype(float)]
    if isinstance(v, np.ndarray) and v.ndim == 2:
        return [row.astype(float) for row in v]
    return [np.asarray(x, dtype=float).ravel() for x in v]


def runs(v: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """(lengths, above) of the maximal runs of one trajectory: each run's length [steps] and
    whether it is above the threshold, in order."""
    above = np.asarray(v, dtype=float) > threshold
    if above.size == 0:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=bool)
    edges = np.flatnonzero(np.diff(above.astype(np.int8))) + 1
    starts = np.r_[0, edges]
    lengths = np.diff(np.r_[starts, above.size])
    return lengths, above[starts]


def dwell_times(v, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """(burst durations, gaps) [steps] of one trajectory or several (module docstring)."""
    dur, gap = [], []
    for x in _trajectories(v):
        lengths, above = runs(x, threshold)
        inner = slice(1, max(lengths.size - 1, 1))  # the censored first and last runs left out
        dur.append(lengths[inner][above[inner]])
        gap.append(lengths[inner][~above[inner]])
    return np.concatenate(dur).astype(int), np.concatenate(gap).astype(int)


def burst_rate(v, threshold: float) -> float:
    """Bursts (runs above the threshold, censored ones included) per 1000 steps."""
    count = steps = 0
    for x in _trajectories(v):
        lengths, above = runs(x, threshold)
        count += int(above.sum())
        steps += x.size
    return 1000.0 * count / steps if steps else math.nan


def pooled_acf(v, max_lag: int) -> np.ndarray:
    """γ(k)/γ(0) for k = 0 … max_lag (module docstring), by FFT within each trajectory."""
    xs = _trajectories(v)
    mean = sum(float(x.sum()) for x in xs) / sum(x.size for x in xs)
    num = np.zeros(max_lag + 1)
    den = np.zeros(max_lag + 1)
    for x in xs:
        d = x - mean
        n = d.size
        # at least 2n (no wrap-around) and max_lag + 1 (every lag; a trajectory shorter than
        # the lags contributes to those below its length only)
        size = 1 << int(math.ceil(math.log2(max(2 * n, max_lag + 1))))
        f = np.fft.rfft(d, size)
        full = np.fft.irfft(f * np.conj(f), size)[:max_lag + 1]
        k = np.arange(max_lag + 1)
        num += np.where(k < n, full, 0.0)
        den += np.maximum(n - k, 0)
    gamma = num / np.maximum(den, 1)
    return gamma / gamma[0]


def dwell_summary(times) -> dict:
    """n, mean, sd (ddof 0), CV, the quantiles :data:`QUANTILES` [steps] of a sample of dwell
    times, and the CV a geometric law of that mean would have, √(1 − 1/mean)."""
    t = np.asarray(times, dtype=float)
    if t.size == 0:
        return {"n": 0, "mean": None, "sd": None, "cv": None, "quantiles": None,
                "geometric_cv": None}
    mean, sd = float(t.mean()), float(t.std())
    return {"n": int(t.size), "mean": mean, "sd": sd, "cv": sd / mean if mean > 0 else None,
            "quantiles": [float(x) for x in np.quantile(t, QUANTILES)],
            "geometric_cv": math.sqrt(max(1 - 1 / mean, 0.0)) if mean >= 1 else None}


def distances(a, b) -> dict:
    """{"w1": Wasserstein-1 [steps], "ks": Kolmogorov–Smirnov} between two samples (None for an
    empty one)."""
    from scipy.stats import ks_2samp, wasserstein_distance

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size == 0 or b.size == 0:
        return {"w1": None, "ks": None}
    return {"w1": float(wasserstein_distance(a, b)), "ks": float(ks_2samp(a, b).statistic)}
