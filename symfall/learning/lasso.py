r"""The L1-penalised fit on the Gram matrix (cvxpy), and the choice of its weight α.

With b the coefficient vector (b_j multiplies library term θ_j; Σ_j b_j θ_j = 0 is the ADE) and
the normalization b9 = 1 (the coefficient of ``ddv^2``, which the reformulation divides by):

    minimise   (1/(2n)) ‖Θ b‖²  +  α Σ_{j≠9} |b_j|     subject to  b9 = 1.

The quadratic part is ½ bᵀ G b with the Gram matrix G = ΘᵀΘ/n (:mod:`symfall.learning.library`),
so cvxpy is handed a problem whose size does not depend on n: ½‖R b‖² with RᵀR = G (a symmetric
square root of G).  This is the same objective as scikit-learn's ``Lasso(fit_intercept=False)``
with y = −θ9 and X the other columns.  The cvxpy solution (CLARABEL) is then *polished*: on its
support S with signs s, the exact minimiser solves G_SS b_S = −(G_S9 + α s); it replaces the
interior-point solution when it satisfies the optimality (KKT) conditions, which makes α = 0 an
exact least-squares solve.

* ``standardize=True`` penalizes the coefficients of the columns scaled to unit root mean square
  (γ_j = b_j ·rms(θ_j)); the normalization stays b9 = 1 on the raw scale.
* α: a number (absolute, in the units of (1/n)‖Θb‖², on the working scale); the default is
  :data:`DEFAULT_ALPHA_RATIO` × α_max, where α_max = max_{j≠9} |G_j9| is the smallest α for which
  every free coefficient is zero; ``"path"`` fits :data:`PATH_POINTS` log-spaced values from
  α_max down to :data:`PATH_RATIO` × α_max and picks the α of smallest BIC,
  n ln(2 r_S) + |S| ln n, with r_S the least-squares residual (1/(2n))‖Θb‖² refitted on the
  support S (ties go to the larger α).
* ``debias=True`` refits least squares on the selected support.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import SymfallError
from .library import FIXED_TERM

__all__ = [
    "DEFAULT_ALPHA_RATIO",
    "PATH_POINTS",
    "PATH_RATIO",
    "WorkingScale",
    "LassoFit",
    "alpha_mode",
    "lasso_gram",
    "least_squares_on_support",
    "working_scale",
    "alpha_path",
    "given_alpha",
    "penalized_fit",
]

#: Default α as a fraction of α_max (the smallest α that zeroes every free coefficient).
DEFAULT_ALPHA_RATIO: float = 1e-3
#: Number of α values of ``alpha="path"``, log-spaced from α_max down to PATH_RATIO·α_max.
PATH_POINTS: int = 31
PATH_RATIO: float = 1e-6


def alpha_mode(alpha) -> str | float:
    """The ``alpha`` option checked: ``"default"``, ``"path"`` or α as a float ≥ 0."""
    if alpha is None or (isinstance(alpha, str) and alpha.lower() in ("default", "auto")):
        return "default"
    if isinstance(alpha, str):
        if alpha.lower() == "path":
            return "path"
        try:
            alpha = float(alpha)
        except ValueError:
            raise SymfallError(f"--alpha takes a number >= 0 or 'path', got {alpha!r}") from None
    alpha = float(alpha)
    if not math.isfinite(alpha) or alpha < 0:
        raise SymfallError(f"alpha must be a finite number >= 0, got {alpha:g}")
    return alpha


def _sqrt_psd(g: np.ndarray) -> np.ndarray:
    """R with RᵀR = G (symmetric eigen square root; tiny negative eigenvalues clipped to 0)."""
    w, u = np.linalg.eigh(g)
    w = np.clip(w, 0.0, None)
    return (np.sqrt(w)[:, None] * u.T)


def _kkt_polish(gff, g, alpha, x, scale):
    """Exact minimiser of ½xᵀGx + gᵀx + α‖x‖₁ on the support of x, if it satisfies the KKT."""
    best = None
    for tol in (1e-6, 1e-8, 1e-4, 1e-10):
        support = np.abs(x) * scale > tol * max(1.0, float(np.max(np.abs(x) * scale, initial=0.0)))
        s = np.sign(x) * support
        z = np.zeros_like(x)
        if support.any():
            idx = np.flatnonzero(support)
            rhs = -(g[idx] + alpha * s[idx])
            z[idx] = np.linalg.lstsq(gff[np.ix_(idx, idx)], rhs, rcond=None)[0]
            if alpha > 0 and np.any(np.sign(z[idx]) != s[idx]):
                continue
        grad = gff @ z + g
        slack = 1e-7 * max(alpha, 1e-300) + 1e-12 * float(np.max(np.abs(g), initial=0.0))
        if np.all(np.abs(grad[~support]) <= alpha + slack):
            best = z
            break
    return best


def lasso_gram(
    g: np.ndarray,
    alphas: Sequence[float],
    fixed: int,
    fixed_value: float = 1.0,
    solver: str = "CLARABEL",
) -> list[tuple[np.ndarray, bool]]:
    """Solve min ½ bᵀ G b + α Σ_{j≠fixed} |b_j| s.t. b_fixed = fixed_value, for each α.

    One cvxpy problem (α a parameter), compiled once and re-solved along ``alphas``.  Returns a
    list of (b, polished) with b the full coefficient vector and ``polished`` True when the KKT
    polish replaced cvxpy's solution.
    """
    import cvxpy as cp

    k = g.shape[0]
    free = np.array([j for j in range(k) if j != fixed])
    # The minimiser is unchanged when G and α are divided by the same number: scale G to unit
    # largest diagonal so that the solver sees numbers of order one whatever the data's units.
    unit = float(np.max(np.abs(np.diag(g)), initial=0.0)) or 1.0
    g_scaled = g / unit
    r = _sqrt_psd(g_scaled)
    r_free, r_fixed = r[:, free], r[:, fixed] * fixed_value
    gff = g_scaled[np.ix_(free, free)]
    gvec = g_scaled[free, fixed] * fixed_value
    scale = np.sqrt(np.clip(np.diag(gff), 1e-300, None))
    alpha_max = float(np.max(np.abs(gvec), initial=0.0))
    x = cp.Variable(free.size)
    a = cp.Parameter(nonneg=True)
    problem = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(r_free @ x + r_fixed) + a * cp.norm1(x)))
    out = []
    for alpha in alphas:
        alpha = float(alpha) / unit
        b = np.empty(k)
        b[fixed] = fixed_value
        if alpha >= alpha_max:  # the KKT conditions hold at b_free = 0: no solve needed
            b[free] = 0.0
            out.append((b, True))
            continue
        a.value = alpha
        for name in (solver, "SCS"):
            try:
                problem.solve(solver=name)
            except cp.error.SolverError:
                continue
            if problem.status in ("optimal", "optimal_inaccurate") and x.value is not None:
                break
        else:
            raise SymfallError(f"the L1 fit failed in cvxpy ({solver}, status {problem.status})")
        xv = np.asarray(x.value, dtype=float)
        z = _kkt_polish(gff, gvec, alpha, xv, scale)
        polished = z is not None
        if not polished:
            z = np.where(np.abs(xv) * scale > 1e-7 * max(1.0, np.max(np.abs(xv) * scale)), xv, 0.0)
        b[free] = z
        out.append((b, polished))
    return out


def least_squares_on_support(g: np.ndarray, b: np.ndarray, fixed: int) -> np.ndarray:
    """Refit b on its support (b_fixed kept): G_SS b_S = −G_S,fixed b_fixed."""
    k = g.shape[0]
    support = np.array([j for j in range(k) if j != fixed and b[j] != 0.0], dtype=int)
    out = np.zeros(k)
    out[fixed] = b[fixed]
    if support.size:
        out[support] = np.linalg.lstsq(
            g[np.ix_(support, support)], -g[support, fixed] * b[fixed], rcond=None)[0]
    return out



@dataclass(frozen=True, eq=False)
class WorkingScale:
    """The Gram matrix on the penalized scale and what goes with it.

    ``g`` = G/(s sᵀ) with ``scale`` s_j = rms(θ_j) when standardizing (else 1), ``fixed_value``
    γ9 = b9 · s9 with b9 = 1, and ``alpha_max`` = max_{j≠9} |g_j9 γ9| (the smallest α that zeroes
    every free coefficient).
    """

    g: np.ndarray
    scale: np.ndarray
    fixed_value: float
    alpha_max: float


@dataclass(frozen=True, eq=False)
class LassoFit:
    """The L1 fit's outcome: raw-scale coefficients ``b`` (b9 = 1), the α used and its rule,
    α_max, the path records (``alpha="path"``, else None) and whether the KKT polish held."""

    b: np.ndarray
    alpha: float
    alpha_rule: str | None
    alpha_max: float
    path: list[dict] | None
    polished: bool


def working_scale(g_raw: np.ndarray, fixed: int, standardize: bool) -> WorkingScale:
    """G on the working scale: unit-RMS columns when ``standardize`` (γ_j = b_j rms(θ_j))."""
    k = g_raw.shape[0]
    if standardize:
        scale = np.sqrt(np.diag(g_raw))
        scale = np.where(scale > 0, scale, 1.0)
    else:
        scale = np.ones(k)
    g = g_raw / np.outer(scale, scale)
    fixed_value = float(scale[fixed])  # γ9 = b9 · rms(θ9) with b9 = 1
    free = [j for j in range(k) if j != fixed]
    alpha_max = float(np.max(np.abs(g[free, fixed] * fixed_value)))
    return WorkingScale(g=g, scale=scale, fixed_value=fixed_value, alpha_max=alpha_max)


def _path_record(alpha: float, gamma: np.ndarray, w: WorkingScale, g_raw: np.ndarray,
                 fixed: int, names: Sequence[str], rows: int) -> dict:
    """One α of the path: support S, residual r and r_S refitted on S, BIC n ln(2 r_S) + |S| ln n."""
    b = gamma / w.scale
    ls = least_squares_on_support(g_raw, b, fixed)
    r = 0.5 * float(b @ g_raw @ b)
    r_ls = 0.5 * float(ls @ g_raw @ ls)
    support = [names[j] for j in range(len(names)) if b[j] != 0.0]
    bic = rows * math.log(max(2.0 * r_ls, 1e-300)) + (len(support) - 1) * math.log(rows)
    return {"alpha": float(alpha), "support": support, "residual": r,
            "residual_ls": r_ls, "bic": bic}


def alpha_path(w: WorkingScale, g_raw: np.ndarray, fixed: int, names: Sequence[str], rows: int,
               solver: str) -> tuple[float, np.ndarray, bool, list[dict], str]:
    """``alpha="path"``: (α, γ, polished, records, rule) of the smallest BIC along the path."""
    alphas = w.alpha_max * np.logspace(0.0, math.log10(PATH_RATIO), PATH_POINTS) \
        if w.alpha_max > 0 else np.zeros(1)
    sols = lasso_gram(w.g, alphas, fixed, w.fixed_value, solver)
    records, best, best_bic = [], 0, math.inf
    for i, (alpha_i, (gam, _)) in enumerate(zip(alphas, sols)):
        record = _path_record(alpha_i, gam, w, g_raw, fixed, names, rows)
        records.append(record)
        bic = record["bic"]
        if i == 0 or bic < best_bic - 1e-9 * abs(best_bic):
            best, best_bic = i, bic
    gamma, polished = sols[best]
    rule = (f"path: {len(alphas)} values log-spaced from alpha_max to "
            f"{PATH_RATIO:g} alpha_max; minimum BIC n ln(2 r_S) + |S| ln n with r_S the "
            "least-squares residual on the support S (ties to the larger alpha)")
    return float(alphas[best]), gamma, polished, records, rule


def given_alpha(w: WorkingScale, mode: str | float, fixed: int,
                solver: str) -> tuple[float, np.ndarray, bool, str | None]:
    """The default α (DEFAULT_ALPHA_RATIO α_max) or a given one: (α, γ, polished, rule)."""
    if mode == "default":
        alpha = DEFAULT_ALPHA_RATIO * w.alpha_max
        rule = (f"default: {DEFAULT_ALPHA_RATIO:g} alpha_max (alpha_max = max |G_j9|, the "
                "smallest alpha that zeroes every free coefficient)")
    else:
        alpha, rule = float(mode), None
    gamma, polished = lasso_gram(w.g, [alpha], fixed, w.fixed_value, solver)[0]
    return alpha, gamma, polished, rule


def penalized_fit(g_raw: np.ndarray, names: Sequence[str], mode: str | float, *,
                  standardize: bool, debias: bool, solver: str, rows: int) -> LassoFit:
    """The L1 fit of b (b9 = 1) on the raw Gram matrix G over ``names`` (``rows`` library rows)."""
    fixed = names.index(FIXED_TERM)
    w = working_scale(g_raw, fixed, standardize)
    path = None
    if mode == "path":
        alpha, gamma, polished, path, rule = alpha_path(w, g_raw, fixed, names, rows, solver)
    else:
        alpha, gamma, polished, rule = given_alpha(w, mode, fixed, solver)
    b = gamma / w.scale
    b[fixed] = 1.0
    if debias:
        b = least_squares_on_support(g_raw, b, fixed)
    return LassoFit(b=b, alpha=float(alpha), alpha_rule=rule, alpha_max=w.alpha_max, path=path,
                    polished=bool(polished))
