r"""A two-state hidden Markov model of part labels: the chain's likelihood and κ for draws V.

Beyond the paper (docs/paper.md §7).  The regime-switching noise draws the part (low or high) of
each V_n from a two-state Markov chain with stationary share w of the low part and persistence
κ = 1 − p − q, p = P(low → high) = (1 − w)(1 − κ), q = P(high → low) = w(1 − κ).  Given the labels
the draws are independent, so a sequence of draws V_n is a hidden Markov model whose emission
laws are the two parts (Gaussian with each part's mean and variance here: full support, and the
two moments every family of :mod:`symfall.mixtures` matches).  This module computes that model's
likelihood (:func:`hmm_log_likelihood`) and, for draws, the κ maximising it with w fixed
(:func:`hmm_kappa`).

It is the chain's likelihood of *draws*, not of a velocity: the velocity is the recursion's
smoothing of the draws, correlated within a regime, and read as draws its persistence would
include the recursion's own memory (κ̂ ≈ 0.84 on recursions driven by iid noise).  The fit
estimates κ on the draws the fitted recursion cannot explain, its innovations
(:mod:`symfall.learning.regimes`), with this likelihood.

The computation.  The likelihood of one κ is a product of 2 × 2 matrices (the forward algorithm
written as α_{n+1} = Pᵀ diag(a0_n, a1_n) α_n), which numpy multiplies pairwise in a tree,
rescaling each product by its largest entry (all entries are ≥ 0, so nothing cancels and ℓ is
exact to a few ulps): no Python loop over the samples, about 1.5 ms per κ for 40 000 samples.
The maximisation is 1-D in t = log(1 − κ) (κ near 1 is where the data often is): a coarse grid
over the whole admissible range, then a bounded Brent search between the best grid point's
neighbours.  Standard error: 1/√(−ℓ''(κ̂)), the observed information, with w and the parts held.

Units: κ, p, q, w dimensionless (p, q per step); velocities in the data's unit.
"""

from __future__ import annotations

import ctypes
import functools
import math
from dataclasses import dataclass
from importlib import resources
from typing import Mapping

import numpy as np

from ..errors import SymfallError

__all__ = ["ESTIMATOR", "ChainEstimate", "kappa_lower_bound", "hmm_log_likelihood",
           "emission_terms", "log_likelihood", "hmm_kappa", "forward_backward"]

#: The name of :func:`hmm_kappa`'s estimate (of draws V).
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
        """As a ``chain`` object (docs/model-file.md); ``se`` null when ℓ is not curved at κ̂
        (a maximum on the boundary)."""
        return {"kappa": self.kappa, "p": self.p, "q": self.q, "estimator": ESTIMATOR,
                "se": self.se if math.isfinite(self.se) else None,
                "log_likelihood": self.log_likelihood, "n": self.n}


def emission_terms(v: np.ndarray, parts: Mapping) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scaled likelihoods (a0, a1) of each sample under the low and high part (Gaussian, with
    ``parts``' m1, var1, m2, var2), and their log scales."""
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
    return log_likelihood(emission_terms(v, parts), float(parts["weight"]), kappas)


def log_likelihood(emissions, w: float, kappas) -> np.ndarray:
    """:func:`hmm_log_likelihood` from the emissions (a0, a1, log scales) of the series
    (:func:`emission_terms`), for each κ in ``kappas``."""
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


def hmm_kappa(v, parts: Mapping) -> ChainEstimate:
    """κ̂ of draws ``v`` maximising the HMM likelihood (module docstring), w = ``parts["weight"]``
    fixed.

    A coarse grid in log(1 − κ), Brent's bounded search between the best grid point's neighbours,
    and the standard error from the second difference of ℓ at κ̂.  Raises :class:`SymfallError`
    for fewer than 2 samples or bad parts.
    """
    v = np.asarray(v, dtype=float).ravel()
    if v.size < 2 or not np.all(np.isfinite(v)):
        raise SymfallError("the chain estimate needs at least 2 finite velocities")
    w = float(parts.get("weight", float("nan")))
    lo = kappa_lower_bound(w)
    em = emission_terms(v, parts)
    grid = _grid(lo + 1e-9 * (1 - lo), _KAPPA_MAX)
    ll = log_likelihood(em, w, grid)
    i = int(np.argmax(ll))
    kappa = _brent(em, w, grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)])
    h = 0.02 * min(1 - kappa, kappa - lo)  # ℓ varies on the scale of the distance to a bound
    l3 = log_likelihood(em, w, [kappa - h, kappa, kappa + h])
    second = l3[0] - 2 * l3[1] + l3[2]
    resolved = h > 0 and second < -1e-10 * (abs(l3[1]) + 1)  # above ℓ's rounding
    se = 1 / math.sqrt(-second / h**2) if resolved else math.inf
    return ChainEstimate(float(kappa), float(se), w, float(l3[1]), int(v.size))


