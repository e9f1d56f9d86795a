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

* The penalty is the adaptive Lasso's (Zou 2006): α Σ_{j≠9} |b_j|/|b̂_j| with b̂ the
  least-squares fit on the same terms (and constraint).  Each |b_j|/|b̂_j| is a pure number, so
  the penalty does not depend on the velocity's unit nor on the time step (a term's coefficient
  in step units carries dt to some power), and a term the data do not need is the first to go.
  ``standardize=True`` instead penalizes the coefficients of the columns scaled to unit root
  mean square (γ_j = b_j ·rms(θ_j)); the normalization stays b9 = 1 on the raw scale.
* α: a number (absolute, in the units of (1/n)‖Θb‖², on the working scale); the default is
  :data:`DEFAULT_ALPHA_RATIO` × α_max, where α_max = max_{j≠9} |G_j9| is the smallest α for which
  every free coefficient is zero; ``"path"`` fits :data:`PATH_POINTS` log-spaced values from
  α_max down to :data:`PATH_RATIO` × α_max and picks the α of smallest BIC,
  n ln(2 r_S) + |S| ln n, with r_S the least-squares residual (1/(2n))‖Θb‖² refitted on the
  support S (ties go to the larger α).
* ``debias=True`` refits least squares on the selected support.
* ``constraint="soft-lasso"`` adds the soft Lasso's premise E ζ = 0 (docs/paper.md §2) as the
  equality m·b = 0, with m_j = E θ_j the column means of Θ: the sample mean of Θb is zero.  On the
  paper's four terms Θb = β9 ω⁴ ζ, so this is exactly E ζ = 0 (least squares with b9 = 1 alone
  makes E[θ_j Θb] = 0 for the free j, not E Θb = 0).  The polish then solves the KKT system
  [[G_SS, m_S], [m_Sᵀ, 0]] [b_S; μ] = [−(G_S9 + α s); −m9] (at α = 0 on every free term, an
  exact equality-constrained least-squares solve), and the off-support condition is
  |(G b + μ m)_j| ≤ α.  Under the constraint b = (0, …, 0, 1) is not feasible (m9 = E v''² > 0),
  so α ≥ α_max no longer zeroes every free term; α_max keeps its unconstrained definition (the
  default α is the same number with or without the constraint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import SymfallError
from ..model import CONSTRAINTS
from .library import FIXED_TERM
from ..vocabulary import DEFAULT_ALPHA_RATIO, PATH_POINTS, PATH_RATIO  # defined once, there

__all__ = [
    "WorkingScale",
    "LassoFit",
    "alpha_mode",
    "constraint_mode",
    "lasso_gram",
    "equality_solve",
    "least_squares_on_support",
    "working_scale",
    "alpha_path",
    "given_alpha",
    "penalized_fit",
]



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


def constraint_mode(constraint) -> str:
    """The ``constraint`` option checked: ``"none"`` or ``"soft-lasso"`` (E Θb = 0)."""
    if constraint is None:
        return "none"
    if not isinstance(constraint, str) or constraint.lower() not in CONSTRAINTS:
        raise SymfallError(f"unknown constraint {constraint!r}; choose one of {', '.join(CONSTRAINTS)}")
    return constraint.lower()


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


def equality_solve(a: np.ndarray, m: np.ndarray, rhs: np.ndarray,
                   r: float) -> tuple[np.ndarray, float]:
    """(z, μ) of the KKT system [[A, m], [mᵀ, 0]] [z; μ] = [rhs; r]: min ½zᵀAz − rhsᵀz s.t. mᵀz = r."""
    p = a.shape[0]
    big = float(np.max(np.abs(m), initial=0.0))
    t = float(np.max(np.abs(a), initial=0.0)) / big if big > 0 else 1.0
    t = t if t > 0 and math.isfinite(t) else 1.0  # m, r scaled by t (z unchanged, μ by 1/t)
    kkt = np.zeros((p + 1, p + 1))
    kkt[:p, :p], kkt[:p, p], kkt[p, :p] = a, t * m, t * m
    y = np.r_[rhs, t * r]
    try:
        sol = np.linalg.solve(kkt, y)
    except np.linalg.LinAlgError:
        sol = np.linalg.lstsq(kkt, y, rcond=None)[0]
    return sol[:p], float(sol[p]) * t


def _kkt_polish_equality(gff, g, alpha, x, scale, mf, r):
    """As :func:`_kkt_polish` under mᵀx = r: on the support S with signs s, the KKT system
    [[G_SS, m_S], [m_Sᵀ, 0]] [x_S; μ] = [−(g_S + α s_S); r], accepted when the signs hold and
    |G x + g + μ m|_j ≤ α off S (at α = 0 the full support is tried first: the exact solve)."""
    big = max(1.0, float(np.max(np.abs(x) * scale, initial=0.0)))
    supports = [np.ones(x.size, dtype=bool)] if alpha == 0 else []
    supports += [np.abs(x) * scale > tol * big for tol in (1e-6, 1e-8, 1e-4, 1e-10)]
    slack = 1e-7 * max(alpha, 1e-300) + 1e-12 * float(np.max(np.abs(g), initial=0.0))
    for support in supports:
        if not support.any():
            continue
        idx = np.flatnonzero(support)
        s = np.sign(x[idx])
        zs, mu = equality_solve(gff[np.ix_(idx, idx)], mf[idx], -(g[idx] + alpha * s), r)
        if not np.all(np.isfinite(zs)) or (alpha > 0 and np.any(np.sign(zs) != s)):
            continue
        z = np.zeros_like(x)
        z[idx] = zs
        grad = gff @ z + g + mu * mf
        feasible = abs(float(mf @ z) - r) <= 1e-9 * max(1.0, abs(r), float(np.abs(mf * z).sum()))
        if feasible and np.all(np.abs(grad[~support]) <= alpha + slack):
            return z
    return None


def _project_onto_constraint(gff, x, mf, r):
    """x moved, in the G metric on its support, onto mᵀx = r (when the polish fails)."""
    idx = np.flatnonzero(x)
    if idx.size == 0:
        return x
    w = np.linalg.lstsq(gff[np.ix_(idx, idx)], mf[idx], rcond=None)[0]
    denom = float(mf[idx] @ w)
    if denom != 0.0:
        x = x.copy()
        x[idx] -= w * (float(mf @ x) - r) / denom
    return x


def _solve_once(problem, x, solver: str):
    """cvxpy's solution (``solver``, then SCS), or a SymfallError."""
    import cvxpy as cp

    for name in (solver, "SCS"):
        try:
            problem.solve(solver=name)
        except cp.error.SolverError:
            continue
        if problem.status in ("optimal", "optimal_inaccurate") and x.value is not None:
            return np.asarray(x.value, dtype=float)
    raise SymfallError(f"the L1 fit failed in cvxpy ({solver}, status {problem.status})")


def _unit_constraint(means, free, fixed, fixed_value):
    """(m_f, r) of m_fᵀx = r, the equality mᵀb = 0 with b_fixed = fixed_value, m scaled to unit norm."""
    mf = np.asarray(means, dtype=float)[free]
    r = -float(means[fixed]) * fixed_value
    norm = float(np.linalg.norm(np.r_[mf, r]))
    if norm == 0.0 or not math.isfinite(norm):
        raise SymfallError("the soft-Lasso constraint E Theta b = 0 is void: every library column "
                           "has mean zero")
    mf, r = mf / norm, r / norm
    if not np.any(mf):
        raise SymfallError("the soft-Lasso constraint E Theta b = 0 cannot hold: only the ddv^2 "
                           "column has a non-zero mean")
    return mf, r


def lasso_gram(
    g: np.ndarray,
    alphas: Sequence[float],
    fixed: int,
    fixed_value: float = 1.0,
    solver: str = "CLARABEL",
    means: np.ndarray | None = None,
) -> list[tuple[np.ndarray, bool]]:
    """Solve min ½ bᵀ G b + α Σ_{j≠fixed} |b_j| s.t. b_fixed = fixed_value, for each α.

    One cvxpy problem (α a parameter), compiled once and re-solved along ``alphas``.  Returns a
    list of (b, polished) with b the full coefficient vector and ``polished`` True when the KKT
    polish replaced cvxpy's solution.  ``means`` (m, on the same scale as G): also require
    mᵀb = 0, the soft Lasso's E Θb = 0 (docs/paper.md §2).  At α = 0 the minimiser is the
    (equality-constrained) least squares, solved exactly without cvxpy (nor its import).
    """
    alphas = [float(a) for a in alphas]
    if alphas and not any(alphas):
        exact = _least_squares(g, fixed, fixed_value, means)
        if exact is not None:
            return [(exact.copy(), True) for _ in alphas]
    if means is not None:
        return _lasso_gram_equality(g, alphas, fixed, fixed_value, solver, means)
    import cvxpy as cp

    k, free, unit, r_free, r_fixed, gff, gvec, scale = _scaled_problem(g, fixed, fixed_value)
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
        xv = _solve_once(problem, x, solver)
        z = _kkt_polish(gff, gvec, alpha, xv, scale)
        polished = z is not None
        if not polished:
            z = np.where(np.abs(xv) * scale > 1e-7 * max(1.0, np.max(np.abs(xv) * scale)), xv, 0.0)
        b[free] = z
        out.append((b, polished))
    return out


def _least_squares(g: np.ndarray, fixed: int, fixed_value: float,
                   means: np.ndarray | None) -> np.ndarray | None:
    """The α = 0 fit: the KKT polish on the full support (what it gives cvxpy's least-squares
    solution, whose free coefficients are all non-zero), or None when that solve fails."""
    k, free, _unit, _r_free, _r_fixed, gff, gvec, scale = _scaled_problem(g, fixed, fixed_value)
    full = np.ones(free.size)
    if means is None:
        z = _kkt_polish(gff, gvec, 0.0, full, scale)
    else:
        mf, r = _unit_constraint(means, free, fixed, fixed_value)
        z = _kkt_polish_equality(gff, gvec, 0.0, full, scale, mf, r)
    if z is None or not np.all(np.isfinite(z)):
        return None
    b = np.empty(k)
    b[fixed], b[free] = fixed_value, z
    return b


def _scaled_problem(g: np.ndarray, fixed: int, fixed_value: float) -> tuple:
    """The fit's quadratic part on a unit scale: (k, free indices, the scale unit, R_free,
    R_fixed·b_fixed, G_ff, G_f,fixed·b_fixed, sqrt(diag G_ff)), with RᵀR = G/unit.

    The minimiser is unchanged when G and α are divided by the same number: G is scaled to unit
    largest diagonal so that the solver sees numbers of order one whatever the data's units.
    """
    k = g.shape[0]
    free = np.array([j for j in range(k) if j != fixed])
    unit = float(np.max(np.abs(np.diag(g)), initial=0.0)) or 1.0
    g_scaled = g / unit
    r = _sqrt_psd(g_scaled)
    gff = g_scaled[np.ix_(free, free)]
    return (k, free, unit, r[:, free], r[:, fixed] * fixed_value, gff,
            g_scaled[free, fixed] * fixed_value, np.sqrt(np.clip(np.diag(gff), 1e-300, None)))


def _lasso_gram_equality(g, alphas, fixed, fixed_value, solver, means):
    """:func:`lasso_gram` with the equality mᵀb = 0 (a cvxpy equality constraint, then the
    KKT polish :func:`_kkt_polish_equality`; if that fails, a projection onto the constraint)."""
    import cvxpy as cp

    k, free, unit, r_free, r_fixed, gff, gvec, scale = _scaled_problem(g, fixed, fixed_value)
    mf, r = _unit_constraint(means, free, fixed, fixed_value)
    x = cp.Variable(free.size)
    a = cp.Parameter(nonneg=True)
    problem = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(r_free @ x + r_fixed) + a * cp.norm1(x)),
                         [mf @ x == r])
    out = []
    for alpha in alphas:
        alpha = float(alpha) / unit
        a.value = alpha
        xv = _solve_once(problem, x, solver)
        z = _kkt_polish_equality(gff, gvec, alpha, xv, scale, mf, r)
        polished = z is not None
        if not polished:
            z = np.where(np.abs(xv) * scale > 1e-7 * max(1.0, np.max(np.abs(xv) * scale)), xv, 0.0)
            z = _project_onto_constraint(gff, z, mf, r)
        b = np.empty(k)
        b[fixed], b[free] = fixed_value, z
        out.append((b, polished))
    return out


