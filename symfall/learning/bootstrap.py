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
                    rng: np.random.Generator, constrained: bool = False) -> np.ndarray:
    """Moving-block bootstrap replicates of the least-squares fit with coefficient ``fixed`` = 1.

    ``theta`` is Θᵀ (terms × rows).  Each replicate joins ⌈n/L⌉ blocks of L consecutive rows
    with uniformly drawn starts; its Gram matrix is a sum of block Gram matrices (prefix sums of
    the rows' outer products), and its coefficients solve G_ff b_f = −G_f,fixed (the normal
    equations of min ‖Θ b‖² with b_fixed = 1).  ``constrained``: under the soft-Lasso equality
    m·b = 0 too, m the replicate's column sums (the KKT system [[G_ff, m_f], [m_fᵀ, 0]]).
    Returns an array (replicates, terms).
    """
    k, n = theta.shape
    if n < 2 * block:
        raise SymfallError(f"the bootstrap needs at least {2 * block} rows, got {n}")
    outer = (theta[:, None, :] * theta[None, :, :]).reshape(k * k, n)
    cols = np.vstack([outer, theta]) if constrained else outer
    prefix = np.zeros((n + 1, cols.shape[0]))
    np.cumsum(cols.T, axis=0, out=prefix[1:])
    blocks = int(math.ceil(n / block))
    starts = rng.integers(0, n - block + 1, size=(replicates, blocks))
    sums = (prefix[starts + block] - prefix[starts]).sum(axis=1)
    grams = sums[:, : k * k].reshape(replicates, k, k)
    free = [i for i in range(k) if i != fixed]
    gff = grams[:, free][:, :, free]
    gf9 = grams[:, free, fixed]
    out = np.ones((replicates, k))
    if constrained:
        m = sums[:, k * k:]
        p = len(free)
        kkt = np.zeros((replicates, p + 1, p + 1))
        kkt[:, :p, :p], kkt[:, :p, p], kkt[:, p, :p] = gff, m[:, free], m[:, free]
        rhs = np.concatenate([-gf9, -m[:, [fixed]]], axis=1)
        out[:, free] = np.linalg.solve(kkt, rhs[..., None])[:, :p, 0]
    else:
        out[:, free] = -np.linalg.solve(gff, gf9[..., None])[..., 0]
    return out


def _rows_and_theta(series: Series, terms: list[str],
                    fit_result: FitResult | None) -> tuple[int, np.ndarray]:
    """(rows n, Θᵀ over ``terms``): the fit's own library rows when it has them (smoothed when
    the fit was: the bootstrap then resamples blocks of those rows, not the smoothing itself),
    else those of the unsmoothed series."""
    fitted = list(fit_result.model.fit["terms"]) if fit_result is not None else []
    if fit_result is not None and all(t in fitted for t in terms):
        rows = [fitted.index(t) for t in terms]
        theta = fit_result.theta if rows == list(range(len(fitted))) else fit_result.theta[rows]
        return fit_result.derivatives.n, theta
    from ..series.differences import derivatives
    from .library import library_matrix

    d = derivatives(series, None)
    return d.n, library_matrix(d, terms)


def coefficient_intervals(series: Series, model: Model, replicates: int, rng: np.random.Generator,
                          fit_result: FitResult | None = None) -> dict:
    """Percentile 95 % intervals and s.e. of β and (ω², c, d) by the moving-block bootstrap.

    ``fit_result`` (the :class:`~symfall.learning.estimator.FitResult` of ``model``): its
    derivatives and Θᵀ are reused instead of recomputed (when the fit was not smoothed; the
    bootstrap resamples the raw series' rows), with identical results.  A model whose
    parameters come from the refit on the paper's four terms (``diagnostics.paper_refit``) is
    bootstrapped on those four terms, with the refit's β as the point estimates; a fit under
    the soft-Lasso constraint (``fit.constraint``) is refitted under it in every replicate.
    """
    from ..symbolic.expressions import PAPER_TERM_SIGNS, PAPER_TERMS, paper_betas, reformulation
    from .library import FIXED_TERM, TERM_SETS

    refit = model.diagnostics.get("paper_refit")
    terms = list(TERM_SETS["paper"]) if refit else list(model.fit["terms"])
    constrained = model.fit.get("constraint", "none") == "soft-lasso"
    n_rows, theta = _rows_and_theta(series, terms, fit_result)
    L = block_length(series.v, n_rows)
    reps = block_bootstrap(theta, terms.index(FIXED_TERM), replicates, L, rng, constrained)
    coef = {t: reps[:, i] for i, t in enumerate(terms)}
    betas = {b: PAPER_TERM_SIGNS[b] * coef[PAPER_TERMS[b]] for b in PAPER_BETAS}
    derived = dict(zip(("omega2", "c", "d"), reformulation(*(betas[b] for b in PAPER_BETAS))))
    point = paper_betas(refit["coefficients"] if refit else model.fit["coefficients"])
    point_derived = {k: model.params[k] for k in derived}
    rows = {}
    for name, sample in (*betas.items(), *derived.items()):
        lo, hi = np.quantile(sample, [0.025, 0.975])
        est = point.get(name, point_derived.get(name))
        rows[name] = {"estimate": float(est), "lo": float(lo), "hi": float(hi),
                      "se": float(np.std(sample, ddof=1))}
    method = ("moving-block bootstrap, percentile 95 % intervals, least squares with beta9 = 1"
              + (" and E Theta b = 0" if constrained else "")
              + (" on the paper's four terms (the refit)" if refit else ""))
    return {"block_length": L, "replicates": replicates, "rows": rows, "method": method}
