r"""The dwell laws of the parts, estimated from the data's part labels (beyond the paper).

The labels are the split's: a sample is high (a burst) when v > threshold, else low (a gap).  A
sojourn is a maximal run of one label within a trajectory; the first and last run of each
trajectory are censored (their true lengths are unknown) and left out, as
:func:`symfall.patterns.dwell.dwell_times` leaves them out.

The estimate of each part's law (the ``mixture.chain`` law of :mod:`symfall.mixtures.semi_markov`):

* the empirical pmf of the durations below the tail start L, P(D = d) = #{D = d}/n for d < L,
* a geometric tail from L on, with the empirical mass #{D ≥ L}/n and the maximum-likelihood
  ratio ρ = m/(1 + m), m the mean excess of the tail's durations over L.

L is the m-th longest duration, m = max(5, ⌈n/10⌉): the tail holds the longest tenth of the
sojourns (at least five).  Why a tail and not a cap at the longest duration seen: the longest
durations are each seen once, their empirical pmf is noise, and a cap would forbid every sojourn
longer than the longest of the fit's sample, which a prediction of a longer (or another) series
must allow; the geometric tail is the law of constant hazard, the two-state chain's, so it adds
one parameter and nothing beyond the data's memory.

The test of the geometric law (:func:`geometric_test`): the geometric law (the two-state chain's,
p = 1/mean by maximum likelihood) is nested in this one (pmf = p(1 − p)^{d−1}, ρ = 1 − p), so
2 (ℓ_pmf − ℓ_geometric) is asymptotically χ² with L − 1 degrees of freedom (L − 1 pmf entries and
ρ against p); ``geometric`` is False when its p-value is below :data:`GEOMETRIC_LEVEL` for either
part.  Durations in steps.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError

__all__ = ["GEOMETRIC_LEVEL", "MIN_SOJOURNS", "sojourns", "estimate_law", "geometric_test",
           "estimate_dwell_laws"]

#: The level of the test of the geometric law.
GEOMETRIC_LEVEL = 0.01
#: The fewest uncensored sojourns of each part a law is estimated from.
MIN_SOJOURNS = 10
_ESTIMATOR = ("empirical pmf of the uncensored sojourns of the split's labels, geometric tail "
              "(maximum likelihood) over the longest tenth")


def sojourns(trajectories, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """(gaps, bursts): the uncensored sojourn lengths [steps] of the low (v <= threshold) and the
    high labels, pooled over the trajectories (a list of arrays)."""
    gaps, bursts = [], []
    for x in trajectories:
        high = np.asarray(x, dtype=float).ravel() > threshold
        if high.size == 0:
            continue
        starts = np.r_[0, np.flatnonzero(np.diff(high.astype(np.int8))) + 1]
        lengths = np.diff(np.r_[starts, high.size])[1:-1]
        kind = high[starts][1:-1]
        gaps.append(lengths[~kind])
        bursts.append(lengths[kind])
    cat = (lambda a: np.concatenate(a).astype(np.int64) if a else np.zeros(0, dtype=np.int64))
    return cat(gaps), cat(bursts)


def estimate_law(durations) -> dict:
    """The law of one part (module docstring): ``pmf``, ``tail_ratio``, with ``n`` (sojourns),
    ``tail_start`` L, the sample's ``mean`` and ``cv`` [steps]."""
    d = np.asarray(durations, dtype=np.int64)
    n = d.size
    if n < MIN_SOJOURNS:
        raise SymfallError(f"too few sojourns to estimate a dwell law ({n} uncensored, need "
                           f"{MIN_SOJOURNS})")
    m = max(5, math.ceil(n / 10))
    L = int(np.sort(d)[n - m])
    counts = np.bincount(d[d < L], minlength=L)[1:L]
    tail = d[d >= L]
    excess = float(np.mean(tail - L))
    return {"pmf": (counts / n).tolist(), "tail_ratio": excess / (1.0 + excess), "n": int(n),
            "tail_start": L, "mean": float(d.mean()),
            "cv": float(d.std() / d.mean()) if n > 1 else None}


def _loglik_law(d: np.ndarray, law: dict) -> float:
    """ℓ of durations ``d`` under a law of :func:`estimate_law` (module docstring)."""
    L, rho = law["tail_start"], law["tail_ratio"]
    pmf = np.asarray(law["pmf"], dtype=float)
    head = d[d < L]
    tail = d[d >= L]
    ell = float(np.sum(np.log(pmf[head - 1])))
    if tail.size:
        ell += tail.size * math.log(tail.size / d.size) + tail.size * math.log(1 - rho)
        ell += float(np.sum(tail - L)) * (math.log(rho) if rho > 0 else 0.0)
    return ell


def geometric_test(durations, law: dict | None = None) -> dict:
    """The likelihood-ratio test of the geometric law against ``law`` (module docstring):
    ``statistic``, ``df``, ``p_value`` and the geometric law's ``p``."""
    from scipy.stats import chi2

    d = np.asarray(durations, dtype=np.int64)
    law = law or estimate_law(d)
    p = 1.0 / float(d.mean())
    ell_geo = d.size * math.log(p) + float(np.sum(d - 1)) * (math.log1p(-p) if p < 1 else 0.0)
    stat = max(0.0, 2.0 * (_loglik_law(d, law) - ell_geo))
    df = max(1, law["tail_start"] - 1)
    return {"statistic": stat, "df": int(df), "p_value": float(chi2.sf(stat, df)), "p": p}


def estimate_dwell_laws(trajectories, threshold: float) -> dict:
    """``parts.dwell``: each part's law (``gaps``: low, ``bursts``: high) with its test of the
    geometric law, and ``geometric`` (False when the test rejects it for either part at
    :data:`GEOMETRIC_LEVEL`)."""
    gaps, bursts = sojourns(trajectories, threshold)
    out: dict = {"estimator": _ESTIMATOR, "level": GEOMETRIC_LEVEL}
    for name, d in (("gaps", gaps), ("bursts", bursts)):
        law = estimate_law(d)
        out[name] = {**law, "geometric_test": geometric_test(d, law)}
    out["geometric"] = bool(all(out[k]["geometric_test"]["p_value"] >= GEOMETRIC_LEVEL
                                for k in ("gaps", "bursts")))
    return out
