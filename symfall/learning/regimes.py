r"""The regimes' chain from what the fitted recursion leaves unexplained: one joint model.

Beyond the paper (docs/paper.md §7).  The regime-switching model drives the recursion (newmain)
x_{n+1} = φ1 x_n + φ2 x_{n−1} + ψ η_n (x = v − v̄) with draws whose part (low or high) follows a
two-state Markov chain of transition probabilities p = P(low → high), q = P(high → low),
persistence κ = 1 − p − q.  With each part's law Gaussian (its mean and variance, the two moments
every family of :mod:`symfall.mixtures` matches) the model is a Markov-switching autoregression
(Hamilton 1989) with a switching intercept and variance:

    v_{n+1} = φ1 v_n + φ2 v_{n−1} + μ_{s_n} + e_n,   e_n ~ N(0, σ²_{s_n}),   s_n the chain,

μ_s = ψ m_s + (1 − φ1 − φ2 − ψ) v̄, σ_s² = ψ² var_s.  Its likelihood is that of a hidden Markov
model of the innovations u_n(φ) = v_{n+1} − φ1 v_n − φ2 v_{n−1}, the part of each velocity the
recursion cannot explain from the two before it (each trajectory's chain from its stationary
law, the first two velocities given).  All of (φ1, φ2, μ_low, μ_high, σ²_low, σ²_high, p, q) are
estimated jointly by maximum likelihood, by EM (:func:`fit_switching_recursion`): the E-step is
the chain's smoothing (:func:`symfall.series.label_hmm.forward_backward`), the M-step a weighted
least squares for (φ1, φ2, μ_low, μ_high) with weights γ_n(s)/σ_s², then σ_s² and (p, q) in
closed form.  So the recursion's own memory is the recursion's, and the chain is read on what is
left: a velocity read as the chain's draws counts the recursion's memory as persistence too
(κ̂ ≈ 0.84 on recursions driven by iid noise; the estimate this replaces).

Tracking noise (the fit's model, :mod:`symfall.series.noise`).  Observed velocities carry white
noise (or, differenced from positions, noise of autocovariance σ²/(2dt²) at lag 0 and
−σ²/(4dt²) at lag 2).  The least squares' normal equations are corrected for it (errors in
variables: the noise's expected contribution to the regressors' products subtracted, as the fit's
moments are); the innovations' variances σ_s² take the noise's share (σ² Σ h_j², h the weights of
u on the noise: ``noise_share`` records it over var u) with the rest.  The noise's own correlation
within u is not modelled: with it large against the parts' separation the estimate is not to be
trusted, and ``noise_share`` says how large it is; above :data:`NOISE_LIMIT` the chain is
reported as not determined by the data (:meth:`ChainEstimate.determined`).

Standard errors: the observed information (a numerical Hessian of the log-likelihood in the
working coordinates (φ1, φ2, μ, log σ², logit p, logit q), inverted; κ by the delta method), or a
parametric bootstrap from the fitted model (:mod:`symfall.learning.regime_bootstrap`).  Measured
(tests/learning/test_regimes.py): on the chain-driven recursion at the benchmark's fitted
recursion with Example 2's uniform parts, 20 000 steps, 16 seeds each, κ̂ ± 2 se covers κ = 0
on 16, κ = 0.6 on 14 and κ = 0.9 on 16 (the spread of κ̂ over the seeds 0.006, 0.023, 0.012
against mean standard errors of 0.0071, 0.019, 0.012); the bootstrap's standard error agrees
with the information's.  A series longer than :data:`MAX_INNOVATIONS` innovations is fitted on
the first part of each trajectory.

Units: velocities (and μ, σ) in the data's unit, p, q per step, κ dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SymfallError
from ..series.label_hmm import forward_backward

__all__ = ["ESTIMATOR", "SwitchingFit", "fit_switching_recursion", "refit_switching_recursion",
           "noise_autocovariance", "switching_log_likelihood", "information_covariance",
           "chain_standard_errors", "NOISE_LIMIT", "MAX_INNOVATIONS"]

#: The estimator's name, recorded as ``parts.chain.estimator``.
ESTIMATOR = "markov-switching-recursion"

_MAX_ITER = 400
#: The fewest innovations the joint model is fitted to.
MIN_INNOVATIONS = 50
#: The most: a longer series is fitted on the first part of each trajectory, in proportion
#: (the EM's cost grows with the length; κ's standard error is then that of this many).
MAX_INNOVATIONS = 200_000
#: The largest share of the innovations' variance the tracking noise may have for the chain to
#: count as determined by the data: with white velocity noise of 18 % of var u the tests
#: recover κ within its standard error; at 30 % κ̂ is biased by −0.02 at κ = 0, at 47 % by −0.55
#: (the noise's own correlation within u, which the likelihood does not model).
NOISE_LIMIT = 0.2
_PROBE = 5  # EM steps from every start before the best one is run on
_TOL = 1e-6
_P_FLOOR = 1e-9


@dataclass(frozen=True)
class SwitchingFit:
    """The joint fit: the recursion's ``phi`` (φ1, φ2), each label's intercept ``mu`` and
    innovation variance ``sigma2`` (low, high; velocity, velocity²), the chain's ``p``, ``q``
    (per step), the log-likelihood, the iterations, the number of innovations ``n`` and the
    tracking noise's share of var u (``noise_share``)."""

    phi: tuple[float, float]
    mu: tuple[float, float]
    sigma2: tuple[float, float]
    p: float
    q: float
    loglik: float
    iterations: int
    n: int
    noise_share: float = 0.0

    @property
    def kappa(self) -> float:
        """κ = 1 − p − q."""
        return 1.0 - self.p - self.q

    @property
    def weight(self) -> float:
        """The chain's stationary share of the low label, q/(p + q)."""
        return self.q / (self.p + self.q)

    def theta(self) -> np.ndarray:
        """The working coordinates (φ1, φ2, μ_low, μ_high, log σ², logit p, logit q)."""
        return np.array([*self.phi, *self.mu, *np.log(self.sigma2),
                         math.log(self.p / (1 - self.p)), math.log(self.q / (1 - self.q))])


