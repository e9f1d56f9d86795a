r"""Learning the ADE from a velocity series: the L1 fit, the derived parameters, the model.

Pipeline (GUIDE.md): :class:`~symfall.series.Series` → :class:`~symfall.derivatives.Derivatives`
→ library matrix Θ (the nine quadric terms of (model-equation), built by
:func:`symfall.symbolic.library_terms`) → L1 fit → reformulation (ω², c, d) of (new-model1) →
parameters (v̄, σ², λ, k²) of (newmainresult) → two-part split → stationarity diagnostic →
:class:`~symfall.model.Model`, the object the model file stores.

The fit (cvxpy)
---------------
With b the coefficient vector (b_j multiplies library term θ_j; Σ_j b_j θ_j = 0 is the ADE) and
the normalization b9 = 1 (the coefficient of ``ddv^2``, which the reformulation divides by):

    minimise   (1/(2n)) ‖Θ b‖²  +  α Σ_{j≠9} |b_j|     subject to  b9 = 1.

The quadratic part is ½ bᵀ G b with the 9×9 Gram matrix G = ΘᵀΘ/n, so cvxpy is handed a problem
whose size does not depend on n: ½‖R b‖² with RᵀR = G (a 9×9 symmetric square root of G).  This
is the same objective as scikit-learn's ``Lasso(fit_intercept=False)`` with y = −θ9 and X the
other columns.  The cvxpy solution (CLARABEL) is then *polished*: on its support S with signs s,
the exact minimiser solves G_SS b_S = −(G_S9 + α s); it replaces the interior-point solution when it
satisfies the optimality (KKT) conditions, which makes α = 0 an exact least-squares solve.

* ``standardize=True`` penalizes the coefficients of the columns scaled to unit root mean square
  (γ_j = b_j ·rms(θ_j)); the normalization stays b9 = 1 on the raw scale.
* ``alpha``: a number (absolute, in the units of (1/n)‖Θb‖², on the working scale); the default
  is ``DEFAULT_ALPHA_RATIO`` × α_max, where α_max = max_{j≠9} |G_j9| is the smallest α for which
  every free coefficient is zero; ``"path"`` fits :data:`PATH_POINTS` log-spaced values from α_max
  down to ``PATH_RATIO`` × α_max and picks the α of smallest BIC,
  n ln(2 r_S) + |S| ln n, with r_S the least-squares residual (1/(2n))‖Θb‖² refitted on the
  support S (ties go to the larger α).
* ``terms="paper"`` keeps only the four terms of the compressed model ``v``, ``ddv``, ``v*ddv``,
  ``ddv^2``; with α = 0 it is plain least squares.
* ``debias=True`` refits least squares on the selected support.

Derived parameters
------------------
From the data (the library rows, so the same samples the fit sees): v̄ = E v, σ² = var v,
λ = sqrt(E(v')² / E(v − v̄)²) [per step].  From the coefficients, through
:func:`symfall.symbolic.paper_betas` and :func:`symfall.symbolic.reformulation_function`
(NOTES.md §1): ω² = β6/(2β9) [per step²], c = β3/β6 [velocity], 1 − d = 2β1β9/(β3β6); and
k² = (σ² + 2v̄c(1−d))/σ² (:func:`symfall.symbolic.k2_expression`).  A fit with β9 = 0, β3 or β6
zero, ω² ≤ 0 or k² ≤ 0 is *inadmissible*: the model is still built, with ``admissible=False`` and
the reason.

Stationarity diagnostic
-----------------------
The soft-Lasso model assumes a stationary regime.  In every trajectory: (1) a drift test of the
two halves' means, z = (m₂ − m₁)/sqrt(Ω₁/n₁ + Ω₂/n₂) with Ω the Bartlett (Newey–West) long-run
variance of each half, bandwidth ⌊4(n/100)^{2/9}⌋, two-sided at 1 %; (2) an augmented
Dickey–Fuller regression Δy_t = a + ρ y_{t−1} + Σ_{i≤p} c_i Δy_{t−i} (numpy least squares), p
chosen by AIC up to min(⌊12(n/100)^{1/4}⌋, 12, ⌊(n−4)/3⌋), its t statistic for ρ compared with
MacKinnon's (2010) 5 % critical value (constant, no trend).  The series is ``stationary`` when, in
every trajectory, the unit root is rejected and no drift is found.
"""

