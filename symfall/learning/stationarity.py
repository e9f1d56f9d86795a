r"""The stationarity diagnostic of a velocity series: a drift test and an ADF unit-root test.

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

import numpy as np

from ..series.arrays import Series

__all__ = ["MIN_TRAJECTORY", "stationarity", "adf_test", "drift_test", "bandwidth",
           "long_run_variance", "drift_result", "normal_equations_solution", "adf_result",
           "trajectory_record", "summary"]

# MacKinnon (2010), Table 2, one variable, constant, no trend: crit(T) = b0 + b1/T + b2/T² + b3/T³.
_MACKINNON_C = {
    "1%": (-3.43035, -6.5393, -16.786, -79.433),
    "5%": (-2.86154, -2.8903, -4.234, -40.040),
    "10%": (-2.56677, -1.5384, -2.809, 0.0),
}
_DRIFT_Z = 2.5758293035489004  # two-sided 1 % normal quantile
_ADF_MAX_LAGS = 12  # cap of the Schwert rule ⌊12(n/100)^{1/4}⌋ (which is 12 at n = 100)
#: Fewest samples of a trajectory: ADF with no lag needs 3 differences for (a, ρ) and one
#: residual degree of freedom.
MIN_TRAJECTORY: int = 4


# --------------------------------------------------------------------------------------------
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """Σ a_i b_i by numpy's own loop (a threaded BLAS dot stalls on a loaded machine)."""
    return float(np.einsum("i,i->", a, b))


def bandwidth(n: int) -> int:
    """The Bartlett kernel's bandwidth ⌊4(n/100)^{2/9}⌋ (at most n − 1) for n samples."""
    bw = int(math.floor(4.0 * (n / 100.0) ** (2.0 / 9.0)))
    return min(bw, n - 1)


def long_run_variance(products, n: int, bw: int) -> float:
    """The Bartlett (Newey–West) long-run variance from the lagged products Σ xc_i xc_{i−j},
    j = 0 … bw, of the n centred samples xc."""
    lrv = products[0] / n
    for j in range(1, bw + 1):
        lrv += 2.0 * (1.0 - j / (bw + 1.0)) * products[j] / n
    return max(lrv, 0.0)


def _long_run_variance(x: np.ndarray) -> tuple[float, int]:
    """Bartlett-kernel (Newey–West) long-run variance of x, bandwidth ⌊4(n/100)^{2/9}⌋."""
    n = x.size
    xc = x - x.mean()
    bw = bandwidth(n)
    products = [_dot(xc, xc)] + [_dot(xc[j:], xc[:-j]) for j in range(1, bw + 1)]
    return long_run_variance(products, n, bw), bw


def drift_test(y) -> dict:
    """Drift between the halves' means, z = (m₂ − m₁)/sqrt(Ω₁/n₁ + Ω₂/n₂), two-sided at 1 %."""
    y = np.asarray(y, dtype=float)
    h = y.size // 2
    a, b = y[:h], y[h:]
    la, bw = _long_run_variance(a)
    lb, _ = _long_run_variance(b)
    return drift_result(a.mean(), b.mean(), la, lb, a.size, b.size, bw)


