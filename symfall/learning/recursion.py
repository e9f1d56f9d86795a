r"""The recursion's own likelihood: a consistent estimator of the soft-Lasso recursion (newmain).

The recursion x_{n+1} = φ1 x_n + φ2 x_{n−1} + ψ η_n (x = v − v̄, :func:`symfall.symbolic.
expressions.ar2_coefficients`) is an AR(2) process; observed through white tracking noise it
is an ARMA(2,2) with a known noise shape (:mod:`symfall.series.noise`).  Its Whittle likelihood,
summed over the trajectories' Fourier frequencies ω_k = 2πk/m (0 < ω_k < π),

    ℓ = Σ_k log f(ω_k) + I(ω_k)/f(ω_k),
    f(ω) = σ_u² g(ω)/(2π |1 − φ1 e^{−iω} − φ2 e^{−2iω}|²) + σ² N(ω)/(2π),

with N = 1 for noise on velocities and sin²ω/dt² for noise on positions, and g the drive's
shape (1 for the paper's iid η; (1 − r) + r(1 − κ²)/|1 − κe^{−iω}|² for the regime-switching
drive), is maximised over the stationary (φ1, φ2) (partial autocorrelations through tanh),
log σ_u² and, when the noise level is estimated, log σ².  Whittle's estimator is consistent and
asymptotically normal for linear processes; its standard errors are the larger of the observed
information's (the Hessian of ℓ) and the spread of the fit over 8 contiguous stretches (a
regime-switching drive is not a linear process, and its fourth-order cumulants add variance).

What the recursion identifies (docs/paper.md §8): the AR(2) part fixes ε (from φ2) and
ω² + ελ (from φ1), the drive's scale fixes ω²k·σ_η.  λ is not the recursion's own: the paper
takes it from the data, λ² = E v'²/E(v − v̄)², while the recursion's output has λ² = (1 − ρ(2))/2
(ρ the autocorrelation), in general another number.  So ω² follows only with λ given
(:func:`fit_recursion`'s ``lam``, e.g. the model file's), k² with σ_η² = γ(0), and c, d
separately not at all (only c(1 − d) through k²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SymfallError

__all__ = ["RecursionFit", "fit_recursion", "soft_lasso_from_ar2"]


@dataclass(frozen=True)
class RecursionFit:
    """The Whittle fit: ``phi1``, ``phi2``, ``sigma_u2`` (innovation variance [velocity²]),
    ``noise_variance`` [observation unit²] with standard errors ``se``, the soft-Lasso
    parameters ``params`` (ε, ω², k², λ used, γ(0)) and their ``intervals`` (±1.96 se, delta
    method), the log-likelihood and the drive (``"iid"`` or ``"markov"``)."""

    phi1: float
    phi2: float
    sigma_u2: float
    noise_variance: float
    se: dict
    params: dict
    intervals: dict
    loglik: float
    drive: str

    def to_dict(self) -> dict:
        return {"estimator": "Whittle likelihood of the AR(2) recursion plus white tracking "
                             "noise", "phi1": self.phi1, "phi2": self.phi2,
                "sigma_u2": self.sigma_u2, "noise_variance": self.noise_variance,
                "se": dict(self.se), "params": dict(self.params),
                "intervals": {k: list(v) for k, v in self.intervals.items()},
                "loglik": self.loglik, "drive": self.drive}


def _periodograms(series) -> list[tuple[np.ndarray, np.ndarray]]:
    """(ω_k, I(ω_k)) of each trajectory's demeaned velocity (0 < ω_k < π)."""
    out = []
    for s in series.segments():
        x = np.asarray(series.v[s], dtype=float)
        if x.size < 16:
            continue
        x = x - x.mean()
        m = x.size
        k = np.arange(1, (m - 1) // 2 + 1)
        out.append((2.0 * np.pi * k / m, np.abs(np.fft.rfft(x)[k]) ** 2 / (2.0 * np.pi * m)))
    if not out:
        raise SymfallError("the recursion's likelihood needs a trajectory of at least 16 samples")
    return out


def _ar(theta: np.ndarray) -> tuple[float, float]:
    """(φ1, φ2) of the partial autocorrelations tanh(θ0), tanh(θ1) (always stationary)."""
    r1, r2 = math.tanh(theta[0]), math.tanh(theta[1])
    return r1 * (1.0 - r2), r2


def _drive(w: np.ndarray, kappa: float, r: float) -> np.ndarray:
    if kappa == 0.0 or r == 0.0:
        return np.ones_like(w)
    return (1.0 - r) + r * (1.0 - kappa**2) / np.abs(1.0 - kappa * np.exp(-1j * w)) ** 2


def _spectrum(theta, w, shape_n, drive, noise_fixed):
    phi1, phi2 = _ar(theta)
    z = np.exp(-1j * w)
    ar = np.abs(1.0 - phi1 * z - phi2 * z * z) ** 2
    s2 = math.exp(theta[3]) if noise_fixed is None else noise_fixed
    return (math.exp(theta[2]) * drive / ar + s2 * shape_n) / (2.0 * np.pi)


def _negloglik(theta, data, noise_fixed) -> float:
    total = 0.0
    for w, i, shape_n, drive in data:
        f = _spectrum(theta, w, shape_n, drive, noise_fixed)
        total += float(np.sum(np.log(f) + i / f))
    return total


def _start(series) -> np.ndarray:
    """Yule–Walker AR(2) on the pooled autocorrelations, as partial autocorrelations."""
    x = np.asarray(series.v, dtype=float) - float(np.mean(series.v))
    g = [float(np.mean(x[k:] * x[:x.size - k])) for k in range(3)]
    r1, r2 = g[1] / g[0], g[2] / g[0]
    p2 = (r2 - r1 * r1) / (1.0 - r1 * r1)
    clip = (lambda p: float(np.clip(p, -0.999, 0.999)))
    return np.array([math.atanh(clip(r1)), math.atanh(clip(p2)), math.log(g[0] * 0.05 + 1e-300)])


def _hessian(fun, x: np.ndarray) -> np.ndarray:
    """Central second differences of ``fun`` at ``x`` (steps 1e-4 in the working variables)."""
    n, h = x.size, 1e-4
    hess = np.empty((n, n))
    for a in range(n):
        for b in range(a, n):
            e_a, e_b = np.eye(n)[a] * h, np.eye(n)[b] * h
            val = (fun(x + e_a + e_b) - fun(x + e_a - e_b) - fun(x - e_a + e_b)
                   + fun(x - e_a - e_b)) / (4 * h * h)
            hess[a, b] = hess[b, a] = val
    return hess


def soft_lasso_from_ar2(phi1: float, phi2: float, lam: float, discretisation: str = "paper"
                        ) -> tuple[float, float]:
    """(ε, ω²) whose recursion has the AR coefficients (φ1, φ2) with this λ [per step]: the
    derived step (:func:`~symfall.symbolic.expressions.ar2_coefficients_function`) inverted by
    Newton's method from the paper's closed form."""
    from scipy.optimize import fsolve

    from ..symbolic.expressions import ar2_coefficients_function

    f = ar2_coefficients_function(discretisation)
    eps0 = (1.0 + phi2) / (1.0 - phi2)
    w0 = (1.0 - phi1 * (1.0 + eps0) / 2.0 - eps0 * lam) * (2.0 if discretisation == "consistent"
                                                            else 1.0)

    def residual(z):
        out = f(z[0], z[1], lam, 0.0, 1.0)
        return [float(out[0]) - phi1, float(out[1]) - phi2]

    sol, info, ok, _ = fsolve(residual, [eps0, w0], full_output=True, xtol=1e-13)
    if ok != 1:
        raise SymfallError(f"no soft-Lasso recursion has the AR coefficients ({phi1:g}, {phi2:g})")
    return float(sol[0]), float(sol[1])


def _gamma0(theta, drive_kappa_r) -> float:
    """γ(0) of the fitted recursion (the signal's spectrum integrated over (−π, π))."""
    w = np.linspace(0.0, np.pi, 20001)[1:]
    kappa, r = drive_kappa_r
    f = _spectrum(theta, w, np.zeros_like(w), _drive(w, kappa, r), 0.0)
    return float(2.0 * np.trapezoid(f, w))


def _derived(theta, lam, discretisation, drive_kappa_r) -> dict:
    from ..symbolic.expressions import ar2_coefficients_function

    phi1, phi2 = _ar(theta)
    g0 = _gamma0(theta, drive_kappa_r)
    own = math.sqrt(max(0.0, (1.0 - _rho2(phi1, phi2)) / 2.0))
    use = own if lam is None else lam
    eps, omega2 = soft_lasso_from_ar2(phi1, phi2, use, discretisation)
    psi1 = float(ar2_coefficients_function(discretisation)(eps, omega2, use, 0.0, 1.0)[2])
    k = math.sqrt(math.exp(theta[2]) / g0) / abs(psi1) if psi1 else math.nan
    return {"phi1": phi1, "phi2": phi2, "epsilon": eps, "omega2": omega2, "k2": k * k,
            "lam": use, "lam_recursion": own, "gamma0": g0}


def _rho2(phi1: float, phi2: float) -> float:
    rho1 = phi1 / (1.0 - phi2)
    return phi1 * rho1 + phi2


def fit_recursion(series, noise, *, lam: float | None = None, drive: str = "iid",
                  kappa: float = 0.0, r: float = 0.0, discretisation: str = "paper",
                  _batches: bool = True) -> RecursionFit:
    """The recursion's Whittle fit to ``series`` with the tracking-noise model ``noise``
    (:class:`~symfall.series.noise.NoiseModel`: its level is fitted jointly when it was
    estimated, held when given or none), ``lam`` [per step] the λ of a = 1 − ω² − ελ (None: the
    recursion's own, (1 − ρ(2))/2), ``drive`` ``"markov"`` with its ``kappa``, ``r``."""
    from scipy.optimize import minimize

    pieces = _periodograms(series)
    kr = (float(kappa), float(r)) if drive == "markov" else (0.0, 0.0)
    data = [(w, i, (np.sin(w) ** 2 / series.dt**2) if noise.observed == "position"
             else np.ones_like(w), _drive(w, *kr)) for w, i in pieces]
    joint = noise.method == "estimated"
    fixed = None if joint else noise.variance
    start = _start(series)
    starts = [np.r_[start, math.log(max(noise.variance, 1e-12 * float(np.var(series.v))))]]
    if joint:
        starts.append(np.r_[start, math.log(1e-3 * float(np.var(series.v)))])
    best = None
    for x0 in starts:
        x0 = x0 if joint else x0[:3]
        fun = (lambda th: _negloglik(th if joint else np.r_[th, 0.0], data, fixed))
        res = minimize(fun, x0, method="L-BFGS-B")
        if best is None or res.fun < best.fun:
            best = res
    theta = best.x if joint else np.r_[best.x, -np.inf]
    result = _result(theta, best, data, fixed, joint, lam, discretisation, kr, drive)
    if not _batches:
        return result
    return _with_batch_errors(result, series, noise, lam, drive, kr, discretisation)


def _with_batch_errors(result: RecursionFit, series, noise, lam, drive, kr, discretisation,
                       batches: int = 8) -> RecursionFit:
    """The standard errors made robust: the larger of the observed information's and the spread
    of the same fit on ``batches`` contiguous stretches (batch means, /√B).  The information's
    errors hold for a linear process; a regime-switching drive is not one (its fourth-order
    cumulants add to the variance), and the batches see that."""
    from dataclasses import replace

    from ..series.arrays import series_from_arrays

    n = series.n
    if n < batches * 2000 or series.n_groups > 1:
        return result
    edges = np.linspace(0, n, batches + 1).astype(int)
    est = []
    for a, b in zip(edges[:-1], edges[1:]):
        part = series_from_arrays(series.t[a:b], series.v[a:b], sign="keep")
        fit = fit_recursion(part, noise, lam=lam, drive=drive, kappa=kr[0], r=kr[1],
                            discretisation=discretisation, _batches=False)
        est.append(fit.params)
    se, intervals = dict(result.se), dict(result.intervals)
    for key, point in result.params.items():
        spread = float(np.std([e[key] for e in est], ddof=1)) / math.sqrt(batches)
        if not math.isnan(spread) and (math.isnan(se.get(key, math.nan)) or spread > se[key]):
            se[key] = spread
            intervals[key] = (point - 1.96 * spread, point + 1.96 * spread)
    return replace(result, se=se, intervals=intervals)


def _result(theta, best, data, fixed, joint, lam, discretisation, kr, drive) -> RecursionFit:
    n = theta.size if joint else 3
    fun = (lambda th: _negloglik(th if joint else np.r_[th, 0.0], data, fixed))
    try:  # a flat direction (the noise level at its boundary σ² → 0) carries no information:
        cov = np.linalg.pinv(_hessian(fun, theta[:n]), rcond=1e-9, hermitian=True)  # held fixed
    except np.linalg.LinAlgError:
        cov = np.full((n, n), np.nan)
    point = _derived(theta, lam, discretisation, kr)
    se, intervals = {}, {}
    grads = {}
    for j in range(n):
        step = np.zeros(theta.size)
        step[j] = 1e-5
        up, down = _derived(theta + step, lam, discretisation, kr), _derived(theta - step, lam,
                                                                             discretisation, kr)
        for key in point:
            grads.setdefault(key, np.zeros(n))[j] = (up[key] - down[key]) / 2e-5
    for key, g in grads.items():
        var = float(g @ cov @ g)
        se[key] = math.sqrt(var) if var >= 0 else math.nan
        intervals[key] = (point[key] - 1.96 * se[key], point[key] + 1.96 * se[key])
    noise_var = math.exp(theta[3]) if joint else float(fixed or 0.0)
    return RecursionFit(phi1=point["phi1"], phi2=point["phi2"], sigma_u2=math.exp(theta[2]),
                        noise_variance=noise_var, se=se, params=point, intervals=intervals,
                        loglik=-float(best.fun), drive=drive)