def noise_autocovariance(noise, dt: float) -> tuple[float, float, float]:
    """(c₀, c₁, c₂): the tracking noise's autocovariance in the velocity at lags 0, 1, 2
    [velocity²] (velocities: σ², 0, 0; positions: σ²/(2dt²), 0, −σ²/(4dt²)); zeros without noise."""
    s2 = float(getattr(noise, "variance", 0.0) or 0.0)
    if getattr(noise, "observed", "velocity") == "position":
        return (s2 / (2 * dt * dt), 0.0, -s2 / (4 * dt * dt))
    return (s2, 0.0, 0.0)


def _lags(segments):
    """Stacked (v_{n+1}, v_n, v_{n−1}) over the trajectories, and each one's row slice."""
    ys, yn, yp, cuts, start = [], [], [], [], 0
    for v in segments:
        v = np.asarray(v, dtype=float)
        if v.size < 4:
            continue
        ys.append(v[2:]), yn.append(v[1:-1]), yp.append(v[:-2])
        cuts.append(slice(start, start + v.size - 2))
        start += v.size - 2
    if not cuts or start < MIN_INNOVATIONS:
        raise SymfallError(f"the regimes' estimate needs at least {MIN_INNOVATIONS} innovations "
                           f"(trajectories of at least 4 velocities), got {start}")
    return np.concatenate(ys), np.concatenate(yn), np.concatenate(yp), cuts


def _log_emissions(u, mu, sigma2) -> np.ndarray:
    return np.stack([-0.5 * (u - mu[s]) ** 2 / sigma2[s] - 0.5 * math.log(2 * math.pi * sigma2[s])
                     for s in range(2)])


def _e_step(data, phi, mu, sigma2, p, q):
    """(γ (2, N), expected transitions (2, 2), log-likelihood) over the trajectories."""
    ys, yn, yp, cuts = data
    u = ys - phi[0] * yn - phi[1] * yp
    log_e = _log_emissions(u, mu, sigma2)
    gamma = np.empty_like(log_e)
    trans, ll = np.zeros((2, 2)), 0.0
    for cut in cuts:
        g, t, lk = forward_backward(log_e[:, cut], p, q)
        gamma[:, cut] = g
        trans += t
        ll += lk
    return gamma, trans, ll


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """Σ a b of two vectors (einsum: no BLAS threads for a 1-D product)."""
    return float(np.einsum("i,i->", a, b))