from __future__ import annotations

import math
import os
import warnings
from typing import Sequence

import numpy as np

from ..series.differences import Derivatives, derivatives as _derivatives
from ..errors import SymfallError
from ..model import Model
from ..series.reading import Series, read_series
from ..symbolic.expressions import (
    DISCRETISATIONS,
    TERM_NAMES,
    k2_expression,
    library_terms,
    paper_betas,
    reformulation_function,
)

__all__ = [
    "DEFAULT_ALPHA_RATIO",
    "PATH_POINTS",
    "PATH_RATIO",
    "TERM_SETS",
    "library_matrix",
    "gram_matrix",
    "lasso_gram",
    "minimum_samples",
    "otsu_threshold",
    "two_parts",
    "stationarity",
    "adf_test",
    "drift_test",
    "fit_series",
    "fit",
]

#: Default α as a fraction of α_max (the smallest α that zeroes every free coefficient).
DEFAULT_ALPHA_RATIO: float = 1e-3
#: Number of α values of ``alpha="path"``, log-spaced from α_max down to PATH_RATIO·α_max.
PATH_POINTS: int = 31
PATH_RATIO: float = 1e-6

#: Library term sets: the full nine-term library and the paper's four-term compressed model.
TERM_SETS: dict[str, tuple[str, ...]] = {
    "all": TERM_NAMES,
    "paper": ("v", "ddv", "v*ddv", "ddv^2"),
}
_FIXED = "ddv^2"  # normalization b9 = 1

# MacKinnon (2010), Table 2, one variable, constant, no trend: crit(T) = b0 + b1/T + b2/T² + b3/T³.
_MACKINNON_C = {
    "1%": (-3.43035, -6.5393, -16.786, -79.433),
    "5%": (-2.86154, -2.8903, -4.234, -40.040),
    "10%": (-2.56677, -1.5384, -2.809, 0.0),
}
_DRIFT_Z = 2.5758293035489004  # two-sided 1 % normal quantile
_ADF_MAX_LAGS = 12  # cap of the Schwert rule ⌊12(n/100)^{1/4}⌋ (which is 12 at n = 100)
_MIN_TRAJECTORY = 4  # ADF with no lag needs 3 differences for (a, ρ) and one residual d.o.f.


# --------------------------------------------------------------------------------------------
# Library and Gram matrix
# --------------------------------------------------------------------------------------------
def library_matrix(d: Derivatives, terms: Sequence[str] = TERM_NAMES) -> np.ndarray:
    """Θᵀ: the library columns as rows, shape (len(terms), n) (C-contiguous, fast to multiply).

    The terms are computed by :func:`symfall.symbolic.library_terms` — the same function that
    builds the CasADi expressions — applied to numpy arrays (vectorised over the n rows).
    """
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is refused by gram_matrix
        cols = dict(zip(TERM_NAMES, library_terms(d.v, d.dv, d.ddv)))
    out = np.empty((len(terms), d.n))
    for i, name in enumerate(terms):
        out[i] = cols[name]
    return out


def gram_matrix(d: Derivatives, terms: Sequence[str] = TERM_NAMES) -> np.ndarray:
    """G = ΘᵀΘ/n over the chosen terms (len(terms) × len(terms))."""
    if d.n == 0:
        raise SymfallError("no library rows to fit")
    th = library_matrix(d, terms)
    with np.errstate(over="ignore", invalid="ignore"):
        g = th @ th.T / d.n
    if not np.all(np.isfinite(g)):
        raise SymfallError("the library's products overflow (velocities or derivatives too large "
                           f"for double precision, |v| up to {np.max(np.abs(d.v)):.3g}): rescale "
                           "the series (another velocity unit)")
    return 0.5 * (g + g.T)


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


def _least_squares_on_support(g, b, fixed):
    """Refit b on its support (b_fixed kept): G_SS b_S = −G_S,fixed b_fixed."""
    k = g.shape[0]
    support = np.array([j for j in range(k) if j != fixed and b[j] != 0.0], dtype=int)
    out = np.zeros(k)
    out[fixed] = b[fixed]
    if support.size:
        out[support] = np.linalg.lstsq(
            g[np.ix_(support, support)], -g[support, fixed] * b[fixed], rcond=None)[0]
    return out


