r"""The dwell laws of the parts, estimated from the data's part labels (beyond the paper).

The labels are the split's: a sample is high (a burst) when v > threshold, else low (a gap).  A
sojourn is a maximal run of one label within a trajectory; the first and last run of each
trajectory are censored (their true lengths are unknown) and left out, as
:func:`symfall.patterns.dwell.dwell_times` leaves them out.

The estimate of each part's law (the ``mixture.chain`` law of :mod:`symfall.mixtures.semi_markov`):

* the empirical pmf of the durations below the tail start L, P(D = d) = #{D = d}/n for d < L,
* a geometric tail from L on, with the empirical mass #{D ≥ L}/n and the maximum-likelihood
  ratio ρ = m/(1 + m), m the mean excess of the tail's durations over L.

L is the m-th longest duration, m = max(5, ⌈n/10⌉) (at least 2): the tail holds the longest
tenth of the sojourns (at least five; none when they all last one step, ρ = 0 then).  Why a tail and not a cap at the longest duration seen: the longest
durations are each seen once, their empirical pmf is noise, and a cap would forbid every sojourn
longer than the longest of the fit's sample, which a prediction of a longer (or another) series
must allow; the geometric tail is the law of constant hazard, the two-state chain's, so it adds
one parameter and nothing beyond the data's memory.

The test of the geometric law (:func:`geometric_test`): Pearson's χ² of the geometric law (the
two-state chain's, p = 1/mean by maximum likelihood) on k = min(10, max(3, ⌊n/5⌋)) bins of about
equal probability under it (edges at its quantiles, the bins' probabilities exact for the discrete
law), k − 2 degrees of freedom (one parameter estimated): the expected counts stay near n/k ≥ 5
however few the sojourns, where a likelihood ratio against the empirical pmf would have as many
degrees of freedom as distinct durations and no χ² law.  ``geometric`` is False when its p-value
is below :data:`GEOMETRIC_LEVEL` for either part.  The test also records the sample's coefficient
of variation beside the geometric law's √(1 − p).  Durations in steps.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError

__all__ = ["GEOMETRIC_LEVEL", "MIN_SOJOURNS", "sojourns", "estimate_law", "geometric_test",
           "estimate_dwell_laws", "dwell_record"]

#: The level of the test of the geometric law.
GEOMETRIC_LEVEL = 0.01
#: The fewest uncensored sojourns of each part a law is estimated from.
MIN_SOJOURNS = 10
_ESTIMATOR = ("empirical pmf of the uncensored sojourns of the split's labels, geometric tail "
              "(maximum likelihood) over the longest tenth")


def _runs(high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lengths, labels) of the maximal runs of a boolean array, in order."""
    starts = np.r_[0, np.flatnonzero(np.diff(high.astype(np.int8))) + 1]
    return np.diff(np.r_[starts, high.size]), high[starts]