def least_squares_on_support(g: np.ndarray, b: np.ndarray, fixed: int,
                             means: np.ndarray | None = None) -> np.ndarray:
    """Refit b on its support (b_fixed kept): G_SS b_S = −G_S,fixed b_fixed; with ``means`` m,
    under mᵀb = 0 too (the KKT system [[G_SS, m_S], [m_Sᵀ, 0]] [b_S; μ] = [−G_S9 b9; −m9 b9])."""
    k = g.shape[0]
    support = np.array([j for j in range(k) if j != fixed and b[j] != 0.0], dtype=int)
    out = np.zeros(k)
    out[fixed] = b[fixed]
    if support.size and means is not None:
        out[support] = equality_solve(g[np.ix_(support, support)], means[support],
                                      -g[support, fixed] * b[fixed], -means[fixed] * b[fixed])[0]
    elif support.size:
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
    α_max, the path records (``alpha="path"``, else None), whether the KKT polish held, and the
    constraint (``"none"`` or ``"soft-lasso"``: m·b = 0)."""

    b: np.ndarray
    alpha: float
    alpha_rule: str | None
    alpha_max: float
    path: list[dict] | None
    polished: bool
    constraint: str = "none"


def working_scale(g_raw: np.ndarray, fixed: int, standardize: bool,
                  means: np.ndarray | None = None) -> WorkingScale:
    """G on the working scale, γ_j = b_j s_j: the adaptive weights s_j = 1/|b̂_j| of the
    least-squares fit b̂ (under mᵀb = 0 when ``means`` is given) by default, unit-RMS columns
    s_j = rms(θ_j) when ``standardize``."""
    k = g_raw.shape[0]
    if standardize:
        scale = np.sqrt(np.clip(np.diag(g_raw), 0.0, None))  # (a noise-corrected column's
        scale = np.where(scale > 0, scale, 1.0)  # E θ_j² may come out ≤ 0: left unscaled)
    else:
        rms = np.sqrt(np.clip(np.diag(g_raw), 1e-300, None))  # equilibrated: the columns of
        ls = _least_squares(g_raw / np.outer(rms, rms), fixed, float(rms[fixed]),  # the library
                            None if means is None else means / rms)  # span many decades
        ls = None if ls is None else ls / rms
        if ls is None:
            raise SymfallError("the least-squares fit that sets the adaptive penalty's weights "
                               "is singular (a library column is a combination of others); "
                               "pass --standardize or --alpha 0")
        scale = 1.0 / np.maximum(np.abs(ls), 1e-300)
        scale[fixed] = 1.0
    g = g_raw / np.outer(scale, scale)
    fixed_value = float(scale[fixed])  # γ9 = b9 · s9 with b9 = 1
    free = [j for j in range(k) if j != fixed]
    alpha_max = float(np.max(np.abs(g[free, fixed] * fixed_value)))
    return WorkingScale(g=g, scale=scale, fixed_value=fixed_value, alpha_max=alpha_max)


def _path_record(alpha: float, gamma: np.ndarray, w: WorkingScale, g_raw: np.ndarray,
                 fixed: int, names: Sequence[str], rows: int, means=None) -> dict:
    """One α of the path: support S, residual r and r_S refitted on S, BIC n ln(2 r_S) + |S| ln n."""
    b = gamma / w.scale
    ls = least_squares_on_support(g_raw, b, fixed, means)
    r = 0.5 * float(b @ g_raw @ b)
    r_ls = 0.5 * float(ls @ g_raw @ ls)
    support = [names[j] for j in range(len(names)) if b[j] != 0.0]
    bic = rows * math.log(max(2.0 * r_ls, 1e-300)) + (len(support) - 1) * math.log(rows)
    return {"alpha": float(alpha), "support": support, "residual": r,
            "residual_ls": r_ls, "bic": bic}


def alpha_path(w: WorkingScale, g_raw: np.ndarray, fixed: int, names: Sequence[str], rows: int,
               solver: str, means: np.ndarray | None = None
               ) -> tuple[float, np.ndarray, bool, list[dict], str]:
    """``alpha="path"``: (α, γ, polished, records, rule) of the smallest BIC along the path
    (``means``: the raw column means m of the constraint m·b = 0, or None)."""
    alphas = w.alpha_max * np.logspace(0.0, math.log10(PATH_RATIO), PATH_POINTS) \
        if w.alpha_max > 0 else np.zeros(1)
    sols = lasso_gram(w.g, alphas, fixed, w.fixed_value, solver,
                      None if means is None else means / w.scale)
    records, best, best_bic = [], 0, math.inf
    for i, (alpha_i, (gam, _)) in enumerate(zip(alphas, sols)):
        record = _path_record(alpha_i, gam, w, g_raw, fixed, names, rows, means)
        records.append(record)
        bic = record["bic"]
        if i == 0 or bic < best_bic - 1e-9 * abs(best_bic):
            best, best_bic = i, bic
    gamma, polished = sols[best]
    rule = (f"path: {len(alphas)} values log-spaced from alpha_max to "
            f"{PATH_RATIO:g} alpha_max; minimum BIC n ln(2 r_S) + |S| ln n with r_S the "
            "least-squares residual on the support S (ties to the larger alpha)")
    return float(alphas[best]), gamma, polished, records, rule


def given_alpha(w: WorkingScale, mode: str | float, fixed: int, solver: str,
                means: np.ndarray | None = None) -> tuple[float, np.ndarray, bool, str | None]:
    """The default α (DEFAULT_ALPHA_RATIO α_max) or a given one: (α, γ, polished, rule)
    (``means``: the raw column means m of the constraint m·b = 0, or None)."""
    if mode == "default":
        alpha = DEFAULT_ALPHA_RATIO * w.alpha_max
        rule = (f"default: {DEFAULT_ALPHA_RATIO:g} alpha_max (alpha_max = max |G_j9|, the "
                "smallest alpha that zeroes every free coefficient)")
    else:
        alpha, rule = float(mode), None
    gamma, polished = lasso_gram(w.g, [alpha], fixed, w.fixed_value, solver,
                                 None if means is None else means / w.scale)[0]
    return alpha, gamma, polished, rule


def penalized_fit(g_raw: np.ndarray, names: Sequence[str], mode: str | float, *,
                  standardize: bool, debias: bool, solver: str, rows: int,
                  means: np.ndarray | None = None, constraint: str = "none") -> LassoFit:
    """The L1 fit of b (b9 = 1) on the raw Gram matrix G over ``names`` (``rows`` library rows).

    ``constraint="soft-lasso"`` also requires m·b = 0 with ``means`` m_j = E θ_j, the column
    means of Θ over ``names`` (computed once from Θ by the caller).
    """
    constraint = constraint_mode(constraint)
    if constraint == "soft-lasso" and means is None:
        raise SymfallError("the soft-Lasso constraint needs the column means of the library")
    m = np.asarray(means, dtype=float) if constraint == "soft-lasso" else None
    fixed = names.index(FIXED_TERM)
    # α = 0 is least squares, whatever the penalty's weights: no weights are computed for it
    w = working_scale(g_raw, fixed, standardize or mode == 0, m)
    path = None
    if mode == "path":
        alpha, gamma, polished, path, rule = alpha_path(w, g_raw, fixed, names, rows, solver, m)
    else:
        alpha, gamma, polished, rule = given_alpha(w, mode, fixed, solver, m)
    b = gamma / w.scale
    b[fixed] = 1.0
    if debias:
        b = least_squares_on_support(g_raw, b, fixed, m)
    return LassoFit(b=b, alpha=float(alpha), alpha_rule=rule, alpha_max=w.alpha_max, path=path,
                    polished=bool(polished), constraint=constraint)
