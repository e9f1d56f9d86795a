r"""The memory of a trajectory: its integrated autocorrelation time, and tests of the start.

The integrated autocorrelation time τ = 1 + 2 Σ_{k≥1} ρ_k (steps) is the factor by which the
serial correlation inflates the variance of a mean: var(mean of N steps) ≈ γ(0) τ / N.

* :func:`ar2_integrated_time` is τ of the recursion (newmain) written as the AR(2)
  v_{n+1} = μ + φ1 v_n + φ2 v_{n−1} + ψ η_n (docs/paper.md §3), exactly: its autocorrelation obeys
  ρ_1 = φ1/(1 − φ2), ρ_k = φ1 ρ_{k−1} + φ2 ρ_{k−2} (:func:`ar2_acf`), so
  S = Σ_{k≥1} ρ_k = ρ_1 + φ1 S + φ2 (1 + S), i.e. τ = 1 + 2 (ρ_1 + φ2)/(1 − φ1 − φ2).
* :func:`sokal_integrated_time` estimates τ from a trajectory with Sokal's automatic window: the
  sum runs over lags 1 … W for the least W with W ≥ c τ̂(W) (c = 5), where the sampling noise of
  the further ρ̂_k (standard error about sqrt(τ/N) each) would outweigh their true size (which
  decays like exp(−k/τ)); its standard error is τ̂ sqrt(2(2W + 1)/N) (Sokal 1997, Madras & Sokal
  1988), N the number of samples.

The initial-value test (:func:`initial_value_test`) compares, window by window, the means of
runs started from given initial values (no burn-in) with those of runs started from the
stationary law (long burn-in), by two two-sample z statistics from the between-run spreads:
z_mean on the run means and z_spread on their squared deviations from the stationary mean v̄
(which catches starts spread on both sides of v̄, whose effects cancel in the mean).  A window
depends on the start when max |z| exceeds the Bonferroni 1 % critical value of the two
two-sided tests, Φ⁻¹(1 − 0.01/4) = 2.81.  The transient of a recursion with spectral radius ρ
lasts L = ceil(5/(1 − ρ)) steps (ρ^L ≤ e⁻⁵, :func:`transient_length`).  Time in steps.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from ..errors import SymfallError

__all__ = ["SOKAL_C", "ALPHA", "ar2_acf", "ar2_integrated_time", "ar2_start_response",
           "sokal_integrated_time", "envelope_window", "transient_length", "two_sample_z",
           "critical_z", "initial_value_test"]

#: Sokal's window constant c (the window W is the least with W ≥ c τ̂(W)).
SOKAL_C = 5.0
#: Level of the initial-value test (both z statistics together, Bonferroni).
ALPHA = 0.01


def ar2_acf(phi1: float, phi2: float, lags: int) -> np.ndarray:
    """ρ_0 … ρ_lags of the stationary AR(2) x_{n+1} = φ1 x_n + φ2 x_{n−1} + noise."""
    rho = np.empty(int(lags) + 1)
    rho[0] = 1.0
    if lags >= 1:
        rho[1] = phi1 / (1.0 - phi2)
    for k in range(2, int(lags) + 1):
        rho[k] = phi1 * rho[k - 1] + phi2 * rho[k - 2]
    return rho


def ar2_integrated_time(phi1: float, phi2: float) -> float:
    """τ = 1 + 2 Σ_{k≥1} ρ_k of the stationary AR(2), in closed form (module docstring), steps."""
    rho1 = phi1 / (1.0 - phi2)
    return 1.0 + 2.0 * (rho1 + phi2) / (1.0 - phi1 - phi2)


def ar2_start_response(phi1: float, phi2: float, offset: float, steps: int) -> np.ndarray:
    """E[v_n | v_0 = v_1 = v̄ + offset] − v̄ for n = 2 … steps + 1 (the steps a simulation
    returns): d_0 = d_1 = offset, d_{n+1} = φ1 d_n + φ2 d_{n−1} (the noise has mean 0)."""
    d = np.empty(int(steps) + 2)
    d[0] = d[1] = offset
    for n in range(1, int(steps) + 1):
        d[n + 1] = phi1 * d[n] + phi2 * d[n - 1]
    return d[2:]


def transient_length(rho: float, e_folds: float = 5.0) -> int:
    """L = ceil(e_folds/(1 − ρ)) steps, after which a start's effect is below ρ^L ≤ e^−e_folds."""
    if not 0.0 <= rho < 1.0:
        raise SymfallError(f"the spectral radius must be in [0, 1), got {rho!r}")
    return int(math.ceil(e_folds / (1.0 - rho)))


def _pooled_acf(arr: np.ndarray, lags: int) -> np.ndarray:
    """ρ̂_0 … ρ̂_lags pooled over the rows (within-row pairs, the pooled mean), by FFT."""
    x = arr - arr.mean()
    n = x.shape[1]
    size = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfft(x, size, axis=1)
    acov = np.fft.irfft(f * np.conj(f), size, axis=1)[:, :lags + 1].sum(axis=0)
    acov /= arr.shape[0] * (n - np.arange(lags + 1))
    return acov / acov[0]


