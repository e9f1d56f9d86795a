r"""The two parts and the regime chain's κ of a series read in chunks.

The parts (:func:`symfall.series.parts.two_parts` on the rows' velocities): Otsu's threshold
needs the whole sample's order statistics, which no chunked sum gives, so the rows' velocities
are read into one array (8 bytes a row, the fit's one array of the series' size) and sorted in
place; the threshold is then found in a scan of the sorted array by chunks with the running sum
carried, which is :func:`~symfall.series.parts.otsu_threshold`'s computation, bit for bit; each
part's mean, variance and range are read off the sorted array (equal to rounding: the one-shot
sums them in the series' order).

The chain (:func:`symfall.series.regimes.estimate_chain`): the HMM likelihood of each κ is a
product of 2 × 2 matrices over the rows, here multiplied block by block as the one-shot
multiplies them (the same blocks, the same pairwise products and rescalings, the same sum of the
emissions' log scales, emulating numpy's pairwise summation over the chunks), so ℓ(κ) is the
one-shot's bit for bit and the search (a grid, Brent's method, the second difference) finds the
same κ̂ and standard error.  Its constants are the one-shot's (a test compares the two).
"""

from __future__ import annotations

import math
from typing import Callable, Mapping

import numpy as np

from ..errors import SymfallError
from ..series.regimes import ChainEstimate, kappa_lower_bound

__all__ = ["sorted_rows", "stream_parts", "part_moments", "mean_var", "pairwise_sum",
           "stream_chain"]

_GRID = 8            # the one-shot's constants (symfall.series.regimes)
_KAPPA_MAX = 1 - 1e-9
_BLOCK = 1 << 15
_RESCALE_EVERY = 4
_LEAF = 1 << 20      # largest block np.sum is asked to sum in :func:`pairwise_sum`


def sorted_rows(stream) -> np.ndarray:
    """The rows' velocities (samples 1 … n − 2), sorted (in place: one array)."""
    x = stream.read(1, stream.n - 1)
    x.sort()
    return x


def _otsu_sorted(x: np.ndarray, size: int) -> float:
    """:func:`symfall.series.parts.otsu_threshold` of the sorted sample ``x``, by chunks."""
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
        j = int(np.argmax(between))
        if between[j] > best:
            best, k = between[j], lo + j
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


def stream_parts(x: np.ndarray, threshold: float | None, size: int) -> dict:
    """The model file's ``parts`` (:func:`symfall.series.parts.two_parts`) from the sorted rows'
    velocities ``x``, but for the parts' means and variances (:func:`part_moments`); threshold
    by Otsu unless given."""
    rule = "otsu" if threshold is None else "given"
    thr = _otsu_sorted(x, size) if threshold is None else float(threshold)
    if not math.isfinite(thr):
        raise SymfallError(f"the split threshold must be finite, got {threshold}")
    cut = int(np.searchsorted(x, thr, side="right"))  # low part: v ≤ threshold
    if cut == 0 or cut == x.size:
        raise SymfallError(f"the split at v = {thr:g} leaves one part empty (v ranges over "
                           f"[{x[0]:g}, {x[-1]:g}])")
    return {"threshold": thr, "rule": rule, "weight": cut / x.size, "m1": None, "var1": None,
            "m2": None, "var2": None, "range1": [float(x[0]), float(x[cut - 1])],
            "range2": [float(x[cut]), float(x[-1])], "n1": cut, "n2": int(x.size - cut)}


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


# --------------------------------------------------------------------------------------------
# The chain: the one-shot's forward products, block by block
# --------------------------------------------------------------------------------------------
def _emissions(v: np.ndarray, m, var, floor: float):
    logs = []
    for mi, vi in zip(m, var):
        vi = max(vi, floor)
        logs.append(-0.5 * (v - mi) ** 2 / vi - 0.5 * math.log(2 * math.pi * vi))
    top = np.maximum(logs[0], logs[1])
    e = np.exp(-np.abs(logs[1] - logs[0]))
    low = logs[0] >= logs[1]
    return np.where(low, 1.0, e), np.where(low, e, 1.0), top


def _product(b, a):
    out = np.empty((4, *a.shape[1:]))
    tmp = np.empty(a.shape[1:])
    for k, (i, j) in enumerate(((0, 0), (0, 1), (2, 0), (2, 1))):
        np.multiply(b[i], a[j], out=out[k])
        np.multiply(b[i + 1], a[j + 2], out=tmp)
        out[k] += tmp
    return out