def minimum_samples(terms: str | Sequence[str] = "all", n_groups: int = 1) -> int:
    """The fewest samples the fit truly needs.

    With p free coefficients (8 for the nine-term library, 3 for the paper's four terms) the
    least-squares problem needs p + 1 library rows (p to determine the coefficients and one
    residual degree of freedom), and each trajectory loses 2 samples to the central differences
    and needs :data:`_MIN_TRAJECTORY` = 4 samples for the diagnostics' unit-root regression.
    """
    names = TERM_SETS[terms] if isinstance(terms, str) else tuple(terms)
    rows = len(names)  # p + 1 with p = len(names) − 1 free coefficients
    return max(rows + 2 * n_groups, _MIN_TRAJECTORY * n_groups)


# --------------------------------------------------------------------------------------------
# Two parts of the velocity distribution
# --------------------------------------------------------------------------------------------
def otsu_threshold(v) -> float:
    """Otsu's threshold of the sample v (exact, on the sorted values, no histogram bins).

    Maximises the between-part variance w₁w₂(m₁ − m₂)² over every split between two distinct
    consecutive sorted values; the threshold is the midpoint of that gap (low part: v ≤ threshold),
    or the gap's lower value when the midpoint is not representable strictly inside it.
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
    k = int(np.argmax(between))
    mid = 0.5 * (x[k] + x[k + 1])
    # two neighbours closer than the float resolution (e.g. −5e−324 and 0): the midpoint rounds
    # onto the upper one and the high part would be empty; the lower value splits the same way
    return float(mid if x[k] <= mid < x[k + 1] else x[k])


def two_parts(v, threshold: float | None = None) -> dict:
    """The model file's ``parts``: weight w of the low part v ≤ threshold, each part's mean,
    variance (ddof 0) and range; threshold by Otsu unless given."""
    v = np.asarray(v, dtype=float)
    rule = "otsu" if threshold is None else "given"
    thr = otsu_threshold(v) if threshold is None else float(threshold)
    if not math.isfinite(thr):
        raise SymfallError(f"the split threshold must be finite, got {threshold}")
    low, high = v[v <= thr], v[v > thr]
    if low.size == 0 or high.size == 0:
        raise SymfallError(
            f"the split at v = {thr:g} leaves one part empty (v ranges over "
            f"[{v.min():g}, {v.max():g}])"
        )
    return {
        "threshold": thr,
        "rule": rule,
        "weight": low.size / v.size,
        "m1": float(low.mean()), "var1": float(low.var()),
        "m2": float(high.mean()), "var2": float(high.var()),
        "range1": [float(low.min()), float(low.max())],
        "range2": [float(high.min()), float(high.max())],
        "n1": int(low.size), "n2": int(high.size),
    }


# --------------------------------------------------------------------------------------------
# Stationarity
# --------------------------------------------------------------------------------------------
def _long_run_variance(x: np.ndarray) -> tuple[float, int]:
    """Bartlett-kernel (Newey–West) long-run variance of x, bandwidth ⌊4(n/100)^{2/9}⌋."""
    n = x.size
    xc = x - x.mean()
    bw = int(math.floor(4.0 * (n / 100.0) ** (2.0 / 9.0)))
    bw = min(bw, n - 1)
    lrv = float(xc @ xc) / n
    for j in range(1, bw + 1):
        lrv += 2.0 * (1.0 - j / (bw + 1.0)) * float(xc[j:] @ xc[:-j]) / n
    return max(lrv, 0.0), bw


def drift_test(y) -> dict:
    """Drift between the halves' means, z = (m₂ − m₁)/sqrt(Ω₁/n₁ + Ω₂/n₂), two-sided at 1 %."""
    y = np.asarray(y, dtype=float)
    h = y.size // 2
    a, b = y[:h], y[h:]
    la, bw = _long_run_variance(a)
    lb, _ = _long_run_variance(b)
    se = math.sqrt(la / a.size + lb / b.size)
    diff = float(b.mean() - a.mean())
    if se > 0:
        z = diff / se
        p = math.erfc(abs(z) / math.sqrt(2.0))
    else:
        z, p = (0.0, 1.0) if diff == 0 else (math.copysign(math.inf, diff), 0.0)
    passed = abs(z) < _DRIFT_Z
    return {
        "mean1": float(a.mean()), "mean2": float(b.mean()),
        "z": z if math.isfinite(z) else None, "p": p, "bandwidth": bw,
        "level": 0.01, "passed": bool(passed),
    }