def _m_step(data, gamma, trans, sigma2, noise_ac):
    """(φ, μ, σ², p, q) maximising the expected complete log-likelihood (φ's normal equations
    corrected for the tracking noise)."""
    ys, yn, yp, _ = data
    wts = gamma / np.asarray(sigma2)[:, None]
    total = wts[0] + wts[1]
    c0, c1, c2 = noise_ac
    g = np.zeros((4, 4))
    h = np.zeros(4)
    sw = float(total.sum())
    tn, tp = total * yn, total * yp
    g[0, 0] = _dot(tn, yn) - sw * c0
    g[1, 1] = _dot(tp, yp) - sw * c0
    g[0, 1] = g[1, 0] = _dot(tn, yp) - sw * c1
    h[0], h[1] = _dot(tn, ys) - sw * c1, _dot(tp, ys) - sw * c2
    for s in range(2):
        g[0, 2 + s] = g[2 + s, 0] = _dot(wts[s], yn)
        g[1, 2 + s] = g[2 + s, 1] = _dot(wts[s], yp)
        g[2 + s, 2 + s] = wts[s].sum()
        h[2 + s] = _dot(wts[s], ys)
    sol = np.linalg.solve(g, h)
    phi, mu = sol[:2], sol[2:]
    u = ys - phi[0] * yn - phi[1] * yp
    floor = 1e-12 * float(np.var(u)) + 1e-300
    s2 = np.array([max(_dot(gamma[s], (u - mu[s]) ** 2) / gamma[s].sum(), floor)
                   for s in range(2)])
    p = float(np.clip(trans[0, 1] / trans[0].sum(), _P_FLOOR, 1 - _P_FLOOR))
    q = float(np.clip(trans[1, 0] / trans[1].sum(), _P_FLOOR, 1 - _P_FLOOR))
    return phi, mu, s2, p, q


def _start(data, noise_ac, split_at):
    """The EM's start: the noise-corrected least-squares AR(2), its residuals split at the
    quantile ``split_at`` into low and high labels, their moments and transition rates."""
    ys, yn, yp, _ = data
    n = ys.size
    c0, c1, c2 = noise_ac
    x = np.stack([yn, yp, np.ones(n)])
    g = np.einsum("in,jn->ij", x, x) - n * np.array([[c0, c1, 0], [c1, c0, 0], [0, 0, 0]])
    h = np.einsum("in,n->i", x, ys) - n * np.array([c1, c2, 0])
    phi = np.linalg.solve(g, h)[:2]
    u = ys - phi[0] * yn - phi[1] * yp
    high = u > np.quantile(u, split_at)
    if min(int(high.sum()), int((~high).sum())) < 2:
        high = u > np.median(u)
    mu = np.array([u[~high].mean(), u[high].mean()])
    s2 = np.array([u[~high].var(), u[high].var()]) + 1e-12 * float(np.var(u))
    stay = np.mean(high[1:] == high[:-1])
    p = float(np.clip((1 - stay) / 2, 1e-3, 0.5))
    return phi, mu, s2, p, p


def fit_switching_recursion(segments, noise_ac=(0.0, 0.0, 0.0), starts=(0.5, 0.9, 0.97)
                            ) -> SwitchingFit:
    """The joint maximum-likelihood fit (module docstring) to the velocity trajectories
    ``segments``, with the tracking noise's autocovariance ``noise_ac`` in the velocity; EM from
    each of ``starts`` (quantile splits of the least-squares residuals), the best kept.
    ``noise_share`` is the larger of the noise's share at the fit's φ and at the least squares'
    (a fit the noise has pulled away from the least squares does not hide it)."""
    from dataclasses import replace

    data = _lags(segments)
    ls = _start(data, noise_ac, 0.5)[0]
    ls_share = _noise_share(ls, noise_ac, float(np.var(data[0] - ls[0] * data[1]
                                                        - ls[1] * data[2])))
    runs = [_em(data, noise_ac, _start(data, noise_ac, split_at), _PROBE) for split_at in starts]
    runs = [r for r in runs if r is not None]
    if not runs:
        raise SymfallError("the regimes' estimate did not converge from any start")
    best = max(runs, key=lambda r: r[0])
    fit = _em(data, noise_ac, best[1], _MAX_ITER)
    if fit is None:
        raise SymfallError("the regimes' estimate did not converge")
    out = _finish(data, noise_ac, *fit[1], fit[2] + _PROBE * len(runs))
    return replace(out, noise_share=max(out.noise_share, ls_share))


