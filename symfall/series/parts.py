r"""The two parts of a velocity sample: where to split it, and each part's statistics.

The soft-Lasso model superposes two velocity distributions, a slow and a fast part (docs/paper.md
§4).  The split is a statistic of the series, found here by a two-component Gaussian mixture
(:func:`mixture_split`, the default), started from Otsu's threshold (:func:`otsu_threshold`) and
from a few quantile splits, the best likelihood kept.  The mixture says where the gap between
the parts is, [μ₁ + 2σ₁, μ₂ − 2σ₂] (beyond 97.7 % of each component), and Otsu's criterion
places the threshold within it; where the components overlap so much that there is no such gap,
the threshold is the mixture's decision boundary, the velocity between the two means where both
components are equally likely.  Otsu's criterion over the whole sample (the between-part
variance) is the paper's plain choice; when the fast part holds only a few per cent of the
samples and the slow part is broad, it cuts the slow part in two (on 13 of 40 seeds of the
benchmark generator, a high part of 30 % instead of 3 %), while the mixture's likelihood weighs
the fast part's own mode.  The decision boundary alone would sit close to the narrower
component (on parts of unequal widths it falls inside the wider part's tail).
:func:`two_parts` gives the model file's
``parts`` (weight, means, variances and ranges of both parts, velocities in the data's unit) and
``parts.split``, which method split, how separated the parts are, and Otsu's threshold beside it.

Separation: Ashman's D = √2 |μ₂ − μ₁| / √(σ₁² + σ₂²) of the two fitted components (D > 2: the
mixture is clearly bimodal) and the share of the mixture's mass on the wrong side of the
threshold (the split's misclassification rate under the fitted components).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError

__all__ = ["SPLIT_METHODS", "otsu_threshold", "mixture_split", "split_of", "two_parts"]

#: The split methods: the Gaussian mixture (default) or Otsu's threshold.
SPLIT_METHODS: tuple[str, ...] = ("mixture", "otsu")
#: Quantile splits that start the mixture's EM besides Otsu's threshold.
_STARTS = (0.5, 0.9, 0.97)
#: Histogram bins of the EM (the sample itself when it has fewer values).
_BINS = 1 << 14
_MAX_ITER, _TOL = 2000, 1e-10


def otsu_threshold(v, within: tuple[float, float] | None = None) -> float:
    """Otsu's threshold of the sample v (exact, on the sorted values, no histogram bins).

    Maximises the between-part variance w₁w₂(m₁ − m₂)² over every split between two distinct
    consecutive sorted values (both inside ``within`` = (lo, hi) when given); the threshold is
    the midpoint of that gap (low part: v ≤ threshold), or the gap's lower value when the midpoint
    is not representable strictly inside it.  SymfallError when no split is allowed.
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
    if within is not None:
        between[(x[:-1] < within[0]) | (x[1:] > within[1])] = -np.inf
    if not np.isfinite(between).any():
        raise SymfallError("no two distinct velocities to split between")
    k = int(np.argmax(between))
    mid = 0.5 * (x[k] + x[k + 1])
    # two neighbours closer than the float resolution (e.g. −5e−324 and 0): the midpoint rounds
    # onto the upper one and the high part would be empty; the lower value splits the same way
    return float(mid if x[k] <= mid < x[k + 1] else x[k])


