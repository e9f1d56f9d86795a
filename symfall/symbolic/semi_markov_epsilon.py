r"""ε for a drive of any stationary autocovariance: the semi-Markov chain's (beyond the paper).

Beyond the paper (docs/paper.md §7).  The recursion (newmain) as an AR(2),
x_{n+1} = φ1 x_n + φ2 x_{n−1} + ψ η_n (x = v − v̄; φ1, φ2, ψ of ε from the derived
:func:`symfall.symbolic.expressions.ar2_coefficients_function`), is a linear filter of the drive:
x_n = ψ Σ_j h_j η_{n−1−j}, h the impulse response of the AR(2) with unit input.  For a stationary
drive of autocovariance γ_η(h),

    γ(0) = Σ_h γ_η(h) g(h),   g(h) = ψ² (2 − δ_{h0}) γ_AR(h),   γ_AR(h) = Σ_j h_j h_{j+h},

γ_AR the autocovariance of the unit-innovation AR(2):
γ_AR(0) = (1 − φ2)/((1 + φ2)((1 − φ2)² − φ1²)), γ_AR(1) = φ1 γ_AR(0)/(1 − φ2),
γ_AR(h) = φ1 γ_AR(h − 1) + φ2 γ_AR(h − 2) (h ≥ 0 in the sum).  The semi-Markov drive
η_n = c_n + e_n (c the part means' centred value, e white within the part) has γ_η(0) = σ_η² and
γ_η(h) = (m_high − m_low)² Cov(1{high}_n, 1{high}_{n+h}) for h ≥ 1, the indicator's
autocovariance of the chain (:func:`symfall.mixtures.semi_markov.indicator_autocovariance`).
The ε equation γ(0) = σ_η² reads F(ε) = 0 with

    F(ε) = ψ² [γ_AR(0) + 2 Σ_{h=1}^{H} ρ_η(h) γ_AR(h)] − 1,   ρ_η(h) = γ_η(h)/σ_η².

For the white drive (ρ_η = 0) it is the paper's (epsilonequation); for the two-state chain's
ρ_η(h) = r κ^h it is the generalised quartic's equation (the tests check both).

Truncation.  With |ρ_η(h)| ≤ r (r = var c/σ_η², the persistent share) and |h_i| ≤ (i + 1)ρ^i
(ρ the AR(2)'s spectral radius: h_i = Σ_{k ≤ i} z1^k z2^{i−k}), the sum's tail beyond H is at
most B_H = 2ψ² r ρ^{H+1} (H + 2 − (H + 1)ρ)/(1 − ρ)⁴.  H starts at :data:`FIRST_LAGS` and is
doubled until B_H ≤ :data:`TRUNCATION` at the selected root (at most :data:`MAX_LAGS`).

Roots.  F is scanned on a grid of the admissible interval ε > 0, 0 < ω² + ελ < 2 (ω²/2 for the
consistent discretisation), every sign change is polished by CasADi's Newton ``rootfinder`` on F
(the same expression, built over H lags), bisected in doubles where Newton leaves the bracket, and
the admissible root with the smallest spectral radius is selected, as for the other ε equations.
Units: ω² per step², λ per step, ε, k², ρ_η dimensionless.
"""

from __future__ import annotations

import functools
import math
from typing import Callable

import casadi as ca
import numpy as np

from .derivations import effective_omega2
from .epsilon import EpsilonSolution, ar2_spectral_radius
from .expressions import ar2_coefficients_function
from ..errors import SymfallError

__all__ = ["FIRST_LAGS", "MAX_LAGS", "TRUNCATION", "variance_ratio", "truncation_bound",
           "solve_drive_epsilon"]

FIRST_LAGS = 2048
MAX_LAGS = 1 << 17
TRUNCATION = 1e-10
_GRID = 4000


def _coefficients(eps, omega2: float, lam: float, k: float, disc: str):
    """(φ1, φ2, ψ) at the ε's (numpy arrays), by the derived coefficient function."""
    eps = np.atleast_1d(np.asarray(eps, dtype=float))
    f = ar2_coefficients_function(disc).map(eps.size)
    n = eps.size
    out = f(eps[None, :], np.full((1, n), omega2), np.full((1, n), lam), np.zeros((1, n)),
            np.full((1, n), k))
    return tuple(np.asarray(o, dtype=float).ravel() for o in out[:3])


def variance_ratio(eps, omega2: float, lam: float, k2: float, disc: str,
                   rho_eta: np.ndarray) -> np.ndarray:
    """γ(0)/σ_η² at each ε (numpy, vectorised): F(ε) + 1 (module docstring); ``rho_eta`` holds
    ρ_η(1 … H)."""
    phi1, phi2, psi = _coefficients(eps, omega2, lam, math.sqrt(k2), disc)
    with np.errstate(all="ignore"):
        g0 = (1 - phi2) / ((1 + phi2) * ((1 - phi2) ** 2 - phi1 ** 2))
        prev2, prev1 = g0, phi1 * g0 / (1 - phi2)
        acc = np.zeros_like(g0)
        for h, rho in enumerate(np.asarray(rho_eta, dtype=float), start=1):
            if h > 1:
                prev2, prev1 = prev1, phi1 * prev1 + phi2 * prev2
            acc += rho * prev1
        return psi ** 2 * (g0 + 2 * acc)


def truncation_bound(eps: float, omega2: float, lam: float, k2: float, disc: str, r: float,
                     lags: int) -> float:
    """B_H (module docstring): a bound on |γ(0)/σ_η² over lags beyond H|."""
    phi1, phi2, psi = (float(x[0]) for x in _coefficients(eps, omega2, lam, math.sqrt(k2), disc))
    rho = ar2_spectral_radius(phi1, phi2)
    if not rho < 1:
        return math.inf
    H = lags
    return float(2 * psi ** 2 * r * rho ** (H + 1) * (H + 2 - (H + 1) * rho) / (1 - rho) ** 4)


