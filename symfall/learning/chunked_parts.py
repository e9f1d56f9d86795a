r"""The two parts of a series read in chunks (the chain: :mod:`symfall.learning.chunked`).

The parts (:func:`symfall.series.parts.two_parts` on the rows' velocities): the split
needs the whole sample's order statistics, which no chunked sum gives, so the rows' velocities
are read into one array (8 bytes a row, the fit's one array of the series' size) and sorted in
place; the threshold is then found in a scan of the sorted array by chunks with the running sum
carried, which is :func:`~symfall.series.parts.otsu_threshold`'s computation, bit for bit; each
part's mean, variance and range are read off the sorted array (equal to rounding: the one-shot
sums them in the series' order).

The split is :func:`symfall.series.parts.split_of` on the sorted array (the Gaussian mixture's
EM runs on a histogram of it, its quantiles read off the order, no copy), with this module's
Otsu scan.  The regimes' chain is the one-shot's, on the first samples
(:func:`symfall.learning.chain_estimate.innovation_lengths`), read back in order.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..errors import SymfallError

__all__ = ["sorted_rows", "stream_parts", "part_moments", "mean_var", "pairwise_sum"]

_LEAF = 1 << 20      # largest block np.sum is asked to sum in :func:`pairwise_sum`


def sorted_rows(stream) -> np.ndarray:
    """The rows' velocities (samples 1 … n − 2), sorted (in place: one array)."""
    x = stream.read(1, stream.n - 1)
    x.sort()
    return x


def _otsu_sorted(x: np.ndarray, size: int, within: tuple[float, float] | None = None) -> float:
    """:func:`symfall.series.parts.otsu_threshold` of the sorted sample ``x`` (both sides of
    the split inside ``within`` when given), by chunks."""
    n = x.size
    if n < 2 or x[0] == x[-1]:
        raise SymfallError("the two-part split needs at least two distinct velocities")
    mean = x.mean()
    carry, best, k = 0.0, -np.inf, 0
    for lo in range(0, n - 1, size):
        hi = min(n - 1, lo + size)  # splits after positions lo … hi − 1
        xc = x[lo:hi] - mean
        c = np.cumsum(np.concatenate([[carry], xc]))[1:]
        carry = c[-1]
        i = np.arange(lo + 1, hi + 1)
        w1 = i / n
        between = w1 * (1 - w1) * (c / i - (-c / (n - i))) ** 2
        between[x[lo + 1:hi + 1] == x[lo:hi]] = -np.inf
        if within is not None:
            between[(x[lo:hi] < within[0]) | (x[lo + 1:hi + 1] > within[1])] = -np.inf
        j = int(np.argmax(between))
        if between[j] > best:
            best, k = between[j], lo + j
    if not np.isfinite(best):
        raise SymfallError("no two distinct velocities to split between")
    mid = 0.5 * (x[k] + x[k + 1])
    return float(mid if x[k] <= mid < x[k + 1] else x[k])


def _selected_sum(rows, n: int, keep, f, size: int) -> tuple[float, int]:
    """(numpy's sum of f(v) over the rows' velocities v with keep(v), in the rows' order, as
    ``f(v[keep(v)]).sum()`` gives it; how many were kept), by chunks (:func:`pairwise_sum`)."""
    starts = list(range(0, n, size))
    counts = [int(np.count_nonzero(keep(rows(a, min(n, a + size))))) for a in starts]
    first = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    total = int(first[-1])

    def leaf(lo: int, hi: int) -> float:  # the kept values lo … hi − 1, by their chunks
        k = int(np.searchsorted(first, lo, side="right")) - 1
        parts = []
        while lo < hi:
            v = rows(starts[k], min(n, starts[k] + size))
            v = v[keep(v)]
            take = v[lo - first[k]:min(hi, first[k + 1]) - first[k]]
            parts.append(take)
            lo += take.size
            k += 1
        return float(f(np.concatenate(parts)).sum()) if parts else 0.0

    return (pairwise_sum(total, leaf) if total else 0.0), total


def mean_var(rows, n: int, keep, size: int) -> tuple[float, float]:
    """(mean, variance with ddof 0) of the kept rows' velocities, as numpy's ``mean()`` and
    ``var()`` of ``v[keep(v)]`` give them, bit for bit."""
    s, m = _selected_sum(rows, n, keep, lambda v: v, size)
    mean = np.float64(s) / m
    ss, _ = _selected_sum(rows, n, keep, lambda v: (v - mean) * (v - mean), size)
    return float(mean), float(np.float64(ss) / m)


def stream_parts(x: np.ndarray, split, size: int, variance: float) -> dict:
    """The model file's ``parts`` (:func:`symfall.series.parts.two_parts`) from the sorted rows'
    velocities ``x`` (``variance`` their variance), but for the parts' means and variances
    (:func:`part_moments`); ``split`` a method (``"mixture"``, ``"otsu"``) or a threshold."""
    from ..series.parts import split_of

    threshold, method = (None, split) if isinstance(split, str) else (split, "mixture")
    thr, info = split_of(x, threshold, method, presorted=True, variance=variance,
                         otsu=lambda v, within=None: _otsu_sorted(v, size, within))
    cut = int(np.searchsorted(x, thr, side="right"))  # low part: v ≤ threshold
    if cut == 0 or cut == x.size:
        raise SymfallError(f"the split at v = {thr:g} leaves one part empty (v ranges over "
                           f"[{x[0]:g}, {x[-1]:g}])")
    for name, a, b in (("low", 0, cut - 1), ("high", cut, x.size - 1)):
        if x[a] == x[b]:
            raise SymfallError(f"the split at v = {thr:g} leaves the {name} part with the one "
                               f"value v = {x[a]:g}; each part needs two distinct velocities")
    return {"threshold": thr, "rule": info["method"], "weight": cut / x.size, "m1": None,
            "var1": None, "m2": None, "var2": None, "range1": [float(x[0]), float(x[cut - 1])],
            "range2": [float(x[cut]), float(x[-1])], "n1": cut, "n2": int(x.size - cut),
            "split": info}


def part_moments(parts: dict, rows, n: int, size: int) -> dict:
    """``parts`` with each part's mean and variance, in the rows' order (as the one-shot)."""
    thr = parts["threshold"]
    parts["m1"], parts["var1"] = mean_var(rows, n, lambda v: v <= thr, size)
    parts["m2"], parts["var2"] = mean_var(rows, n, lambda v: v > thr, size)
    return parts


def pairwise_sum(n: int, leaf: Callable[[int, int], float]):
    """numpy's sum of n float64 (its pairwise summation) from ``leaf(lo, hi)``, the np.sum of
    elements lo … hi − 1 (or an array of such sums of several sequences): the recursion split
    where numpy splits it, leaves of at most 2²⁰, so the result is numpy's bit for bit."""
    most = max(_LEAF, 128)  # numpy sums up to 128 numbers in one unrolled loop, unsplit
    if n <= most:
        return leaf(0, n)

    def rec(lo: int, m: int):
        if m <= most:
            return leaf(lo, lo + m)
        half = m // 2
        half -= half % 8
        return rec(lo, half) + rec(lo + half, m - half)

    return rec(0, n)