def _brent(em, w: float, k_lo: float, k_hi: float) -> float:
    """The κ in [k_lo, k_hi] maximising ℓ, by Brent's bounded search in t = log(1 − κ)."""
    from scipy.optimize import minimize_scalar

    t_lo, t_hi = sorted((math.log1p(-k_lo), math.log1p(-k_hi)))
    res = minimize_scalar(lambda t: -float(log_likelihood(em, w, [-math.expm1(t)])[0]),
                          bounds=(t_lo, t_hi), method="bounded",
                          options={"xatol": 1e-7})  # κ to 1e-7 (1 − κ): far below its error
    return float(-math.expm1(res.x))


# --------------------------------------------------------------------------------------------
# Forward–backward: the labels' smoothed probabilities, for the EM of a switching model
# --------------------------------------------------------------------------------------------
def _normalised(c: np.ndarray) -> np.ndarray:
    """c over its largest entry per matrix, entries floored at 1e-250 (a product of nearly
    exclusive labels never underflows to zero)."""
    return np.maximum(c / np.maximum(c.max(axis=0), 1e-300), 1e-250)


def _prefix(a: np.ndarray) -> np.ndarray:
    """C[:, n] ∝ A_n ⋯ A_0 for the (4, T) entries ``a`` of T matrices (later on the left), each
    product rescaled by its largest entry (all entries ≥ 0: only the directions are kept).

    Blocked: the T matrices in about √T blocks of about √T; the prefix products within every
    block are taken together (a loop over the positions in a block, vectorised over the blocks),
    then the blocks' totals are chained (a loop over the blocks on 2 × 2 numbers), and each
    block's prefixes are multiplied by the product of the blocks before it: O(T) work and O(√T)
    Python steps."""
    t_len = a.shape[1]
    if t_len == 0:
        return a.copy()
    size = max(1, int(math.isqrt(t_len)))
    blocks = -(-t_len // size)
    m = np.tile(np.array([1.0, 0.0, 0.0, 1.0])[:, None], (1, blocks * size))
    m[:, :t_len] = a
    m = m.reshape(4, blocks, size)
    within = np.empty_like(m)
    within[:, :, 0] = _normalised(m[:, :, 0])
    for j in range(1, size):
        within[:, :, j] = _normalised(_product(m[:, :, j], within[:, :, j - 1]))
    before = np.empty((4, blocks))
    c = (1.0, 0.0, 0.0, 1.0)
    for b in range(blocks):
        before[:, b] = c
        t = within[:, b, -1]
        c = (t[0] * c[0] + t[1] * c[2], t[0] * c[1] + t[1] * c[3],
             t[2] * c[0] + t[3] * c[2], t[2] * c[1] + t[3] * c[3])
        top = max(c)
        c = tuple(max(x / top, 1e-250) for x in c)
    out = _normalised(_product(within, np.broadcast_to(before[:, :, None], within.shape)))
    return out.reshape(4, -1)[:, :t_len]


@functools.lru_cache(maxsize=None)
def _c_library():
    """The forward–backward of ``csrc/label_hmm.c``, compiled once into the kernel cache
    (:func:`symfall.compiling.compile_shared`), or None without a working compiler (the numpy
    reference then does the work: the same numbers, more slowly)."""
    from ..compiling import CompilerUnavailable, compile_shared

    src = resources.files("symfall.series").joinpath("csrc", "label_hmm.c").read_text("utf-8")
    try:
        path, _ = compile_shared({"label_hmm.c": src}, "label_hmm.c", "symfall-label-hmm",
                                 flags=_CFLAGS)
        lib = ctypes.CDLL(str(path))
    except (CompilerUnavailable, OSError):
        return None
    dp = ctypes.POINTER(ctypes.c_double)
    lib.symfall_forward_backward.restype = ctypes.c_int
    lib.symfall_forward_backward.argtypes = [ctypes.c_int64, dp, dp, ctypes.c_double,
                                             ctypes.c_double, dp, dp, dp, dp, dp, dp]
    return lib


#: The C library's flags: ISO C, no FP contraction (the numbers the same on every compiler).
_CFLAGS = ("-std=c99", "-O3", "-ffp-contract=off", "-fno-math-errno", "-fPIC", "-shared")


def _forward_backward_c(lib, log_e: np.ndarray, p: float, q: float):
    """(γ, transitions, log-likelihood) from the C library (the emissions scaled there as below),
    or None where a sum there is not a positive finite number."""
    dp = ctypes.POINTER(ctypes.c_double)
    log_e = np.ascontiguousarray(log_e, dtype=float)
    e, gamma = np.empty_like(log_e), np.empty_like(log_e)
    xi, ll = np.empty(4), np.empty(1)
    status = lib.symfall_forward_backward(
        log_e.shape[1], log_e[0].ctypes.data_as(dp), log_e[1].ctypes.data_as(dp), float(p),
        float(q), e[0].ctypes.data_as(dp), e[1].ctypes.data_as(dp), gamma[0].ctypes.data_as(dp),
        gamma[1].ctypes.data_as(dp), xi.ctypes.data_as(dp), ll.ctypes.data_as(dp))
    return None if status else (gamma, xi.reshape(2, 2), float(ll[0]))


def forward_backward(log_e: np.ndarray, p: float, q: float,
                     compiled: bool = True) -> tuple[np.ndarray, np.ndarray, float]:
    """The two-state chain's smoothing for one trajectory.

    ``log_e`` (2, T): each sample's log emission density under the low (0) and high (1) label;
    p = P(low → high), q = P(high → low), the first label from the stationary law
    (w = q/(p + q)).  Returns (γ (2, T), the smoothed label probabilities; the expected transition
    counts (2, 2), [from, to], summed over n; the log-likelihood).  The forward vectors
    α_n ∝ A_n ⋯ A_1 α_0 (A_n = diag(e_n) Pᵀ) and backward vectors β_n ∝ A_{n+1}ᵀ ⋯ A_{T−1}ᵀ 1
    are prefix products (:func:`_prefix`): no Python loop over the samples.  With ``compiled``
    (the default) and a working C compiler the same recursions run in C (``csrc/label_hmm.c``,
    the scaled forward and backward passes: about 35 ns a sample, the emissions' scaling
    included, against the prefix products' 300), equal to this numpy reference to rounding;
    ``compiled=False`` is the reference.
    """
    log_e = np.asarray(log_e, dtype=float)
    t_len = log_e.shape[1]
    if t_len < 2:
        raise SymfallError("the chain's smoothing needs at least 2 samples")
    lib = _c_library() if compiled else None
    done = None if lib is None else _forward_backward_c(lib, log_e, p, q)
    if done is not None:
        return done
    top = log_e.max(axis=0)
    e = np.maximum(np.exp(log_e - top), 1e-280)  # no label impossible: the products stay > 0
    w = q / (p + q)
    trans = np.array([[1 - p, p], [q, 1 - q]])
    a = np.stack([e[0] * trans[0, 0], e[0] * trans[1, 0], e[1] * trans[0, 1], e[1] * trans[1, 1]])
    start = np.array([w * e[0, 0], (1 - w) * e[1, 0]])
    alpha = np.empty((2, t_len))
    alpha[:, 0] = start / start.sum()
    c = _prefix(a[:, 1:])
    x0, x1 = c[0] * alpha[0, 0] + c[1] * alpha[1, 0], c[2] * alpha[0, 0] + c[3] * alpha[1, 0]
    alpha[0, 1:], alpha[1, 1:] = x0 / (x0 + x1), x1 / (x0 + x1)
    pred = np.stack([trans[0, 0] * alpha[0, :-1] + trans[1, 0] * alpha[1, :-1],   # P(label n |
                     trans[0, 1] * alpha[0, :-1] + trans[1, 1] * alpha[1, :-1]])  # samples < n)
    loglik = math.log(start.sum()) + float(np.log((e[:, 1:] * pred).sum(axis=0)).sum())
    b = _prefix(np.stack([a[0], a[2], a[1], a[3]])[:, :0:-1])  # Aᵀ, latest first
    b0, b1 = b[0] + b[1], b[2] + b[3]
    beta = np.full((2, t_len), 0.5)
    beta[0, :-1], beta[1, :-1] = (b0 / (b0 + b1))[::-1], (b1 / (b0 + b1))[::-1]
    gamma = alpha * beta
    gamma /= gamma.sum(axis=0)
    xi = alpha[:, None, :-1] * trans[:, :, None] * (e[:, 1:] * beta[:, 1:])[None, :, :]
    xi /= xi.sum(axis=(0, 1))
    return gamma, xi.sum(axis=2), loglik + float(top.sum())
