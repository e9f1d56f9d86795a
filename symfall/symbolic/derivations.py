r"""The paper's derivations, carried out symbolically from the recursion.

Nothing here types in a result of the paper.  Starting from the recursion built in
:mod:`symfall.symbolic.expressions` (soft-Lasso term + ε · Stokes term, solved for v_{n+1}), the expectation
operator of a stationary second-order process is applied to the step and to its products with the
state, and the resulting linear equations are solved symbolically:

* unbiasedness (newmain1): E v_{n+1} given E v_n = E v_{n−1} = v̄ and E η = 0;
* the covariance equation and (relation0and1): E[(v_n − v̄)(v_{n+1} − v̄)] = γ(1), solved for γ(1);
* the variance identity: E[(v_{n+1} − v̄)²] = γ(0) with that γ(1), solved for γ(0);
* (epsilonequation): γ(0) = var(η), the condition that fixes ε, and its polynomial form;
* the AR(2) characteristic polynomial z² − φ1 z − φ2 whose Jury conditions give the
  stationarity region.

The stationary moments used: E x_n = E x_{n−1} = 0 (x = v − v̄), E x_n² = E x_{n−1}² = γ(0),
E x_n x_{n−1} = γ(1), E η_n = 0, E η_n² = var(η) = σ_η², and η_n independent of the past
(E x η = 0).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from . import expressions as sym
from .algebra import Frac, degree_bound, expectation, solve_affine, taylor_coefficients

__all__ = ["RecursionDerivation", "derive", "epsilon_polynomial", "epsilon_polynomial_function",
           "effective_omega2"]


def effective_omega2(omega2, discretisation: str):
    """The ω² that the paper's printed formulas take for a discretisation.

    The consistent soft-Lasso term v_{n+1} − 2v_n + v_{n−1} + ω²(v_n − v̄) = ω²kη is the printed
    one, 2ω̃²(…) = 2ω̃²kη, with ω̃² = ω²/2; so every printed identity holds for the consistent
    variant with ω² replaced by ω²/2 (and its stationarity region reads 0 < ω²/2 + ελ < 2).
    """
    if discretisation == "paper":
        return omega2
    if discretisation == "consistent":
        return omega2 / 2
    raise ValueError(f"unknown discretisation {discretisation!r}")


@dataclass(frozen=True)
class RecursionDerivation:
    """Everything derived from the recursion of one discretisation (all CasADi SX).

    The residual R of (newmain) is affine in v_{n+1}: R = L1 v_{n+1} − numerator, so that
    L1 x_{n+1} = N(x_{n−1}, x_n, η_n) with x = v − v̄.  The derivation works with the polynomial
    L1 and N (no division), and divides only where a result is solved for.

    Attributes
    ----------
    s : the recursion symbols (v_{n−1}, v_n, v_{n+1}, η, ε, ω², λ, v̄, k).
    x_prev, x_n : centred states x_{n−1} = v_{n−1} − v̄, x_n = v_n − v̄.
    gamma0, gamma1, var_eta : the symbols γ(0), γ(1), var(η).
    step : v_{n+1}(v_{n−1}, v_n, η_n), solved from (newmain).
    l1, numerator : L1 = ∂R/∂v_{n+1} and N = L1 x_{n+1} (centred).
    mean_next : E v_{n+1} = v̄ + E[N]/L1 under the stationary moments (Frac)  (unbiasedness).
    covariance_equation : E[x_n N] − L1 γ(1), which vanishes               (covariance of newmain1).
    gamma1_solved : γ(1) solved from it (Frac)                               (relation0and1).
    variance_equation : E[N²] − L1² γ(0) with γ(1) eliminated (resultant of the two equations,
        polynomial), which vanishes                                         (variance identity).
    gamma0_solved : γ(0) solved from it (Frac).
    variance_ratio : γ(0)/var(η) (Frac); (epsilonequation) is variance_ratio = 1.
    phi1, phi2 : the step's AR(2) coefficients φ1 = ∂N/∂x_n / L1, φ2 = ∂N/∂x_{n−1} / L1 (Frac).
    char_at_1, char_at_minus1 : p(1), p(−1) of the characteristic polynomial p(z) = z² − φ1 z − φ2
        (Frac).

    Fracs (:class:`symfall.symbolic.algebra.Frac`) keep numerator and denominator apart, so identities
    between them are checked as polynomial identities after clearing denominators.
    """

    discretisation: str
    s: sym.RecursionSymbols
    x_prev: ca.SX
    x_n: ca.SX
    gamma0: ca.SX
    gamma1: ca.SX
    var_eta: ca.SX
    step: ca.SX
    l1: ca.SX
    numerator: ca.SX
    mean_next: Frac
    covariance_equation: ca.SX
    gamma1_solved: Frac
    variance_equation: ca.SX
    gamma0_solved: Frac
    variance_ratio: Frac
    phi1: Frac
    phi2: Frac
    char_at_1: Frac
    char_at_minus1: Frac


@functools.lru_cache(maxsize=None)
def derive(discretisation: str = "paper") -> RecursionDerivation:
    """Run the paper's derivation on the recursion of ``discretisation`` ("paper"/"consistent")."""
    s = sym.recursion_symbols()
    x_prev, x_n = ca.SX.sym("x_prev"), ca.SX.sym("x_n")
    gamma0, gamma1, var_eta = ca.SX.sym("gamma0"), ca.SX.sym("gamma1"), ca.SX.sym("var_eta")
    residual = sym.newmain_residual(s, discretisation)
    r0, l1 = solve_affine(residual, s.v_next, form="parts")
    # L1 (v̄ + x_{n+1}) + r0 = 0  =>  L1 x_{n+1} = −r0 − L1 v̄ =: N, in centred states
    numerator = ca.substitute(-r0 - l1 * s.vbar, ca.vertcat(s.v_prev, s.v_n),
                              ca.vertcat(s.vbar + x_prev, s.vbar + x_n))
    randoms = [x_prev, x_n, s.eta]
    moments = {
        (1, 0, 0): 0, (0, 1, 0): 0, (0, 0, 1): 0,
        (2, 0, 0): gamma0, (0, 2, 0): gamma0, (1, 1, 0): gamma1,
        (0, 0, 2): var_eta, (1, 0, 1): 0, (0, 1, 1): 0,
    }
    mean_next = s.vbar + Frac(expectation(numerator, randoms, moments), l1)
    covariance_equation = expectation(x_n * numerator, randoms, moments) - l1 * gamma1
    c0, c1 = solve_affine(covariance_equation, gamma1, form="parts")
    gamma1_solved = Frac(-c0, c1)
    raw_variance = expectation(numerator * numerator, randoms, moments) - l1 * l1 * gamma0
    v0, v1 = solve_affine(raw_variance, gamma1, form="parts")
    variance_equation = v0 * c1 - v1 * c0  # γ(1) eliminated: resultant of the two equations
    g0, g1 = solve_affine(variance_equation, gamma0, form="parts")
    gamma0_solved = Frac(-g0, g1)
    variance_ratio = gamma0_solved / var_eta
    step = sym.recursion_step(s, discretisation)
    phi1 = Frac(ca.jacobian(numerator, x_n), l1)
    phi2 = Frac(ca.jacobian(numerator, x_prev), l1)
    return RecursionDerivation(
        discretisation, s, x_prev, x_n, gamma0, gamma1, var_eta, step, l1, numerator, mean_next,
        covariance_equation, gamma1_solved, variance_equation, gamma0_solved, variance_ratio,
        phi1, phi2, 1 - phi1 - phi2, 1 + phi1 - phi2,
    )