def _adf_design(ys: np.ndarray, dy: np.ndarray, p: int, lo: int, hi: int) -> np.ndarray:
    """Rows t = lo..hi−1 of the ADF design [1, y_t, Δy_{t−1}, …, Δy_{t−p}] (Δy_t = y_{t+1} − y_t)."""
    m = hi - lo
    x = np.empty((m, p + 2))
    x[:, 0] = 1.0
    x[:, 1] = ys[lo:hi]
    for i in range(1, p + 1):
        x[:, i + 1] = dy[lo - i:hi - i]
    return x


def _adf_regression(ys, dy, p, start):
    """OLS of Δy_t on the ADF design with p lags, t = start..len(dy)−1.

    Returns (coef, se(ρ), rss, nobs, rss_nested) where rss_nested[q] is the residual sum of
    squares of the nested model with q ≤ p lags on the same sample (from one QR factorisation:
    the design's first q + 2 columns are model q).  Short series: Householder QR of the design;
    long ones: chunked normal equations (Cholesky), the residual recomputed explicitly when
    the normal equations would cancel.
    """
    from scipy.linalg import solve_triangular

    n_obs = dy.size - start
    k = p + 2
    target = dy[start:]
    if n_obs * k <= 4_000_000:
        x = _adf_design(ys, dy, p, start, dy.size)
        q, r = np.linalg.qr(x)
        qty = q.T @ target
        resid = target - q @ qty
    else:
        xtx = np.zeros((k, k))
        xty = np.zeros(k)
        for lo in range(start, dy.size, 200_000):
            hi = min(dy.size, lo + 200_000)
            x = _adf_design(ys, dy, p, lo, hi)
            xtx += x.T @ x
            xty += x.T @ dy[lo:hi]
        try:
            r = np.linalg.cholesky(xtx).T
        except np.linalg.LinAlgError:
            r = np.zeros((k, k))
        qty = solve_triangular(r, xty, trans="T") if np.all(np.diag(r) > 0) else np.zeros(k)
        resid = None
    diag_r = np.abs(np.diag(r))
    if not np.all(diag_r > 1e-12 * max(1.0, float(diag_r.max(initial=0.0)))):
        return None  # collinear design (e.g. a deterministic trajectory)
    coef = solve_triangular(r, qty)
    if resid is not None:
        rss = float(resid @ resid)
    else:
        yty = float(target @ target)
        rss = yty - float(qty @ qty)
        if rss < 1e-6 * yty:  # cancellation: recompute the residual explicitly
            rss = 0.0
            for lo in range(start, dy.size, 200_000):
                hi = min(dy.size, lo + 200_000)
                e = dy[lo:hi] - _adf_design(ys, dy, p, lo, hi) @ coef
                rss += float(e @ e)
    tail = np.concatenate([np.cumsum((qty**2)[::-1])[::-1][1:], [0.0]])  # Σ_{i>j} qty_i²
    rss_nested = [rss + float(tail[q + 1]) for q in range(p + 1)]
    dof = n_obs - k
    rinv = solve_triangular(r, np.eye(k))
    cov_rr = float(rinv[1] @ rinv[1])
    se = math.sqrt(rss / dof * cov_rr) if dof > 0 else math.nan
    return coef, se, rss, n_obs, rss_nested


