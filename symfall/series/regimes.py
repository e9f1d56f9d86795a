r"""The persistence κ of the velocity's regimes: a two-state hidden Markov model (issue 13).

Beyond the paper.  The regime-switching soft-Lasso model (:mod:`symfall.symbolic.regimes`) draws
the noise's part (low or high) from a two-state Markov chain with stationary share w of the low
part and persistence κ = 1 − p − q, p = P(low → high) = (1 − w)(1 − κ), q = P(high → low) =
w(1 − κ).  This module estimates κ from a velocity series and its two parts
(:func:`symfall.series.parts.two_parts`), with w fixed to the parts' weight.

Method, and why.  A two-state hidden Markov model on the velocity, the two parts as emission laws
(Gaussian with each part's mean and variance), the likelihood computed by the scaled forward
algorithm from the stationary start, maximised over κ alone (1-D, w fixed):

* In the paper's model the noise's law *is* the velocity's two-part law (newmainresult reads
  η = v − v̄, and Example 2 matches the mixture to the parts of v), so the chain's regimes are the
  velocity's regimes and their persistence is read on v directly, no fitted ε needed (ε is solved
  later, by ``symfall match``, from the κ found here).
* The HMM uses every sample, not only the crossings of the split: a short dip across the threshold
  inside a long regime is weighed by its likelihood under both parts instead of being counted as
  two regime changes, which is what makes raw dwell times at the split too short.
* One parameter, w fixed: a 1-D maximisation on a grid in log(1 − κ) (κ near 1 is where the data
  is) refined twice, vectorised over the grid — cheap (a few passes over the series) and robust
  (no local optimiser, no starting value).
* Gaussian emissions have full support (no sample has zero likelihood under both parts, which
  the families' bounded supports could give) and only use the two moments every family of
  :mod:`symfall.mixtures` matches.

Standard error: 1/√(−ℓ''(κ̂)), the observed information of the HMM likelihood (a numerical second
derivative).  It is the error of κ̂ for a series that follows the HMM.  The recursion's smoothing
makes a velocity correlated within a regime, which this HMM ignores: on such a series κ̂ also
absorbs the recursion's own memory (a few steps), a bias small when the dwell times 1/p, 1/q are
long compared with it, and the standard error is then optimistic.  Measured: a 40 000-step
velocity of the chain-driven recursion at the shipped benchmark's fitted ω², λ, k² and uniform
mixture with κ = 0.98 gives κ̂ within its standard error of κ (a test); the iid model's velocity
(κ = 0) at the same parameters gives κ̂ ≈ 0.84, the recursion's memory alone, well below the 0.98
the HMM finds on the shipped series.

Units: κ, p, q, w dimensionless (p, q per step); velocities in the data's unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import SymfallError

__all__ = ["ESTIMATOR", "ChainEstimate", "kappa_lower_bound", "hmm_log_likelihood",
           "estimate_chain"]

#: The estimator's name, recorded as ``chain.estimator`` / ``parts.chain.estimator``.
ESTIMATOR = "hmm-gaussian-parts"

_GRID = 64           # points per grid pass
_KAPPA_MAX = 1 - 1e-9  # the largest κ searched (dwell times up to 1e9 steps)


def kappa_lower_bound(weight: float) -> float:
    """The smallest admissible κ for a chain of stationary share w: max(−w/(1−w), −(1−w)/w)
    (so that p = (1−w)(1−κ) and q = w(1−κ) are probabilities)."""
    w = float(weight)
    if not (math.isfinite(w) and 0 < w < 1):
        raise SymfallError(f"the chain's weight w must be in (0, 1), got {weight!r}")
    return max(-w / (1 - w), -(1 - w) / w)


@dataclass(frozen=True)
class ChainEstimate:
    """κ̂ and its standard error, with the implied p, q (per step) for the parts' weight w."""

    kappa: float
    se: float
    weight: float
    log_likelihood: float
    n: int

    @property
    def p(self) -> float:
        """P(low → high) = (1 − w)(1 − κ)."""
        return (1 - self.weight) * (1 - self.kappa)

    @property
    def q(self) -> float:
        """P(high → low) = w(1 − κ)."""
        return self.weight * (1 - self.kappa)

    def to_dict(self) -> dict:
        """The model file's ``parts.chain`` object (docs/model-file.md); ``se`` null when ℓ is not
        curved at κ̂ (a maximum on the boundary)."""
        return {"kappa": self.kappa, "p": self.p, "q": self.q, "estimator": ESTIMATOR,
                "se": self.se if math.isfinite(self.se) else None,
                "log_likelihood": self.log_likelihood, "n": self.n}


