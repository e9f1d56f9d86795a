r"""The persistence κ of the velocity's regimes: a two-state hidden Markov model (beyond the paper).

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
* One parameter, w fixed: a 1-D maximisation in t = log(1 − κ) (κ near 1 is where the data is):
  a coarse grid over the whole admissible range (no starting value), then a bounded Brent search
  (``scipy.optimize.minimize_scalar``) between the best grid point's neighbours.
* The likelihood of one κ is a product of 2 × 2 matrices (the forward algorithm written as
  α_{n+1} = Pᵀ diag(a0_n, a1_n) α_n), which numpy multiplies pairwise in a tree, rescaling each
  product by its largest entry (all entries are ≥ 0, so nothing cancels and ℓ is exact to a few
  ulps): no Python loop over the samples, about 40 ms per κ for 10⁶ samples on a 2-core machine.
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

_GRID = 8            # points of the coarse grid in log(1 − κ)
_KAPPA_MAX = 1 - 1e-9  # the largest κ searched (dwell times up to 1e9 steps)
_BLOCK = 1 << 15     # samples per block of the matrix products (memory: 32 · K · _BLOCK bytes)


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
    e = np.exp(-np.abs(logs[1] - logs[0]))  # the smaller likelihood over the larger: one exp
    low = logs[0] >= logs[1]
    return np.where(low, 1.0, e), np.where(low, e, 1.0), top


def hmm_log_likelihood(v, parts: Mapping, kappas) -> np.ndarray:
    """ℓ(κ) of the series under the two-state HMM, for each κ in ``kappas``.

    The forward algorithm from the stationary start α_0 = (w, 1 − w): L = 1ᵀ D_{N−1} M_{N−2} ⋯ M_0
    α_0 with D_n = diag(a0_n, a1_n) the (scaled) emission likelihoods and M_n = Pᵀ D_n, Pᵀ =
    [[1 − p, q], [p, 1 − q]]; equal to the scaled recursion c_n = π_n a0_n + (1 − π_n) a1_n,
    π_{n+1} = w(1 − κ) + κ π_n a0_n / c_n, ℓ = Σ log c_n (+ the emissions' log scales).  The
    product is taken pairwise (:func:`_tree_product`), block by block.
    """
    v = np.asarray(v, dtype=float).ravel()
    return _log_likelihood(_emissions(v, parts), float(parts["weight"]), kappas)


def _log_likelihood(emissions, w: float, kappas) -> np.ndarray:
    """:func:`hmm_log_likelihood` from the emissions (a0, a1, log scales) of the series."""
    a0, a1, top = emissions
    kap = np.asarray(kappas, dtype=float).ravel()
    trans = (w + (1 - w) * kap, w * (1 - kap), (1 - w) * (1 - kap), 1 - w * (1 - kap))
    logs = np.zeros(kap.size)
    total = None
    for start in range(0, a0.size - 1, _BLOCK):
        end = min(start + _BLOCK, a0.size - 1)
        m = np.empty((4, kap.size, end - start))
        for i, (t, a) in enumerate(zip(trans, (a0, a1, a0, a1))):
            np.multiply.outer(t, a[start:end], out=m[i])
        block = _tree_product(m, logs)
        total = block if total is None else _rescaled(_product(block, total), logs)
    x = (np.full(kap.size, w), np.full(kap.size, 1 - w)) if total is None else \
        (total[0] * w + total[1] * (1 - w), total[2] * w + total[3] * (1 - w))
    return np.log(a0[-1] * x[0] + a1[-1] * x[1]) + logs + float(top.sum())


def _product(b: np.ndarray, a: np.ndarray, out: np.ndarray | None = None,
             tmp: np.ndarray | None = None) -> np.ndarray:
    """b @ a for stacks of 2 × 2 matrices stored as their entries (m00, m01, m10, m11), into
    ``out`` (shape (4, …)) with ``tmp`` (shape …) as scratch when given."""
    out = np.empty((4, *a.shape[1:])) if out is None else out
    tmp = np.empty(a.shape[1:]) if tmp is None else tmp
    for k, (i, j) in enumerate(((0, 0), (0, 1), (2, 0), (2, 1))):  # row of b, column of a
        np.multiply(b[i], a[j], out=out[k])
        np.multiply(b[i + 1], a[j + 2], out=tmp)
        out[k] += tmp
    return out


def _rescaled(c: np.ndarray, logs: np.ndarray) -> np.ndarray:
    """c divided by its largest entry per matrix; the logs of those scales summed into logs."""
    scale = c.max(axis=0)
    c /= scale
    logs += np.log(scale).reshape(logs.size, -1).sum(axis=1)
    return c


#: Tree levels between two rescalings: a product of two rescaled matrices has a largest entry of
#: at least the smallest transition probability (≥ 1e-10 for κ ≤ 1 − 1e-9 and w in (1e-3, 1))
#: times an emission's, so four levels stay far above the smallest double.
_RESCALE_EVERY = 4


def _tree_product(m: np.ndarray, logs: np.ndarray) -> np.ndarray:
    """M_{L−1} ⋯ M_0 for the (4, K, L) entries ``m`` of L matrices per κ (later on the left),
    multiplied pairwise level by level, rescaled (:func:`_rescaled`) every few levels and at
    the end."""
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


def _grid(lo: float, hi: float) -> np.ndarray:
    """κ points between lo and hi, even in log(1 − κ)."""
    t = np.linspace(math.log1p(-lo), math.log1p(-hi), _GRID)
    return -np.expm1(t)


def estimate_chain(v, parts: Mapping) -> ChainEstimate:
    """κ̂ maximising the HMM likelihood (module docstring), w = ``parts["weight"]`` fixed.

    A coarse grid in log(1 − κ), Brent's bounded search between the best grid point's neighbours,
    and the standard error from the second difference of ℓ at κ̂.  Raises :class:`SymfallError`
    for fewer than 2 samples or bad parts.
    """
    v = np.asarray(v, dtype=float).ravel()
    if v.size < 2 or not np.all(np.isfinite(v)):
        raise SymfallError("the chain estimate needs at least 2 finite velocities")
    w = float(parts.get("weight", float("nan")))
    lo = kappa_lower_bound(w)
    em = _emissions(v, parts)
    grid = _grid(lo + 1e-9 * (1 - lo), _KAPPA_MAX)
    ll = _log_likelihood(em, w, grid)
    i = int(np.argmax(ll))
    kappa = _brent(em, w, grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)])
    h = 0.02 * min(1 - kappa, kappa - lo)  # ℓ varies on the scale of the distance to a bound
    l3 = _log_likelihood(em, w, [kappa - h, kappa, kappa + h])
    second = l3[0] - 2 * l3[1] + l3[2]
    resolved = h > 0 and second < -1e-10 * (abs(l3[1]) + 1)  # above ℓ's rounding
    se = 1 / math.sqrt(-second / h**2) if resolved else math.inf
    return ChainEstimate(float(kappa), float(se), w, float(l3[1]), int(v.size))


def _brent(em, w: float, k_lo: float, k_hi: float) -> float:
    """The κ in [k_lo, k_hi] maximising ℓ, by Brent's bounded search in t = log(1 − κ)."""
    from scipy.optimize import minimize_scalar

    t_lo, t_hi = sorted((math.log1p(-k_lo), math.log1p(-k_hi)))
    res = minimize_scalar(lambda t: -float(_log_likelihood(em, w, [-math.expm1(t)])[0]),
                          bounds=(t_lo, t_hi), method="bounded",
                          options={"xatol": 1e-7})  # κ to 1e-7 (1 − κ): far below its error
    return float(-math.expm1(res.x))