def _rescaled(c, logs):
    scale = c.max(axis=0)
    c /= scale
    logs += np.log(scale).reshape(logs.size, -1).sum(axis=1)
    return c


def _tree_product(m, logs):
    level = 0
    while m.shape[2] > 1:
        half = m.shape[2] // 2
        odd = m[:, :, -1:] if m.shape[2] % 2 else None
        c = _product(m[:, :, 1:2 * half:2], m[:, :, 0:2 * half:2])
        level += 1
        if level % _RESCALE_EVERY == 0:
            _rescaled(c, logs)
        m = c if odd is None else np.concatenate([c, odd], axis=2)
    return _rescaled(m, logs)[:, :, 0]


class _Likelihood:
    """ℓ(κ) of the rows' velocities (read by ``rows(lo, hi)``) under the HMM of ``parts``."""

    def __init__(self, rows: Callable[[int, int], np.ndarray], n: int, parts: Mapping,
                 var_v: float, size: int):
        self.rows, self.n, self.w = rows, n, float(parts["weight"])
        self.m = [float(parts["m1"]), float(parts["m2"])]
        self.var = [float(parts["var1"]), float(parts["var2"])]
        self.floor = 1e-12 * max(var_v, np.finfo(float).tiny)
        self.size = max(_BLOCK, size - size % _BLOCK)
        self.top = pairwise_sum(n, lambda lo, hi: float(self._em(lo, hi)[2].sum()))

    def _em(self, lo: int, hi: int):
        return _emissions(self.rows(lo, hi), self.m, self.var, self.floor)

    def __call__(self, kappas) -> np.ndarray:
        w, kap = self.w, np.asarray(kappas, dtype=float).ravel()
        trans = (w + (1 - w) * kap, w * (1 - kap), (1 - w) * (1 - kap), 1 - w * (1 - kap))
        logs, total, last = np.zeros(kap.size), None, None
        for c0 in range(0, self.n, self.size):
            a0, a1, _ = self._em(c0, min(self.n, c0 + self.size))
            last = (a0[-1], a1[-1])
            for start in range(0, min(a0.size, self.n - 1 - c0), _BLOCK):
                end = min(start + _BLOCK, self.n - 1 - c0)
                m = np.empty((4, kap.size, end - start))
                for i, (t, a) in enumerate(zip(trans, (a0, a1, a0, a1))):
                    np.multiply.outer(t, a[start:end], out=m[i])
                block = _tree_product(m, logs)
                total = block if total is None else _rescaled(_product(block, total), logs)
        x = (np.full(kap.size, w), np.full(kap.size, 1 - w)) if total is None else \
            (total[0] * w + total[1] * (1 - w), total[2] * w + total[3] * (1 - w))
        return np.log(last[0] * x[0] + last[1] * x[1]) + logs + self.top


def stream_chain(rows: Callable[[int, int], np.ndarray], n: int, parts: Mapping, var_v: float,
                 size: int) -> ChainEstimate:
    """:func:`symfall.series.regimes.estimate_chain` of the n rows' velocities read by
    ``rows(lo, hi)`` (``var_v`` their variance, for the emissions' floor)."""
    from scipy.optimize import minimize_scalar

    if n < 2:
        raise SymfallError("the chain estimate needs at least 2 finite velocities")
    w = float(parts.get("weight", float("nan")))
    lo = kappa_lower_bound(w)
    ll = _Likelihood(rows, n, parts, var_v, size)
    grid = -np.expm1(np.linspace(math.log1p(-(lo + 1e-9 * (1 - lo))), math.log1p(-_KAPPA_MAX),
                                 _GRID))
    i = int(np.argmax(ll(grid)))
    k_lo, k_hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    t_lo, t_hi = sorted((math.log1p(-k_lo), math.log1p(-k_hi)))
    res = minimize_scalar(lambda t: -float(ll([-math.expm1(t)])[0]), bounds=(t_lo, t_hi),
                          method="bounded", options={"xatol": 1e-7})
    kappa = float(-math.expm1(res.x))
    h = 0.02 * min(1 - kappa, kappa - lo)
    l3 = ll([kappa - h, kappa, kappa + h])
    second = l3[0] - 2 * l3[1] + l3[2]
    resolved = h > 0 and second < -1e-10 * (abs(l3[1]) + 1)
    se = 1 / math.sqrt(-second / h**2) if resolved else math.inf
    return ChainEstimate(float(kappa), float(se), w, float(l3[1]), int(n))