def sokal_integrated_time(traj, c: float = SOKAL_C, min_window: int = 1) -> dict:
    """τ̂ by Sokal's automatic window (module docstring) of a trajectory (N,) or runs (M, N).

    The window is at least ``min_window`` lags: Sokal's rule assumes an acf that decays without
    changing sign, and stops too early on an oscillating one (an AR(2) with complex roots), so
    a caller that knows the spectral radius ρ passes the lag where ρ^k < 1e-3
    (:func:`envelope_window`).

    Returns ``{"tau", "se", "window", "window_found", "tau_lag10", "samples"}``: τ̂ (steps), its
    standard error τ̂ sqrt(2(2W + 1)/(M N)), the window W (lags), whether a W ≤ N/2 satisfied
    W ≥ c τ̂(W) (when not, τ̂ is the sum to N/2 and a lower bound), and 1 + 2 Σ_{k=1}^{10} ρ̂_k
    for comparison with a sum cut at lag 10.
    """
    arr = np.atleast_2d(np.asarray(traj, dtype=float))
    if arr.ndim != 2 or arr.shape[1] < 24 or not np.all(np.isfinite(arr)):
        raise SymfallError("the integrated autocorrelation time needs finite runs of at least "
                           "24 steps")
    if arr.var() == 0:
        raise SymfallError("the trajectory is constant: it has no autocorrelation")
    lags = arr.shape[1] // 2
    rho = _pooled_acf(arr, lags)
    taus = 1.0 + 2.0 * np.cumsum(rho[1:])
    windows = np.arange(1, lags + 1)
    ok = (windows >= c * taus) & (windows >= min_window)
    found = bool(ok.any())
    w = int(windows[np.argmax(ok)]) if found else lags
    tau = float(taus[w - 1])
    samples = arr.size
    return {"tau": tau, "se": abs(tau) * math.sqrt(2.0 * (2 * w + 1) / samples), "window": w,
            "window_found": found, "tau_lag10": float(taus[min(10, lags) - 1]),
            "samples": int(samples)}


def envelope_window(rho: float, level: float = 1e-3) -> int:
    """The least lag k with ρ^k < ``level``: where the AR(2) acf's envelope is negligible."""
    if not 0.0 < rho < 1.0:
        return 1
    return int(math.ceil(math.log(level) / math.log(rho)))


def two_sample_z(a, b) -> float:
    """(mean a − mean b)/sqrt(s_a²/n_a + s_b²/n_b), the spreads s ddof 1 (0 when both agree
    exactly; ±∞ for different means without spread)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size < 2 or b.size < 2:
        raise SymfallError("a two-sample z needs at least two values in each sample")
    diff = float(a.mean() - b.mean())
    se = math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    if se == 0:
        return 0.0 if diff == 0 else math.copysign(math.inf, diff)
    return diff / se


def critical_z(alpha: float = ALPHA, tests: int = 2) -> float:
    """The two-sided Bonferroni critical value Φ⁻¹(1 − α/(2 tests))."""
    return NormalDist().inv_cdf(1.0 - alpha / (2 * tests))


def initial_value_test(started, stationary, vbar: float, windows, alpha: float = ALPHA) -> list:
    """Compare runs from given starts with stationary runs, window by window (module docstring).

    ``started`` and ``stationary`` are arrays (M_a, N) and (M_b, N) of velocities, step 0 the
    first simulated one; ``vbar`` the stationary mean v̄ (velocity units); ``windows`` a list of
    (first step, end step) pairs.  Returns one dict per window: ``{"steps": [first, end],
    "mean_difference", "se_difference" (of the groups' mean window means, velocity units; z_mean
    is their ratio), "z_mean", "z_spread", "z_max", "critical_z", "depends"}``.
    """
    a, b = np.atleast_2d(started), np.atleast_2d(stationary)
    crit = critical_z(alpha)
    out = []
    for lo, hi in windows:
        if not 0 <= lo < hi <= min(a.shape[1], b.shape[1]):
            raise SymfallError(f"window [{lo}, {hi}) is outside the runs' {a.shape[1]} steps")
        ma, mb = a[:, lo:hi].mean(axis=1), b[:, lo:hi].mean(axis=1)
        z_mean = two_sample_z(ma, mb)
        se = math.sqrt(ma.var(ddof=1) / ma.size + mb.var(ddof=1) / mb.size)
        z_spread = two_sample_z((ma - vbar) ** 2, (mb - vbar) ** 2)
        z_max = max(abs(z_mean), abs(z_spread))
        out.append({"steps": [int(lo), int(hi)], "mean_difference": float(ma.mean() - mb.mean()),
                    "se_difference": se, "z_mean": z_mean, "z_spread": z_spread,
                    "z_max": z_max, "critical_z": crit, "depends": bool(z_max > crit)})
    return out