def refit_switching_recursion(segments, noise_ac, start: SwitchingFit) -> SwitchingFit | None:
    """The joint fit to ``segments`` by EM started from the fit ``start`` (the bootstrap's
    refit), or None where the EM fails."""
    data = _lags(segments)
    run = _em(data, noise_ac, (np.asarray(start.phi), np.asarray(start.mu),
                               np.asarray(start.sigma2), start.p, start.q), _MAX_ITER)
    return None if run is None else _finish(data, noise_ac, *run[1], run[2])


def _pack(phi, mu, s2, p, q) -> np.ndarray:
    return np.r_[phi, mu, np.log(s2), math.log(p / (1 - p)), math.log(q / (1 - q))]


def _step(data, noise_ac, theta):
    """One EM step in the working coordinates: (the next θ, the E-step's log-likelihood), or
    None where the step fails (the M-step, or a θ whose rates cannot be unpacked)."""
    try:  # (SQUAREM's extrapolation may land where a logit overflows or a rate is 0 or 1)
        phi, mu, s2, p, q = _unpack(theta)
        gamma, trans, ll = _e_step(data, phi, mu, s2, p, q)
        return _pack(*_m_step(data, gamma, trans, s2, noise_ac)), ll
    except (np.linalg.LinAlgError, OverflowError, ValueError, ZeroDivisionError):
        return None


def _em(data, noise_ac, start, iterations: int):
    """EM from ``start`` (φ, μ, σ², p, q) for at most ``iterations`` steps, accelerated by
    SQUAREM (Varadhan & Roland 2008: two steps, the squared extrapolation along them, a
    stabilising step; the plain second step kept where the extrapolation fails): (the last
    log-likelihood, the parameters, the EM steps taken), or None where the M-step fails.
    Converged when no working coordinate moves by more than 1e-6 (μ in units of σ)."""
    theta, ll, steps = _pack(*start), -math.inf, 0
    while steps < iterations:
        one = _step(data, noise_ac, theta)
        two = None if one is None else _step(data, noise_ac, one[0])
        if two is None:
            return None
        steps += 2
        r, v = one[0] - theta, two[0] - 2 * one[0] + theta
        alpha = -min(max(np.linalg.norm(r) / max(np.linalg.norm(v), 1e-300), 1.0), 64.0)
        jump = _step(data, noise_ac, theta - 2 * alpha * r + alpha**2 * v)
        steps += 1
        new, ll = (two if jump is None or not np.all(np.isfinite(jump[0])) else jump)
        scale = np.r_[1, 1, np.full(2, math.exp(-0.5 * max(new[4], new[5]))), np.ones(4)]
        done = np.max(np.abs(new - theta) * scale) < _TOL
        theta = new
        if done:
            break
    return ll, _unpack(theta), steps


def _finish(data, noise_ac, phi, mu, s2, p, q, iterations: int) -> SwitchingFit:
    """The fit, its labels ordered (low: the smaller intercept), its exact log-likelihood."""
    if mu[0] > mu[1]:
        mu, s2, p, q = mu[::-1], s2[::-1], q, p
    theta = np.r_[phi, mu, np.log(s2), math.log(p / (1 - p)), math.log(q / (1 - q))]
    u_var = float(np.var(data[0] - phi[0] * data[1] - phi[1] * data[2]))
    return SwitchingFit(tuple(map(float, phi)), tuple(map(float, mu)), tuple(map(float, s2)),
                        float(p), float(q), _log_likelihood(data, theta), int(iterations),
                        int(data[0].size), _noise_share(phi, noise_ac, u_var))