def drift_result(mean1, mean2, la: float, lb: float, n1: int, n2: int, bw: int) -> dict:
    """:func:`drift_test`'s record from the halves' means, long-run variances and sizes."""
    se = math.sqrt(la / n1 + lb / n2)
    diff = float(mean2 - mean1)
    if se > 0:
        z = diff / se
        p = math.erfc(abs(z) / math.sqrt(2.0))
    else:
        z, p = (0.0, 1.0) if diff == 0 else (math.copysign(math.inf, diff), 0.0)
    passed = abs(z) < _DRIFT_Z
    return {
        "mean1": float(mean1), "mean2": float(mean2),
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


def _adf_normal_equations(ys: np.ndarray, dy: np.ndarray, p: int,
                          start: int) -> tuple[np.ndarray, np.ndarray]:
    """XᵀX and Xᵀ(Δy) of the ADF design, rows t = start..len(dy)−1, from sums of lagged products.

    The design [1, y_t, Δy_{t−1}, …, Δy_{t−p}] is never built: with hi = len(dy), each entry of
    the Δy–Δy block, S(i, j) = Σ_t Δy_{t−i} Δy_{t−j}, comes from S(i−1, j−1) by removing one
    product at the end of the window and adding one at its start, so one dot product per lag
    difference j − i suffices (O(n·p) work in all).
    """
    hi = dy.size
    k = p + 2
    cols = [ys[start:hi]] + [dy[start - i:hi - i] for i in range(1, p + 1)]  # views
    target = dy[start:hi]
    xtx = np.empty((k, k))
    xty = np.empty(k)
    xtx[0, 0] = float(hi - start)
    xty[0] = float(target.sum())
    xty[1:] = [_dot(c, target) for c in cols]
    xtx[0, 1:] = xtx[1:, 0] = [float(c.sum()) for c in cols]
    xtx[1, 1:] = xtx[1:, 1] = [_dot(cols[0], c) for c in cols]
    for lag in range(p):  # S(i, i + lag), i = 1..p − lag
        s = _dot(cols[1], cols[1 + lag])
        xtx[2, 2 + lag] = xtx[2 + lag, 2] = s
        for i in range(2, p + 1 - lag):
            j = i + lag  # window of Δy_{t−i}: indices start−i .. hi−1−i
            s += dy[start - i] * dy[start - j] - dy[hi - i] * dy[hi - j]
            xtx[i + 1, j + 1] = xtx[j + 1, i + 1] = s
    return xtx, xty


def _adf_regression(ys, dy, p, start):
    """OLS of Δy_t on the ADF design with p lags, t = start..len(dy)−1.

    Returns (coef, se(ρ), rss, nobs, rss_nested) where rss_nested[q] is the residual sum of
    squares of the nested model with q ≤ p lags on the same sample (from one QR factorisation:
    the design's first q + 2 columns are model q).  Short series: Householder QR of the design;
    long ones: the normal equations from sums of lagged products (Cholesky), the residual
    recomputed explicitly when the normal equations would cancel
    (:func:`normal_equations_solution`).
    """
    n_obs = dy.size - start
    k = p + 2
    target = dy[start:]
    if n_obs * k <= 400_000:
        x = _adf_design(ys, dy, p, start, dy.size)
        q, r = np.linalg.qr(x)
        qty = q.T @ target
        resid = target - q @ qty
        return _solution(r, qty, n_obs, k, rss=lambda coef: float(resid @ resid))

    def residual(coef) -> float:  # the residual sum of squares, explicitly
        rss = 0.0
        for lo in range(start, dy.size, 200_000):
            hi = min(dy.size, lo + 200_000)
            e = dy[lo:hi] - _adf_design(ys, dy, p, lo, hi) @ coef
            rss += float(e @ e)
        return rss

    xtx, xty = _adf_normal_equations(ys, dy, p, start)
    return normal_equations_solution(xtx, xty, lambda: _dot(target, target), n_obs, residual)


def normal_equations_solution(xtx: np.ndarray, xty: np.ndarray, yty, n_obs: int, residual):
    """:func:`_adf_regression`'s result from the normal equations XᵀX, Xᵀ(Δy), ``yty()`` =
    Σ Δy² over the sample, and ``residual(coef)``, the residual sum of squares recomputed
    explicitly (when the normal equations would cancel)."""
    from scipy.linalg import solve_triangular

    k = xtx.shape[0]
    try:
        r = np.linalg.cholesky(xtx).T
    except np.linalg.LinAlgError:
        r = np.zeros((k, k))
    qty = solve_triangular(r, xty, trans="T") if np.all(np.diag(r) > 0) else np.zeros(k)

    def rss_of(coef) -> float:
        total = yty()
        rss = total - float(qty @ qty)
        return residual(coef) if rss < 1e-6 * total else rss  # cancellation: explicitly

    return _solution(r, qty, n_obs, k, rss=rss_of)


def _solution(r, qty, n_obs: int, k: int, rss):
    """(coef, se(ρ), rss, nobs, rss_nested) from the triangular factor and Qᵀ(Δy); ``rss(coef)``
    the residual sum of squares; None for a collinear design."""
    from scipy.linalg import solve_triangular

    diag_r = np.abs(np.diag(r))
    if not np.all(diag_r > 1e-12 * max(1.0, float(diag_r.max(initial=0.0)))):
        return None  # collinear design (e.g. a deterministic trajectory)
    coef = solve_triangular(r, qty)
    rss = rss(coef)
    p = k - 2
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
    sd = float(np.std(y))
    ys = (y - y.mean()) / (sd if sd > 0 else 1.0)
    dy = np.diff(ys)
    return adf_result(y.size, lambda p, start: _adf_regression(ys, dy, p, start))


def adf_result(n: int, regression) -> dict:
    """:func:`adf_test`'s record for n samples, ``regression(p, start)`` the regression of the
    standardised differences with p lags on t = start … n − 2 (:func:`_adf_regression`)."""
    pmax = int(min(math.floor(12.0 * (n / 100.0) ** 0.25), _ADF_MAX_LAGS, max(0, (n - 4) // 3)))
    best_p = 0
    while pmax > 0:
        full = regression(pmax, pmax)  # AIC on the common sample t = pmax..n−2
        if full is not None:
            nobs = full[3]
            aic = [nobs * math.log(max(r / nobs, 1e-300)) + 2 * (q + 2)
                   for q, r in enumerate(full[4])]
            best_p = int(np.argmin(aic))
            break
        pmax -= 1
    res = regression(best_p, best_p)
    if res is None:
        return {"statistic": None, "rho": None, "lags": best_p, "max_lags": pmax,
                "nobs": int(n - 1 - best_p), "critical_values": None, "level": 0.05,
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
            tests.append(trajectory_record(label, y.size, None, None))
        else:
            tests.append(trajectory_record(label, y.size, drift_test(y), adf_test(y)))
    return summary(tests)


def trajectory_record(label, n: int, drift: dict | None, adf: dict | None) -> dict:
    """One trajectory's tests (None, None: a constant trajectory)."""
    if drift is None:
        drift = {"passed": False, "note": "constant trajectory"}
        adf = {"passed": False, "note": "constant trajectory"}
    return {"group": label, "n": int(n), "drift": drift, "adf": adf,
            "stationary": bool(drift["passed"] and adf["passed"])}


def summary(tests: list) -> dict:
    """The diagnostic from the trajectories' tests (:func:`trajectory_record`)."""
    return {
        "stationary": bool(tests) and all(t["stationary"] for t in tests),
        "rule": "stationary iff in every trajectory the ADF test (constant, lags by AIC) rejects "
                "a unit root at 5% and the halves' means show no drift at 1% "
                "(z with Newey-West long-run variances)",
        "tests": tests,
    }