def _binned(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(values, counts): the sample, or its histogram's bin centres when it is long."""
    if v.size <= _BINS:
        return v, np.ones(v.size)
    counts, edges = np.histogram(v, bins=_BINS)
    keep = counts > 0
    return (0.5 * (edges[:-1] + edges[1:]))[keep], counts[keep].astype(float)


def _em(x: np.ndarray, c: np.ndarray, low: np.ndarray, floor: float) -> tuple:
    """EM of two Gaussians on values ``x`` with counts ``c`` from the hard split ``low``:
    (log-likelihood, weights, means, variances, iterations)."""
    n = c.sum()
    r = low.astype(float)
    ll_old = -math.inf
    for it in range(1, _MAX_ITER + 1):
        nk = np.array([(c * r).sum(), (c * (1 - r)).sum()])
        if nk.min() <= 0:
            return -math.inf, None, None, None, it
        w = nk / n
        m = np.array([(c * r * x).sum(), (c * (1 - r) * x).sum()]) / nk
        s2 = np.maximum(np.array([(c * r * (x - m[0]) ** 2).sum(),
                                  (c * (1 - r) * (x - m[1]) ** 2).sum()]) / nk, floor)
        lg = [math.log(w[k]) - 0.5 * math.log(2 * math.pi * s2[k]) - 0.5 * (x - m[k]) ** 2 / s2[k]
              for k in range(2)]
        top = np.maximum(lg[0], lg[1])
        e0, e1 = np.exp(lg[0] - top), np.exp(lg[1] - top)
        r = e0 / (e0 + e1)
        ll = float((c * (top + np.log(e0 + e1))).sum())
        if ll - ll_old <= _TOL * abs(ll):
            break
        ll_old = ll
    return ll, w, m, s2, it


def _boundary(w, m, s2) -> float | None:
    """The velocity between the means where w₁N(t; μ₁, σ₁²) = w₂N(t; μ₂, σ₂²), or None."""
    a = 0.5 / s2[1] - 0.5 / s2[0]
    b = m[0] / s2[0] - m[1] / s2[1]
    c = (0.5 * m[1] ** 2 / s2[1] - 0.5 * m[0] ** 2 / s2[0]
         + math.log(w[0] / w[1]) - 0.5 * math.log(s2[0] / s2[1]))
    roots = [-c / b] if abs(a) < 1e-12 * (abs(b) + 1e-300) else \
        [r.real for r in np.roots([a, b, c]) if abs(r.imag) <= 1e-12 * (1 + abs(r.real))]
    inside = [float(r) for r in roots if m[0] < r < m[1]]
    return min(inside, key=lambda r: abs(r - 0.5 * (m[0] + m[1]))) if inside else None


def _normal_tail(z: float) -> float:
    """P(Z > z) for a standard normal Z."""
    return 0.5 * math.erfc(z / math.sqrt(2.0))


def _sorted_quantile(x: np.ndarray, q: float) -> float:
    """np.quantile(x, q) (its default, linear method) of the sorted sample ``x``, no copy."""
    h = (x.size - 1) * q
    lo = int(math.floor(h))
    hi = min(lo + 1, x.size - 1)
    return float(x[lo] + (h - lo) * (x[hi] - x[lo]))


def mixture_split(v, *, otsu: float | None = None, variance: float | None = None,
                  presorted: bool = False) -> dict:
    """The two-component Gaussian mixture's split of the sample ``v`` (module docstring).

    ``otsu`` (Otsu's threshold of ``v``), ``variance`` (its variance) and ``presorted`` (``v``
    is sorted) spare a large sample's copies: the chunked fit gives them.

    EM from Otsu's split and the quantile splits :data:`_STARTS` (on a histogram of 2¹⁴ bins for
    long samples), the largest likelihood kept, components ordered by mean.  Returns
    ``{"threshold", "weights", "means", "variances", "log_likelihood", "start", "separation",
    "misclassified"}``, ``threshold`` None when the components have no boundary between their
    means (no split).
    """
    v = np.asarray(v, dtype=float).ravel()
    otsu = otsu_threshold(v) if otsu is None else otsu
    x, c = _binned(v)
    floor = 1e-8 * float(np.var(v) if variance is None else variance)
    best, start = None, None
    quantile = _sorted_quantile if presorted else np.quantile
    for name, thr in [("otsu", otsu)] + [(f"quantile {q:g}", float(quantile(v, q)))
                                        for q in _STARTS]:
        fit = _em(x, c, x <= thr, floor)
        if fit[1] is not None and (best is None or fit[0] > best[0]):
            best, start = fit, name
    if best is None:
        return {"threshold": None, "start": None}
    ll, w, m, s2, _ = best
    order = np.argsort(m)
    w, m, s2 = w[order], m[order], s2[order]
    thr = _boundary(w, m, s2)
    out = {"threshold": thr, "weights": w.tolist(), "means": m.tolist(), "variances": s2.tolist(),
           "log_likelihood": ll, "start": start,
           "separation": float(math.sqrt(2.0) * (m[1] - m[0]) / math.sqrt(s2.sum()))}
    if thr is not None:
        sd = np.sqrt(s2)
        out["misclassified"] = float(w[0] * _normal_tail((thr - m[0]) / sd[0])
                                     + w[1] * _normal_tail((m[1] - thr) / sd[1]))
    return out


def _single_valued_part(v: np.ndarray, thr: float) -> bool:
    """True when the split at ``thr`` leaves a part with fewer than two distinct values."""
    low = v <= thr
    if low.all() or not low.any():
        return True
    return bool(np.max(v, where=low, initial=-np.inf) == v.min()
                or np.min(v, where=~low, initial=np.inf) == v.max())


def split_of(v: np.ndarray, threshold, method: str, *, otsu=otsu_threshold,
             variance: float | None = None, presorted: bool = False) -> tuple[float, dict]:
    """(threshold, ``parts.split``) for a given threshold or a method; ``otsu(v, within)`` the
    Otsu threshold (the chunked fit's by chunks), ``variance`` and ``presorted`` as
    :func:`mixture_split` takes them."""
    if threshold is not None:
        thr = float(threshold)
        if not math.isfinite(thr):
            raise SymfallError(f"the split threshold must be finite, got {threshold}")
        return thr, {"method": "given"}
    if method not in SPLIT_METHODS:
        raise SymfallError(f"unknown split method {method!r}; choose one of "
                           f"{', '.join(SPLIT_METHODS)}")
    otsu_of = otsu
    otsu = otsu_of(v)
    info = {"otsu_threshold": otsu, "otsu_weight": float(np.count_nonzero(v <= otsu) / v.size)}
    if method == "otsu":
        return otsu, {"method": "otsu", **info}
    mix = mixture_split(v, otsu=otsu, variance=variance, presorted=presorted)
    boundary = mix.pop("threshold")
    if boundary is None or not (v.min() <= boundary < v.max()):
        return otsu, {"method": "otsu", **info, "mixture": mix,
                      "note": "the Gaussian mixture has no boundary between its two means; "
                              "Otsu's threshold splits"}
    sd = np.sqrt(mix["variances"])
    gap = (float(mix["means"][0] + 2 * sd[0]), float(mix["means"][1] - 2 * sd[1]))
    try:
        thr, rule = otsu_of(v, gap), "otsu within the mixture's gap"
    except SymfallError:
        thr, rule = boundary, "the mixture's decision boundary (no gap)"
    if _single_valued_part(v, thr) and not _single_valued_part(v, otsu):
        return otsu, {"method": "otsu", **info, "mixture": mix,
                      "note": f"the Gaussian mixture's threshold {thr:g} leaves a part of one "
                              "value; Otsu's threshold splits"}
    return thr, {"method": "gaussian-mixture", **info, "mixture": {**mix, "boundary": boundary},
                 "gap": list(gap) if gap[0] < gap[1] else None, "threshold_rule": rule,
                 "separation": mix["separation"], "misclassified": mix.get("misclassified")}


def two_parts(v, threshold: float | None = None, method: str = "mixture") -> dict:
    """The model file's ``parts``: weight w of the low part v ≤ threshold, each part's mean,
    variance (ddof 0) and range, and ``split`` (which method split, the parts' separation);
    threshold by ``method`` (:data:`SPLIT_METHODS`) unless given."""
    v = np.asarray(v, dtype=float)
    thr, split = split_of(v.ravel(), threshold, method)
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
        "rule": split["method"],
        "weight": low.size / v.size,
        "m1": float(low.mean()), "var1": float(low.var()),
        "m2": float(high.mean()), "var2": float(high.var()),
        "range1": [float(low.min()), float(low.max())],
        "range2": [float(high.min()), float(high.max())],
        "n1": int(low.size), "n2": int(high.size),
        "split": split,
    }