def sojourns(trajectories, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """(gaps, bursts): the uncensored sojourn lengths [steps] of the low (v <= threshold) and the
    high labels, pooled over the trajectories: each an array, or an iterable of consecutive
    chunks of one trajectory (arrays; a run that goes on from one chunk into the next is one)."""
    lengths, labels = [], []
    for x in trajectories:
        chunks = [x] if isinstance(x, np.ndarray) else x
        runs, kinds, open_run = [], [], None  # open_run: (label, length) of the last run so far
        for chunk in chunks:
            high = np.asarray(chunk, dtype=float).ravel() > threshold
            if high.size == 0:
                continue
            n, k = _runs(high)
            if open_run is not None and bool(k[0]) == open_run[0]:
                n = np.r_[n[0] + open_run[1], n[1:]]
            elif open_run is not None:
                runs.append(open_run[1])
                kinds.append(open_run[0])
            runs.extend(n[:-1].tolist())
            kinds.extend(k[:-1].tolist())
            open_run = (bool(k[-1]), int(n[-1]))
        if open_run is not None:
            runs.append(open_run[1])
            kinds.append(open_run[0])
        lengths.append(np.asarray(runs[1:-1], dtype=np.int64))
        labels.append(np.asarray(kinds[1:-1], dtype=bool))
    if not lengths:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    d, k = np.concatenate(lengths), np.concatenate(labels)
    return d[~k], d[k]


def estimate_law(durations) -> dict:
    """The law of one part (module docstring): ``pmf``, ``tail_ratio``, with ``n`` (sojourns),
    ``tail_start`` L, the sample's ``mean`` and ``cv`` [steps]."""
    d = np.asarray(durations, dtype=np.int64)
    n = d.size
    if n < MIN_SOJOURNS:
        raise SymfallError(f"too few sojourns to estimate a dwell law ({n} uncensored, need "
                           f"{MIN_SOJOURNS})")
    m = max(5, math.ceil(n / 10))
    L = max(2, int(np.sort(d)[n - m]))  # at least P(D = 1) in the pmf
    counts = np.bincount(d[d < L], minlength=L)[1:L]
    tail = d[d >= L]
    excess = float(np.mean(tail - L)) if tail.size else 0.0
    return {"pmf": (counts / n).tolist(), "tail_ratio": excess / (1.0 + excess), "n": int(n),
            "tail_start": L, "mean": float(d.mean()),
            "cv": float(d.std() / d.mean()) if n > 1 else None}


def geometric_test(durations) -> dict:
    """Pearson's χ² test of the geometric law on ``durations`` (module docstring):
    ``statistic``, ``df``, ``p_value``, ``bins``, the geometric law's ``p`` and its ``cv``."""
    from scipy.stats import chi2

    d = np.asarray(durations, dtype=np.int64)
    n = d.size
    p = 1.0 / float(d.mean())
    k = min(10, max(3, n // 5))
    q = 1.0 - p
    if not q > 0:  # every sojourn one step long: the geometric law of p = 1 itself
        return {"statistic": 0.0, "df": 1, "p_value": 1.0, "bins": 1, "p": p, "cv": 0.0}
    # edges e_i: the smallest durations with P(D <= e_i) >= i/k (P(D <= e) = 1 - q^e)
    edges = [0]
    for i in range(1, k):
        e = max(edges[-1] + 1, math.ceil(math.log1p(-i / k) / math.log(q)) if q > 0 else 1)
        edges.append(e)
    edges = sorted(set(edges))
    cdf = np.asarray([1.0 - q ** e for e in edges[1:]] + [1.0])
    expected = n * np.diff(np.r_[0.0, cdf])
    observed = np.diff(np.r_[0, np.searchsorted(np.sort(d), edges[1:], side="right"), n])
    bins = expected.size
    stat = float(np.sum((observed - expected) ** 2 / expected))
    df = max(1, bins - 2)
    return {"statistic": stat, "df": int(df), "p_value": float(chi2.sf(stat, df)),
            "bins": int(bins), "p": p, "cv": math.sqrt(q)}


def estimate_dwell_laws(trajectories, threshold: float) -> dict:
    """``parts.dwell``: each part's law (``gaps``: low, ``bursts``: high) with its test of the
    geometric law, and ``geometric`` (False when the test rejects it for either part at
    :data:`GEOMETRIC_LEVEL`)."""
    gaps, bursts = sojourns(trajectories, threshold)
    out: dict = {"estimator": _ESTIMATOR, "level": GEOMETRIC_LEVEL}
    for name, d in (("gaps", gaps), ("bursts", bursts)):
        law = estimate_law(d)
        out[name] = {**law, "geometric_test": geometric_test(d)}
    out["geometric"] = bool(all(out[k]["geometric_test"]["p_value"] >= GEOMETRIC_LEVEL
                                for k in ("gaps", "bursts")))
    return out


def dwell_record(trajectories, threshold: float) -> dict:
    """``{"dwell": …}`` (:func:`estimate_dwell_laws`) for the model file's ``parts``, or
    ``{"dwell_error": why}`` when a part has too few sojourns."""
    try:
        return {"dwell": estimate_dwell_laws(trajectories, threshold)}
    except SymfallError as exc:
        return {"dwell_error": str(exc)}