@functools.lru_cache(maxsize=8)
def _newton(disc: str, lags: int) -> ca.Function:
    """CasADi Newton rootfinder (ε0, (ω², λ, k, ρ_η(1 … H))) → ε of F = 0."""
    eps = ca.SX.sym("eps")
    p = ca.SX.sym("p", 3 + lags)
    phi1, phi2, psi, _ = ar2_coefficients_function(disc)(eps, p[0], p[1], 0, p[2])
    g0 = (1 - phi2) / ((1 + phi2) * ((1 - phi2) ** 2 - phi1 ** 2))
    prev2, prev1 = g0, phi1 * g0 / (1 - phi2)
    acc = p[3] * prev1
    for h in range(2, lags + 1):
        prev2, prev1 = prev1, phi1 * prev1 + phi2 * prev2
        acc = acc + p[2 + h] * prev1
    g = psi ** 2 * (g0 + 2 * acc) - 1
    return ca.rootfinder(f"drive_epsilon_newton_{disc}_{lags}", "newton",
                         {"x": eps, "p": p, "g": g},
                         {"error_on_fail": False, "abstol": 1e-14, "abstolStep": 0.0,
                          "max_iter": 50, "show_eval_warnings": False})


def _interval(omega2: float, lam: float, disc: str) -> tuple[float, float]:
    """The admissible (ε_lo, ε_hi): ε > 0 and 0 < ω² + ελ < 2 (the discretisation's ω²)."""
    w = effective_omega2(omega2, disc)
    if lam == 0:
        if not 0 < w < 2:
            return math.nan, math.nan
        return 0.0, math.inf
    lo, hi = max(0.0, -w / lam), (2 - w) / lam
    return (lo, hi) if hi > lo else (math.nan, math.nan)


def _grid(lo: float, hi: float) -> np.ndarray:
    """Grid points inside (lo, hi), dense near both ends (where ρ → 1)."""
    if math.isinf(hi):
        return np.geomspace(1e-12, 1e12, _GRID)
    u = np.linspace(0, 1, _GRID)[1:-1]
    t = np.concatenate([0.5 * (1 - np.cos(np.pi * u)), np.geomspace(1e-14, 1e-3, 200),
                        1 - np.geomspace(1e-14, 1e-3, 200)])
    return np.unique(lo + (hi - lo) * np.clip(t, 0, 1))[1:-1]


def _polish(lo: float, hi: float, args, rho_eta: np.ndarray, newton: ca.Function) -> float:
    """The root of F in the bracket (lo, hi): Newton from its midpoint, else bisection."""
    omega2, lam, k2, disc = args
    p = np.concatenate([[omega2, lam, math.sqrt(k2)], rho_eta])
    x = float(newton(0.5 * (lo + hi), p))
    if lo <= x <= hi and math.isfinite(x):
        return x
    f = (lambda e: float(variance_ratio(e, omega2, lam, k2, disc, rho_eta)[0]) - 1)
    flo = f(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if (f(mid) > 0) == (flo > 0):
            lo, flo = mid, f(mid)
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _roots(omega2, lam, k2, disc, rho_eta) -> list[float]:
    """Every sign change of F on the grid of the admissible interval, polished."""
    lo, hi = _interval(omega2, lam, disc)
    if math.isnan(lo):
        return []
    grid = _grid(lo, hi)
    f = variance_ratio(grid, omega2, lam, k2, disc, rho_eta) - 1
    ok = np.isfinite(f)
    grid, f = grid[ok], f[ok]
    change = np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) <= 0)
    newton = _newton(disc, rho_eta.size)
    roots = [_polish(grid[i], grid[i + 1], (omega2, lam, k2, disc), rho_eta, newton)
             for i in change]
    return sorted(set(roots))


def solve_drive_epsilon(omega2: float, lam: float, k2: float, disc: str,
                        rho_eta: Callable[[int], np.ndarray], r: float) -> tuple:
    """(the :class:`~symfall.symbolic.epsilon.EpsilonSolution` of F(ε) = 0, its record: the lags
    H and the truncation bound B_H at the selected root).  ``rho_eta(H)`` gives ρ_η(1 … H);
    ``r`` bounds |ρ_η| (the persistent share).  SymfallError when no H ≤ MAX_LAGS meets the
    truncation bound at the selected root."""
    lags = FIRST_LAGS
    while True:
        rho = np.asarray(rho_eta(lags), dtype=float)
        roots = _roots(omega2, lam, k2, disc, rho)
        rhos = []
        for x in roots:
            phi1, phi2, _ = (float(v[0]) for v in _coefficients(x, omega2, lam,
                                                                math.sqrt(k2), disc))
            rhos.append(ar2_spectral_radius(phi1, phi2))
        index = int(np.argmin(rhos)) if roots else None
        bound = (truncation_bound(roots[index], omega2, lam, k2, disc, r, lags)
                 if index is not None else 0.0)
        if bound <= TRUNCATION or lags >= MAX_LAGS:
            break
        lags *= 2
    if bound > TRUNCATION:
        raise SymfallError(f"the drive's ε: the sum over {lags} lags leaves a tail bound of "
                           f"{bound:.3g} > {TRUNCATION:g} (the recursion mixes too slowly)")
    n = len(roots)
    sol = EpsilonSolution(omega2, lam, k2, disc, tuple(roots), (True,) * n, tuple(rhos),
                          ("",) * n, roots[index] if index is not None else None, index, ())
    return sol, {"drive": "semi-markov", "lags": lags, "truncation_bound": bound}