@functools.lru_cache(maxsize=None)
def _epsilon_monomials(discretisation: str) -> dict[tuple[int, int, int, int], float]:
    r"""The ε equation in expanded form: {(i, j, l, m): c} for c · ε^i (ω²)^j λ^l k^m.

    The variance equation (γ(1) eliminated, no division anywhere) at γ(0) = var(η) = 1 is a
    polynomial in (ε, ω², λ, k) (the condition γ(0) = var(η) of (epsilonequation) is
    homogeneous in var(η); v̄ cancels and is set to 0 — the tests check ∂/∂v̄ = 0).  Its monomial
    coefficients are read off as Taylor coefficients at the origin (exact for a polynomial, up to
    its degree bound).  Evaluating the expanded form avoids the cancellation of the unexpanded
    graph (terms of size 1 cancelling to size ω⁴k² for small ω²).
    """
    d = derive(discretisation)
    s = d.s
    poly = ca.substitute(d.variance_equation, ca.vertcat(d.gamma0, d.var_eta, s.vbar),
                         ca.vertcat(1, 1, 0))
    variables = [s.eps, s.omega2, s.lam, s.k]
    degree, _ = degree_bound(poly, variables)
    coefficients = taylor_coefficients(poly, variables, degree)[0].coefficients
    biggest = max(abs(c) for c in coefficients.values())
    out = {}
    for alpha, c in coefficients.items():
        if abs(c) > 1e-12 * biggest:
            out[tuple(alpha.count(j) for j in range(4))] = c
    return out


@functools.lru_cache(maxsize=None)
def epsilon_polynomial(discretisation: str = "paper"):
    r"""The ε equation as a polynomial P(ε) = 0, derived from the recursion (expanded form).

    Returns (P, eps, omega2, lam, k2) as SX, k = √k2.  For the printed discretisation P is
    8 [(2 − ω² − ελ)(ω² + ελ)ε − ω⁴k²] (the tests check it against the printed form).
    """
    eps, omega2, lam, k2 = (ca.SX.sym(n) for n in ("eps", "omega2", "lam", "k2"))
    k = ca.sqrt(k2)
    poly = ca.SX(0)
    for (i, j, l, m), c in sorted(_epsilon_monomials(discretisation).items()):
        k_power = k2 ** (m // 2) if m % 2 == 0 else k ** m
        poly += c * eps**i * omega2**j * lam**l * k_power
    return poly, eps, omega2, lam, k2


@functools.lru_cache(maxsize=None)
def epsilon_polynomial_function(discretisation: str = "paper") -> ca.Function:
    """CasADi Function ``(omega2, lam, k2) -> coeffs`` of P(ε), ascending powers of ε."""
    _, eps, omega2, lam, k2 = epsilon_polynomial(discretisation)
    k = ca.sqrt(k2)
    monomials = _epsilon_monomials(discretisation)
    degree = max(i for i, _, _, _ in monomials)
    coeffs = [ca.SX(0) for _ in range(degree + 1)]
    for (i, j, l, m), c in sorted(monomials.items()):
        k_power = k2 ** (m // 2) if m % 2 == 0 else k ** m
        coeffs[i] += c * omega2**j * lam**l * k_power
    return ca.Function(
        f"epsilon_polynomial_{discretisation}", [omega2, lam, k2], [ca.vertcat(*coeffs)],
        ["omega2", "lam", "k2"], ["coeffs"],
    )