def _noise_share(phi, noise_ac, u_var: float) -> float:
    """The tracking noise's variance in u over var u: Σ_ij h_i h_j c(|i − j|), h = (1, −φ1, −φ2)
    the weights of u on the noise and c its autocovariance (lags 0, 1, 2)."""
    h = np.array([1.0, -phi[0], -phi[1]])
    var = sum(h[i] * h[j] * noise_ac[abs(i - j)] for i in range(3) for j in range(3))
    return float(var / u_var) if u_var > 0 else 0.0


def _logistic(x: float) -> float:
    """1/(1 + e^(−x)) held within [:data:`_P_FLOOR`, 1 − :data:`_P_FLOOR`], as the M-step holds
    p and q, without overflow at any x (SQUAREM's extrapolation may step far out)."""
    z = math.exp(-abs(float(x)))
    return min(max(1 / (1 + z) if x >= 0 else z / (1 + z), _P_FLOOR), 1 - _P_FLOOR)


def _unpack(theta):
    """(φ, μ, σ², p, q) of the working coordinates (log σ² held within ±700, where e^x is
    finite)."""
    return (theta[:2], theta[2:4], np.exp(np.clip(theta[4:6], -700.0, 700.0)),
            _logistic(theta[6]), _logistic(theta[7]))


def switching_log_likelihood(segments, theta) -> float:
    """The joint model's log-likelihood at the working coordinates ``theta``
    (:meth:`SwitchingFit.theta`), by the forward algorithm's matrix products
    (:func:`symfall.series.label_hmm.log_likelihood`)."""
    return _log_likelihood(_lags(segments), theta)


def _log_likelihood(data, theta) -> float:
    from ..series.label_hmm import emission_terms, log_likelihood

    phi, mu, s2, p, q = _unpack(theta)
    ys, yn, yp, cuts = data
    u = ys - phi[0] * yn - phi[1] * yp
    emission = {"m1": mu[0], "m2": mu[1], "var1": s2[0], "var2": s2[1]}
    w, kappa = q / (p + q), 1 - p - q
    return float(sum(log_likelihood(emission_terms(u[c], emission), w, [kappa])[0]
                     for c in cuts))


#: Steps of the numerical Hessian in the working coordinates (μ's in units of σ_low).
_STEPS = np.array([3e-4, 3e-4, 3e-3, 3e-3, 3e-3, 3e-3, 3e-3, 3e-3])


def information_covariance(segments, fit: SwitchingFit) -> np.ndarray:
    """The inverse of the observed information in the working coordinates: central second
    differences of the log-likelihood (NaN where the Hessian is not negative definite)."""
    data = _lags(segments)
    theta = fit.theta()
    h = _STEPS.copy()
    h[2:4] *= math.sqrt(fit.sigma2[0])
    n = theta.size
    f0 = _log_likelihood(data, theta)
    hess = np.empty((n, n))
    for a in range(n):
        ea = np.eye(n)[a] * h[a]
        hess[a, a] = (_log_likelihood(data, theta + ea) - 2 * f0
                      + _log_likelihood(data, theta - ea)) / h[a] ** 2
        for b in range(a + 1, n):
            eb = np.eye(n)[b] * h[b]
            hess[a, b] = hess[b, a] = (
                _log_likelihood(data, theta + ea + eb) - _log_likelihood(data, theta + ea - eb)
                - _log_likelihood(data, theta - ea + eb)
                + _log_likelihood(data, theta - ea - eb)) / (4 * h[a] * h[b])
    if not np.all(np.isfinite(hess)) or np.linalg.eigvalsh(-hess).min() <= 0:
        return np.full((n, n), np.nan)
    return np.linalg.inv(-hess)


def chain_standard_errors(fit: SwitchingFit, cov: np.ndarray) -> dict:
    """Standard errors of κ, p, q and the chain's weight w by the delta method."""
    p, q = fit.p, fit.q
    dp, dq = p * (1 - p), q * (1 - q)  # d p / d logit p
    grads = {"kappa": (-dp, -dq), "p": (dp, 0.0), "q": (0.0, dq),
             "weight": (-q / (p + q) ** 2 * dp, p / (p + q) ** 2 * dq)}
    sub = cov[6:8, 6:8]
    out = {}
    for key, g in grads.items():
        var = float(np.asarray(g) @ sub @ np.asarray(g))
        out[key] = math.sqrt(var) if math.isfinite(var) and var >= 0 else math.nan
    return out