def adf_test(y) -> dict:
    """Augmented Dickey–Fuller test with a constant; lags by AIC; MacKinnon (2010) critical values.

    Returns the t statistic of ρ, the lag count, the observations, the 1/5/10 % critical values
    and ``passed`` (unit root rejected at 5 %).  A trajectory whose design is collinear
    (deterministic) gets no statistic and does not pass.
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    sd = float(np.std(y))
    ys = (y - y.mean()) / (sd if sd > 0 else 1.0)
    dy = np.diff(ys)
    pmax = int(min(math.floor(12.0 * (n / 100.0) ** 0.25), _ADF_MAX_LAGS, max(0, (n - 4) // 3)))
    best_p = 0
    while pmax > 0:
        full = _adf_regression(ys, dy, pmax, pmax)  # AIC on the common sample t = pmax..n−2
        if full is not None:
            nobs = full[3]
            aic = [nobs * math.log(max(r / nobs, 1e-300)) + 2 * (q + 2)
                   for q, r in enumerate(full[4])]
            best_p = int(np.argmin(aic))
            break
        pmax -= 1
    res = _adf_regression(ys, dy, best_p, best_p)
    if res is None:
        return {"statistic": None, "rho": None, "lags": best_p, "max_lags": pmax,
                "nobs": int(dy.size - best_p), "critical_values": None, "level": 0.05,
                "passed": False, "note": "collinear regression (deterministic trajectory)"}
    coef, se, rss, nobs, _ = res
    rho = float(coef[1])
    stat = rho / se if se > 0 and math.isfinite(se) else (-math.inf if rho < 0 else math.nan)
    crit = {lvl: b0 + b1 / nobs + b2 / nobs**2 + b3 / nobs**3
            for lvl, (b0, b1, b2, b3) in _MACKINNON_C.items()}
    passed = bool(stat < crit["5%"]) if not math.isnan(stat) else False
    return {
        "statistic": stat if math.isfinite(stat) else None,
        "rho": rho, "lags": best_p, "max_lags": pmax, "nobs": int(nobs),
        "critical_values": crit, "level": 0.05, "passed": passed,
    }


def stationarity(series: Series) -> dict:
    """The model file's ``diagnostics`` stationarity part: per-trajectory drift and ADF tests."""
    tests = []
    for k, s in enumerate(series.segments()):
        y = np.asarray(series.v[s], dtype=float)
        label = series.groups[k] if series.groups else None
        if np.ptp(y) == 0:
            drift = {"passed": False, "note": "constant trajectory"}
            adf = {"passed": False, "note": "constant trajectory"}
        else:
            drift, adf = drift_test(y), adf_test(y)
        tests.append({"group": label, "n": int(y.size), "drift": drift, "adf": adf,
                      "stationary": bool(drift["passed"] and adf["passed"])})
    return {
        "stationary": bool(tests) and all(t["stationary"] for t in tests),
        "rule": "stationary iff in every trajectory the ADF test (constant, lags by AIC) rejects "
                "a unit root at 5% and the halves' means show no drift at 1% "
                "(z with Newey-West long-run variances)",
        "tests": tests,
    }


# --------------------------------------------------------------------------------------------
# The fit
# --------------------------------------------------------------------------------------------
def _alpha_arg(alpha):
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


def _derived(betas: dict, vbar: float, sigma2: float):
    """(ω², c, d, k²) and the reason when inadmissible (None when admissible)."""
    b9, b6, b3, b1 = betas["beta9"], betas["beta6"], betas["beta3"], betas["beta1"]
    if b9 == 0:
        return (None,) * 4, "beta9 = 0: the reformulation divides by beta9"
    if b6 == 0:
        return (None,) * 4, ("beta6 (the v*ddv coefficient) is zero: omega2 = beta6/(2 beta9) = 0 "
                            "and c = beta3/beta6 is undefined")
    if b3 == 0:
        return (None,) * 4, "beta3 (minus the ddv coefficient) is zero: 1-d = 2 beta1 beta9/(beta3 beta6) is undefined"
    omega2, c, d = (float(x) for x in reformulation_function()(b9, b6, b3, b1))
    k2 = float(k2_expression(sigma2, vbar, c, d))
    vals = [omega2, c, d, k2]
    vals = [x if math.isfinite(x) else None for x in vals]
    if any(x is None for x in vals):
        return tuple(vals), "omega2, c, d or k2 is not finite"
    if omega2 <= 0:
        return tuple(vals), f"omega2 = beta6/(2 beta9) = {omega2:.6g} <= 0"
    if k2 <= 0:
        return tuple(vals), f"k2 = (sigma2 + 2 vbar c (1-d))/sigma2 = {k2:.6g} <= 0"
    return tuple(vals), None


