r"""Moving-block bootstrap of the least-squares fit (β9 = 1): intervals of β and of ω², c, d.

Each replicate joins ⌈n/L⌉ blocks of L consecutive library rows (block length
:func:`block_length`, in samples), refits least squares with b9 = 1 (:func:`block_bootstrap`),
and maps the coefficients to the paper's β and to (ω², c, d) of (new-model1) by the
reformulation (docs/paper.md §1, §2); :func:`coefficient_intervals` gives percentile 95 %
intervals and standard errors.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import SymfallError

if TYPE_CHECKING:  # the fit's modules (CasADi) are imported when the intervals are computed
    from ..model import Model
    from ..series.reading import Series
    from .estimator import FitResult

__all__ = ["PAPER_BETAS", "block_length", "block_bootstrap", "coefficient_intervals"]

#: The paper's β that the reformulation reads, in its argument order.
PAPER_BETAS: tuple[str, ...] = ("beta9", "beta6", "beta3", "beta1")


def block_length(v: np.ndarray, n_rows: int, cutoff: float = 0.05) -> int:
    """Block length of the moving-block bootstrap (samples).

    The larger of n^(1/3) (the usual rate) and twice the first lag at which the velocity's
    autocorrelation falls below ``cutoff`` (so a block spans the series' memory), at most n/10.
    """
    x = np.asarray(v, dtype=float) - np.mean(v)
    n = x.size
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfft(x, nfft)
    acf = np.fft.irfft(f * np.conj(f), nfft)[: min(n, 5000)]
    acf = acf / acf[0]
    below = np.nonzero(np.abs(acf) < cutoff)[0]
    memory = int(below[0]) if below.size else acf.size
    return int(max(math.ceil(n_rows ** (1 / 3)), min(2 * memory, n_rows // 10), 2))


def block_bootstrap(theta: np.ndarray, fixed: int, replicates: int, block: int,
                    rng: np.random.Generator) -> np.ndarray:
    """Moving-block bootstrap replicates of the least-squares fit with coefficient ``fixed`` = 1.

    ``theta`` is Θᵀ (terms × rows).  Each replicate joins ⌈n/L⌉ blocks of L consecutive rows
    with uniformly drawn starts; its Gram matrix is a sum of block Gram matrices (prefix sums of
    the rows' outer products), and its coefficients solve G_ff b_f = −G_f,fixed (the normal
    equations of min ‖Θ b‖² with b_fixed = 1).  Returns an array (replicates, terms).
    """
    k, n = theta.shape
    if n < 2 * block:
        raise SymfallError(f"the bootstrap needs at least {2 * block} rows, got {n}")
    outer = (theta[:, None, :] * theta[None, :, :]).reshape(k * k, n)
    prefix = np.zeros((n + 1, k * k))
    np.cumsum(outer.T, axis=0, out=prefix[1:])
    blocks = int(math.ceil(n / block))
    starts = rng.integers(0, n - block + 1, size=(replicates, blocks))
    grams = (prefix[starts + block] - prefix[starts]).sum(axis=1).reshape(replicates, k, k)
    free = [i for i in range(k) if i != fixed]
    gff = grams[:, free][:, :, free]
    gf9 = grams[:, free, fixed]
    bf = -np.linalg.solve(gff, gf9[..., None])[..., 0]
    out = np.ones((replicates, k))
    out[:, free] = bf
    return out


def _rows_and_theta(series: Series, terms: list[str],
                    fit_result: FitResult | None) -> tuple[int, np.ndarray]:
    """(rows n, Θᵀ over ``terms``) of the unsmoothed series: the fit's own when it has them."""
    if (fit_result is not None and fit_result.derivatives.smooth is None
            and list(fit_result.model.fit["terms"]) == terms):
        return fit_result.derivatives.n, fit_result.theta
    from ..series.differences import derivatives
    from .library import library_matrix

    d = derivatives(series, None)
    return d.n, library_matrix(d, terms)


def coefficient_intervals(series: Series, model: Model, replicates: int, rng: np.random.Generator,
                          fit_result: FitResult | None = None) -> dict:
    """Percentile 95 % intervals and s.e. of β and (ω², c, d) by the moving-block bootstrap.

    ``fit_result`` (the :class:`~symfall.learning.estimator.FitResult` of ``model``): its
    derivatives and Θᵀ are reused instead of recomputed (when the fit was not smoothed; the
    bootstrap resamples the raw series' rows), with identical results.
    """
    from ..symbolic.expressions import PAPER_TERM_SIGNS, PAPER_TERMS, paper_betas, reformulation
    from .library import FIXED_TERM

    terms = list(model.fit["terms"])
    n_rows, theta = _rows_and_theta(series, terms, fit_result)
    L = block_length(series.v, n_rows)
    reps = block_bootstrap(theta, terms.index(FIXED_TERM), replicates, L, rng)
    coef = {t: reps[:, i] for i, t in enumerate(terms)}
    betas = {b: PAPER_TERM_SIGNS[b] * coef[PAPER_TERMS[b]] for b in PAPER_BETAS}
    derived = dict(zip(("omega2", "c", "d"), reformulation(*(betas[b] for b in PAPER_BETAS))))
    point = paper_betas(model.fit["coefficients"])
    point_derived = {k: model.params[k] for k in derived}
    rows = {}
    for name, sample in (*betas.items(), *derived.items()):
        lo, hi = np.quantile(sample, [0.025, 0.975])
        est = point.get(name, point_derived.get(name))
        rows[name] = {"estimate": float(est), "lo": float(lo), "hi": float(hi),
                      "se": float(np.std(sample, ddof=1))}
    return {"block_length": L, "replicates": replicates, "rows": rows, "method":
            "moving-block bootstrap, percentile 95 % intervals, least squares with beta9 = 1"}