def _emissions(v: np.ndarray, parts: Mapping) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scaled likelihoods (a0, a1) of each sample under the low and high part, and log scales."""
    try:
        m = [float(parts["m1"]), float(parts["m2"])]
        var = [float(parts["var1"]), float(parts["var2"])]
    except (KeyError, TypeError, ValueError) as exc:
        raise SymfallError(f"the chain estimate needs the parts' m1, var1, m2, var2 ({exc})") \
            from None
    floor = 1e-12 * max(float(np.var(v)), np.finfo(float).tiny)
    logs = []
    for mi, vi in zip(m, var):
        vi = max(vi, floor)
        logs.append(-0.5 * (v - mi) ** 2 / vi - 0.5 * math.log(2 * math.pi * vi))
    top = np.maximum(logs[0], logs[1])
    return np.exp(logs[0] - top), np.exp(logs[1] - top), top


def hmm_log_likelihood(v, parts: Mapping, kappas) -> np.ndarray:
    """ℓ(κ) of the series under the two-state HMM, for each κ in ``kappas`` (one pass).

    Scaled forward algorithm: π_n = P(s_n = low | v_{<n}), π_0 = w;
    c_n = π_n a0_n + (1 − π_n) a1_n, f_n = π_n a0_n / c_n, π_{n+1} = w(1 − κ) + κ f_n;
    ℓ = Σ log c_n + log-scales.
    """
    v = np.asarray(v, dtype=float).ravel()
    w = float(parts["weight"])
    kap = np.asarray(kappas, dtype=float).ravel()
    a0, a1, top = _emissions(v, parts)
    base = w * (1 - kap)
    pi = np.full(kap.shape, w)
    scales = np.empty((v.size, kap.size))
    for n in range(v.size):
        low = pi * a0[n]
        c = low + (1 - pi) * a1[n]
        scales[n] = c
        pi = base + kap * (low / c)
    return np.log(scales).sum(axis=0) + float(top.sum())


def _grid(lo: float, hi: float) -> np.ndarray:
    """κ points between lo and hi, even in log(1 − κ)."""
    t = np.linspace(math.log1p(-lo), math.log1p(-hi), _GRID)
    return -np.expm1(t)


def estimate_chain(v, parts: Mapping) -> ChainEstimate:
    """κ̂ maximising the HMM likelihood (module docstring), w = ``parts["weight"]`` fixed.

    Two grid passes in log(1 − κ) (the second between the first's neighbours of its best point),
    a parabola through the best three points, and the standard error from the second difference
    of ℓ at κ̂.  Raises :class:`SymfallError` for fewer than 2 samples or bad parts.
    """
    v = np.asarray(v, dtype=float).ravel()
    if v.size < 2 or not np.all(np.isfinite(v)):
        raise SymfallError("the chain estimate needs at least 2 finite velocities")
    w = float(parts.get("weight", float("nan")))
    lo = kappa_lower_bound(w)
    grid = _grid(lo + 1e-9 * (1 - lo), _KAPPA_MAX)
    for _ in range(2):
        ll = hmm_log_likelihood(v, parts, grid)
        i = int(np.argmax(ll))
        grid = _grid(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)])
    ll = hmm_log_likelihood(v, parts, grid)
    i = int(np.clip(np.argmax(ll), 1, grid.size - 2))
    kappa = _parabola_peak(grid[i - 1:i + 2], ll[i - 1:i + 2])
    h = 0.02 * min(1 - kappa, kappa - lo)  # ℓ varies on the scale of the distance to a bound
    l3 = hmm_log_likelihood(v, parts, [kappa - h, kappa, kappa + h])
    second = l3[0] - 2 * l3[1] + l3[2]
    resolved = h > 0 and second < -1e-10 * (abs(l3[1]) + 1)  # above ℓ's rounding
    se = 1 / math.sqrt(-second / h**2) if resolved else math.inf
    return ChainEstimate(float(kappa), float(se), w, float(l3[1]), int(v.size))


def _parabola_peak(x: np.ndarray, y: np.ndarray) -> float:
    """The vertex of the parabola through three points, kept inside [x0, x2] (else the best x)."""
    d1, d2 = (y[1] - y[0]) / (x[1] - x[0]), (y[2] - y[1]) / (x[2] - x[1])
    a = (d2 - d1) / (x[2] - x[0])
    if a < 0:
        peak = 0.5 * (x[0] + x[1]) - d1 / (2 * a)
        if min(x[0], x[2]) <= peak <= max(x[0], x[2]):
            return float(peak)
    return float(x[int(np.argmax(y))])