def fit_series(
    series: Series,
    *,
    alpha: float | str | None = None,
    terms: str = "all",
    standardize: bool = False,
    debias: bool = False,
    smooth: tuple[int, int] | None = None,
    split: float | None = None,
    discretisation: str = "paper",
    solver: str = "CLARABEL",
) -> Model:
    """Fit the ADE to a validated series and return the model (what the model file stores).

    Parameters
    ----------
    series : Series
        From :func:`symfall.series.read_series` or :func:`symfall.series.series_from_arrays`.
    alpha : float, ``"path"`` or None
        The L1 weight α (≥ 0); None: ``DEFAULT_ALPHA_RATIO`` × α_max; ``"path"``: selected by BIC
        along a log-spaced path (module docstring).
    terms : {"all", "paper"}
        The nine-term library or the paper's four terms (``v``, ``ddv``, ``v*ddv``, ``ddv^2``).
    standardize : bool
        Penalize coefficients of unit-RMS columns.
    debias : bool
        Refit least squares on the selected support.
    smooth : (window, order), optional
        Savitzky–Golay smoothing before differencing (:func:`symfall.derivatives.derivatives`).
    split : float, optional
        Threshold of the two-part split (velocity units); default Otsu's.
    discretisation : {"paper", "consistent"}
        Recorded for the later ε solve (NOTES.md §3).

    Returns
    -------
    Model
        ``admissible`` False (with ``reason``) when the fit cannot drive the recursion; it is not
        an exception here: the CLI writes the model and then exits with status 3.

    Raises
    ------
    SymfallError
        Bad arguments or too few samples.
    """
    if terms not in TERM_SETS:
        raise SymfallError(f"unknown term set {terms!r}; choose one of {', '.join(TERM_SETS)}")
    if discretisation not in DISCRETISATIONS:
        raise SymfallError(
            f"unknown discretisation {discretisation!r}; choose one of {', '.join(DISCRETISATIONS)}")
    alpha_mode = _alpha_arg(alpha)
    names = TERM_SETS[terms]
    need = minimum_samples(names, series.n_groups)
    sizes = [s.stop - s.start for s in series.segments()]
    rows = sum(max(0, m - 2) for m in sizes)
    short = [(series.groups[k] if series.groups else None, m)
             for k, m in enumerate(sizes) if m < _MIN_TRAJECTORY]
    if rows < len(names) or series.n < need or short:
        where = f" ({series.path})" if series.path else ""
        detail = ""
        if short:
            g, m = short[0]
            detail = (f"; trajectory {g!r} has {m} samples, each needs at least {_MIN_TRAJECTORY}"
                      if g is not None else "")
        raise SymfallError(
            f"too few samples for the fit{where}: {series.n} samples give {rows} library rows; "
            f"the {len(names) - 1} free coefficients need at least {len(names)} rows, i.e. at "
            f"least {need} samples in {series.n_groups} trajector{'y' if series.n_groups == 1 else 'ies'} "
            f"(each loses 2 to the central differences){detail}"
        )
    d = _derivatives(series, smooth)
    g_raw = gram_matrix(d, names)
    fixed = names.index(_FIXED)
    k = len(names)
    if standardize:
        scale = np.sqrt(np.diag(g_raw))
        scale = np.where(scale > 0, scale, 1.0)
    else:
        scale = np.ones(k)
    g = g_raw / np.outer(scale, scale)
    fixed_value = float(scale[fixed])  # γ9 = b9 · rms(θ9) with b9 = 1
    free = [j for j in range(k) if j != fixed]
    alpha_max = float(np.max(np.abs(g[free, fixed] * fixed_value)))

    path_records = None
    if alpha_mode == "path":
        alphas = alpha_max * np.logspace(0.0, math.log10(PATH_RATIO), PATH_POINTS) if alpha_max > 0 \
            else np.zeros(1)
        sols = lasso_gram(g, alphas, fixed, fixed_value, solver)
        path_records, best, best_bic = [], 0, math.inf
        m = d.n
        for i, (alpha_i, (gam, _)) in enumerate(zip(alphas, sols)):
            b = gam / scale
            ls = _least_squares_on_support(g_raw, b, fixed)
            r = 0.5 * float(b @ g_raw @ b)
            r_ls = 0.5 * float(ls @ g_raw @ ls)
            support = [names[j] for j in range(k) if b[j] != 0.0]
            bic = m * math.log(max(2.0 * r_ls, 1e-300)) + (len(support) - 1) * math.log(m)
            path_records.append({"alpha": float(alpha_i), "support": support, "residual": r,
                                 "residual_ls": r_ls, "bic": bic})
            if i == 0 or bic < best_bic - 1e-9 * abs(best_bic):
                best, best_bic = i, bic
        alpha_used = float(alphas[best])
        gamma, polished = sols[best]
        alpha_rule = (f"path: {len(alphas)} values log-spaced from alpha_max to "
                      f"{PATH_RATIO:g} alpha_max; minimum BIC n ln(2 r_S) + |S| ln n with r_S the "
                      "least-squares residual on the support S (ties to the larger alpha)")
    else:
        if alpha_mode == "default":
            alpha_used = DEFAULT_ALPHA_RATIO * alpha_max
            alpha_rule = (f"default: {DEFAULT_ALPHA_RATIO:g} alpha_max (alpha_max = max |G_j9|, the "
                          "smallest alpha that zeroes every free coefficient)")
        else:
            alpha_used, alpha_rule = float(alpha_mode), None
        gamma, polished = lasso_gram(g, [alpha_used], fixed, fixed_value, solver)[0]
    b = gamma / scale
    b[fixed] = 1.0
    if debias:
        b = _least_squares_on_support(g_raw, b, fixed)
    coefficients = {name: 0.0 for name in TERM_NAMES}
    for j, name in enumerate(names):
        coefficients[name] = float(b[j])
    support = [name for name in names if coefficients[name] != 0.0]
    residual = 0.5 * float(b @ g_raw @ b)

    # parameters from the data (library rows) and from the coefficients
    v = d.v
    vbar = float(v.mean())
    sigma2 = float(v.var())
    lam = math.sqrt(float(np.mean(d.dv**2)) / sigma2) if sigma2 > 0 else None
    betas = paper_betas(coefficients)
    if not np.any(d.ddv):
        (omega2, c, dd, k2), reason = (None,) * 4, (
            "v'' is identically zero (the data have no curvature): the ddv^2 term vanishes")
    elif sigma2 <= 0:
        (omega2, c, dd, k2), reason = (None,) * 4, "the velocity has no variance on the library rows"
    else:
        (omega2, c, dd, k2), reason = _derived(betas, vbar, sigma2)
    params = {
        "vbar": vbar, "sigma2": sigma2, "lam": lam, "omega2": omega2, "c": c, "d": dd, "k2": k2,
        "lam_per_s": lam / series.dt if lam is not None else None,
        "omega2_per_s2": omega2 / series.dt**2 if omega2 is not None else None,
        "betas": betas,
    }
    parts = two_parts(v, split)

    diag = stationarity(series)
    w, _ = np.linalg.eigh(g_raw[np.ix_(free, free)])
    diag.update({
        "mean_ddv": float(d.ddv.mean()),
        "mean_ddv_per_s2": float(d.ddv.mean()) / series.dt**2,
        "mean_ddv_over_sd": float(d.ddv.mean() / d.ddv.std()) if d.ddv.std() > 0 else None,
        "rms_dv": float(np.sqrt(np.mean(d.dv**2))),
        "rms_dv_per_s": float(np.sqrt(np.mean(d.dv**2))) / series.dt,
        "gram_condition": float(w[-1] / w[0]) if w[0] > 0 else None,
        "polished": bool(polished),
    })
    if not diag["stationary"]:
        where = series.path or "the series"
        warnings.warn(
            f"{where} does not look stationary (see diagnostics): the soft-Lasso model assumes a "
            "stationary regime", stacklevel=2)

    data = series.to_dict()
    data["smooth"] = list(d.smooth) if d.smooth is not None else None
    fit_section = {
        "alpha": float(alpha_used),
        "alpha_rule": alpha_rule,
        "alpha_max": alpha_max,
        "normalization": "beta9=1",
        "terms": list(names),
        "support": support,
        "coefficients": coefficients,
        "residual": residual,
        "standardize": bool(standardize),
        "debias": bool(debias),
        "path": path_records,
        "rows": d.n,
        "solver": solver,
    }
    return Model(
        data=data, fit=fit_section, params=params, parts=parts, diagnostics=diag,
        admissible=reason is None, reason=reason, discretisation=discretisation,
    )


def fit(
    path: str | os.PathLike,
    *,
    time_col: str | None = None,
    velocity_col: str | None = None,
    group_col: str | None = None,
    delimiter: str | None = None,
    drop_nonfinite: bool = False,
    resample: bool = True,
    sign: str = "auto",
    **fit_options,
) -> Model:
    """Read a series file (:func:`symfall.series.read_series`) and fit it (:func:`fit_series`).

    Keyword arguments after the reading ones go to :func:`fit_series`.
    """
    series = read_series(
        path, time_col=time_col, velocity_col=velocity_col, group_col=group_col,
        delimiter=delimiter, drop_nonfinite=drop_nonfinite, resample=resample, sign=sign,
    )
    return fit_series(series, **fit_options)
