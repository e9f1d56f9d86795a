r"""The two parts of a velocity sample: Otsu's split and each part's statistics.

The soft-Lasso model superposes two velocity distributions, a slow and a fast part (docs/paper.md
§4).  The split is a statistic of the series: Otsu's threshold, computed exactly on the sorted
values (no histogram bins), separates the sample into the low part v ≤ threshold and the high part
v > threshold; :func:`two_parts` gives the model file's ``parts`` (weight, means, variances and
ranges of both parts, velocities in the data's unit).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError

__all__ = ["otsu_threshold", "two_parts"]


def otsu_threshold(v) -> float:
    """Otsu's threshold of the sample v (exact, on the sorted values, no histogram bins).

    Maximises the between-part variance w₁w₂(m₁ − m₂)² over every split between two distinct
    consecutive sorted values; the threshold is the midpoint of that gap (low part: v ≤ threshold),
    or the gap's lower value when the midpoint is not representable strictly inside it.
    """
    x = np.sort(np.asarray(v, dtype=float))
    n = x.size
    if n < 2 or x[0] == x[-1]:
        raise SymfallError("the two-part split needs at least two distinct velocities")
    xc = x - x.mean()
    c = np.cumsum(xc)[:-1]
    i = np.arange(1, n)  # size of the low part
    w1 = i / n
    m1 = c / i
    m2 = -c / (n - i)  # the total of xc is zero
    between = w1 * (1 - w1) * (m1 - m2) ** 2
    between[x[1:] == x[:-1]] = -np.inf  # only split between distinct values
    k = int(np.argmax(between))
    mid = 0.5 * (x[k] + x[k + 1])
    # two neighbours closer than the float resolution (e.g. −5e−324 and 0): the midpoint rounds
    # onto the upper one and the high part would be empty; the lower value splits the same way
    return float(mid if x[k] <= mid < x[k + 1] else x[k])


def two_parts(v, threshold: float | None = None) -> dict:
    """The model file's ``parts``: weight w of the low part v ≤ threshold, each part's mean,
    variance (ddof 0) and range; threshold by Otsu unless given."""
    v = np.asarray(v, dtype=float)
    rule = "otsu" if threshold is None else "given"
    thr = otsu_threshold(v) if threshold is None else float(threshold)
    if not math.isfinite(thr):
        raise SymfallError(f"the split threshold must be finite, got {threshold}")
    low, high = v[v <= thr], v[v > thr]
    if low.size == 0 or high.size == 0:
        raise SymfallError(
            f"the split at v = {thr:g} leaves one part empty (v ranges over "
            f"[{v.min():g}, {v.max():g}])"
        )
    for name, part in (("low", low), ("high", high)):
        if part.min() == part.max():  # a variance of 0: no distribution to superpose
            raise SymfallError(f"the split at v = {thr:g} leaves the {name} part with the one "
                               f"value v = {part[0]:g}; each part needs two distinct velocities")
    return {
        "threshold": thr,
        "rule": rule,
        "weight": low.size / v.size,
        "m1": float(low.mean()), "var1": float(low.var()),
        "m2": float(high.mean()), "var2": float(high.var()),
        "range1": [float(low.min()), float(low.max())],
        "range2": [float(high.min()), float(high.max())],
        "n1": int(low.size), "n2": int(high.size),
    }
