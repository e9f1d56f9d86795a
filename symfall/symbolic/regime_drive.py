r"""The regime-switching soft-Lasso model, derived from the recursion (beyond the paper, §7).

The paper draws the noise η_n of (newmain) independently at every step.  Here the part (low or
high) from which V_n is drawn follows a two-state Markov chain s_n with persistence
κ = 1 − p − q (p = P(low → high), q = P(high → low)), keeping the stationary share w of the low
part, so that the marginal law of η is the paper's.  Decompose

    η_n = c_n + e_n,   c_n = m_{s_n} − E V (the chain's centred part mean),
                       e_n = V_n − m_{s_n} (the within-part scatter),

with E[c_{n+1} | c_n, past] = κ c_n (so c_{n+1} = κ c_n + u_{n+1}, u a martingale difference),
var c = w(1 − w)(m_high − m_low)² = r σ_η² (r the persistent share of var η) and
var e = (1 − r) σ_η², e_n uncorrelated with c and with the past.  κ = 0 is the paper's model.

The derivation (nothing typed in).  The recursion of one discretisation, as built in
:mod:`symfall.symbolic.expressions`, is L1 x_{n+1} = N(x_{n−1}, x_n, η_n) with x = v − v̄.  The
joint state z_n = (x_n, x_{n−1}, c_n) is a linear Markov system z_{n+1} = A z_n + (noise), and its
stationary covariance Σ = [[γ(0), γ(1), g], [γ(1), γ(0), h], [g, h, var c]] solves the discrete
Lyapunov equation Σ = A Σ Aᵀ + Q.  Its four unknown entries (γ(0), γ(1), g = E x_n c_n,
h = E x_{n−1} c_n) are fixed by four distinct entries of that equation, obtained here by the
engine's expectation operator (:func:`symfall.symbolic.algebra.expectation`) applied to

    E[x_{n+1} c_{n+1}] = g,   E[x_n c_{n+1}] = h,   E[x_{n+1} x_n] = γ(1),   E[x_{n+1}²] = γ(0),

with x_{n+1} = N / L1 (multiplied through by L1, no division) and c_{n+1} = κ c_n + u_{n+1}.  The
linear system M θ = b is solved by Cramer's rule (determinants of CasADi SX): θ_i = det M_i / det M,
so no spurious common factor enters (det M = −8 ε (1 − a²) D, checked).  Then

* unbiasedness: E v_{n+1} = v̄ (E c = E e = 0);
* E[x_n η_n] = g = 2κ ω² k r σ_η² / D, D = (1 + ε) − 2κa + (1 − ε)κ², a = 1 − ω² − ελ;
* the lag-1 relation that replaces (relation0and1): γ(1) = a γ(0) + ω² k g;
* the lag-j relation (j ≥ 2): (1 + ε) γ(j) = 2a γ(j−1) − (1 − ε) γ(j−2) + 2ω² k κ^{j−1} g, the
  chain's E[c_n | c_{n−j+1}] = κ^{j−1} c_{n−j+1} iterated symbolically;
* the variance: ε (1 − a²) γ(0) = ω⁴k² σ_η² [1 + 2κ r (a(1 + ε) − (1 − ε)κ)/D];
* the generalised ε equation γ(0) = σ_η²: ε(1 − a²) D − ω⁴k² [D + 2κ r (a(1 + ε) − (1 − ε)κ)] = 0,
  a quartic in ε with coefficients in (ω², λ, k², κ, r).  At κ = 0, D = 1 + ε and it is (1 + ε)
  times the paper's cubic (2 − ω² − ελ)(ω² + ελ)ε − ω⁴k² (the root ε = −1, where L1 = 1 + ε
  vanishes, is never admissible).

ω² reads ω²/2 in these closed forms for the consistent discretisation
(:func:`symfall.symbolic.derivations.effective_omega2`).  Units: time in samples; ω² per step²,
λ per step, κ, r, ε, k dimensionless, γ's and σ_η² velocity².
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import casadi as ca

from . import expressions as sym
from .algebra import Frac, degree_bound, expectation, solve_affine, taylor_coefficients

__all__ = ["MarkovDerivation", "derive_markov", "lag_relations", "markov_epsilon_monomials",
           "markov_epsilon_polynomial_function"]


@dataclass(frozen=True)
class MarkovDerivation:
    """Everything derived from the recursion of one discretisation with the chain's drive.

    Attributes (CasADi SX; Fracs keep numerator and denominator apart)
    ----------
    s : the recursion symbols (v_{n−1}, v_n, v_{n+1}, η, ε, ω², λ, v̄, k).
    kappa, r, var_eta : κ, r and σ_η² = var η (var c = r σ_η², var e = (1 − r) σ_η²).
    x_prev, x_n, c, e, u : x_{n−1}, x_n, c_n, e_n, u_{n+1} (random symbols).
    gamma0, gamma1, g, h : the unknown moments γ(0), γ(1), E x_n c_n, E x_{n−1} c_n.
    l1, numerator : L1 and N = L1 x_{n+1} with η_n = c_n + e_n.
    equations : the four Lyapunov entries (each = 0), affine in (γ(0), γ(1), g, h).
    matrix, rhs : M and b of M θ = b, θ = (γ(0), γ(1), g, h).
    mean_next : E v_{n+1} (Frac)                                           (unbiasedness).
    gamma0_solved, gamma1_solved, g_solved, h_solved : θ by Cramer's rule (Fracs).
    gamma1_relation : the covariance entry solved for γ(1), g kept a symbol (Frac).
    epsilon_equation : det M_0 − σ_η² det M at σ_η² = 1, v̄ = 0: polynomial in
        (ε, ω², λ, k, κ, r), zero iff γ(0) = σ_η² (where det M ≠ 0).
    """

    discretisation: str
    s: sym.RecursionSymbols
    kappa: ca.SX
    r: ca.SX
    var_eta: ca.SX
    x_prev: ca.SX
    x_n: ca.SX
    c: ca.SX
    e: ca.SX
    u: ca.SX
    gamma0: ca.SX
    gamma1: ca.SX
    g: ca.SX
    h: ca.SX
    l1: ca.SX
    numerator: ca.SX
    equations: tuple
    matrix: ca.SX
    rhs: ca.SX
    mean_next: Frac
    gamma0_solved: Frac
    gamma1_solved: Frac
    g_solved: Frac
    h_solved: Frac
    gamma1_relation: Frac
    epsilon_equation: ca.SX


def _second_moments(randoms, table: dict) -> dict:
    """Moments {exponents: value} of degree 1 (all 0) and 2 (``table`` by name pair, else 0)."""
    n = len(randoms)
    names = [x.name() for x in randoms]
    out = {}
    for i in range(n):
        out[tuple(int(j == i) for j in range(n))] = 0
    for i, j in itertools.combinations_with_replacement(range(n), 2):
        exps = [0] * n
        exps[i] += 1
        exps[j] += 1
        key = (names[i], names[j])
        out[tuple(exps)] = table.get(key, table.get(key[::-1], 0))
    return out


def _centred_numerator(s: sym.RecursionSymbols, discretisation: str, x_prev, x_n, eta):
    """(L1, N): L1 x_{n+1} = N(x_{n−1}, x_n, η) from the residual of (newmain) (no division)."""
    r0, l1 = solve_affine(sym.newmain_residual(s, discretisation), s.v_next, form="parts")
    numerator = ca.substitute(-r0 - l1 * s.vbar, ca.vertcat(s.v_prev, s.v_n, s.eta),
                              ca.vertcat(s.vbar + x_prev, s.vbar + x_n, eta))
    return l1, numerator


def _cramer(matrix, rhs) -> list[Frac]:
    """θ_i = det M_i / det M (M_i: column i replaced by b), each a Frac of two determinants."""
    det = ca.det(matrix)
    out = []
    for i in range(matrix.size2()):
        mi = ca.SX(matrix)
        mi[:, i] = rhs
        out.append(Frac(ca.det(mi), det))
    return out


@functools.lru_cache(maxsize=None)
def derive_markov(discretisation: str = "paper") -> MarkovDerivation:
    """Run the derivation for the chain-driven recursion of ``discretisation``."""
    s = sym.recursion_symbols()
    kappa, r, var_eta = (ca.SX.sym(n) for n in ("kappa", "r", "var_eta"))
    x_prev, x_n, c, e, u = (ca.SX.sym(n) for n in ("x_prev", "x_n", "c", "e", "u"))
    gamma0, gamma1, g, h = (ca.SX.sym(n) for n in ("gamma0", "gamma1", "g", "h"))
    l1, numerator = _centred_numerator(s, discretisation, x_prev, x_n, c + e)
    var_c = r * var_eta
    randoms = [x_prev, x_n, c, e, u]
    moments = _second_moments(randoms, {
        ("x_prev", "x_prev"): gamma0, ("x_n", "x_n"): gamma0, ("x_prev", "x_n"): gamma1,
        ("x_n", "c"): g, ("x_prev", "c"): h, ("c", "c"): var_c,
        ("e", "e"): var_eta - var_c, ("u", "u"): (1 - kappa**2) * var_c,
    })
    c_next = kappa * c + u
    equations = (
        expectation(numerator * c_next, randoms, moments) - l1 * g,
        expectation(x_n * c_next, randoms, moments) - h,
        expectation(x_n * numerator, randoms, moments) - l1 * gamma1,
        expectation(numerator * numerator, randoms, moments) - l1 * l1 * gamma0,
    )
    unknowns = ca.vertcat(gamma0, gamma1, g, h)
    eqs = ca.vertcat(*equations)
    matrix = ca.jacobian(eqs, unknowns)
    rhs = -ca.substitute(eqs, unknowns, ca.SX.zeros(4))
    g0, g1, gg, hh = _cramer(matrix, rhs)
    mean_next = s.vbar + Frac(expectation(numerator, randoms, moments), l1)
    relation = solve_affine(equations[2], gamma1, form="fraction")
    poly = ca.substitute(g0.num - var_eta * g0.den, ca.vertcat(var_eta, s.vbar), ca.vertcat(1, 0))
    return MarkovDerivation(
        discretisation, s, kappa, r, var_eta, x_prev, x_n, c, e, u, gamma0, gamma1, g, h, l1,
        numerator, equations, matrix, rhs, mean_next, g0, g1, gg, hh, relation, poly,
    )


def lag_relations(discretisation: str = "paper", lags=(2, 3)) -> tuple[list[Frac], list, ca.SX]:
    """γ(j) for j in ``lags`` from the recursion: E[x_{n+1} x_{n+1−j}] = E[N x_{n+1−j}] / L1.

    The drive is carried back along the chain: c_n = κ^{j−1} c_{n+1−j} + Σ_{i<j−1} κ^i u_{n−i}
    (the step c_{m+1} = κ c_m + u_{m+1} iterated symbolically), with E[c_{n+1−j} x_{n+1−j}] = g and
    every u and e uncorrelated with x_{n+1−j}.  Returns (the γ(j) as Fracs in the symbols
    γ(j−1), γ(j−2), g, the lag symbols γ(0) … γ(max lag − 1), the chain symbol g) — with the
    derivation's own symbols for ε, ω², λ, k, κ (of :func:`derive_markov`).
    """
    d = derive_markov(discretisation)
    gammas = [d.gamma0, d.gamma1] + [ca.SX.sym(f"gamma{j}") for j in range(2, max(lags))]
    x_lag, e_n = ca.SX.sym("x_lag"), ca.SX.sym("e_n")
    out = []
    for j in lags:
        c_lag = ca.SX.sym("c_lag")
        us = [ca.SX.sym(f"u{i}") for i in range(j - 1)]
        c_n = c_lag
        for u_step in us:  # c_{m+1} = κ c_m + u_{m+1}, from c_{n+1−j} up to c_n
            c_n = d.kappa * c_n + u_step
        _, numerator = _centred_numerator(d.s, discretisation, d.x_prev, d.x_n, c_n + e_n)
        randoms = [d.x_prev, d.x_n, c_lag, e_n, x_lag, *us]
        table = {("x_n", "x_lag"): gammas[j - 1], ("x_prev", "x_lag"): gammas[j - 2],
                 ("c_lag", "x_lag"): d.g}
        moments = _second_moments(randoms, table)
        out.append(Frac(expectation(numerator * x_lag, randoms, moments), d.l1))
    return out, gammas, d.g


@functools.lru_cache(maxsize=None)
def markov_epsilon_monomials(discretisation: str = "paper") -> tuple:
    r"""The generalised ε equation's monomials ((i, j, l, m, p, q), c): c ε^i (ω²)^j λ^l k^m κ^p r^q.

    Read off the derived polynomial (:attr:`MarkovDerivation.epsilon_equation`) as Taylor
    coefficients at the origin, exact for a polynomial up to its degree bound; c are integers
    (rounded, with a check).
    """
    d = derive_markov(discretisation)
    s = d.s
    variables = [s.eps, s.omega2, s.lam, s.k, d.kappa, d.r]
    poly = d.epsilon_equation
    degree, _ = degree_bound(poly, variables)
    coefficients = taylor_coefficients(poly, variables, degree)[0].coefficients
    out = []
    for alpha, c in coefficients.items():
        if abs(c - round(c)) > 1e-9 * max(1.0, abs(c)):
            raise ValueError(f"the generalised ε polynomial's coefficient {c!r} is not an integer")
        if round(c):
            out.append((tuple(alpha.count(j) for j in range(6)), int(round(c))))
    return tuple(sorted(out))


@functools.lru_cache(maxsize=None)
def markov_epsilon_polynomial_function(discretisation: str = "paper") -> ca.Function:
    """CasADi Function ``(omega2, lam, k2, kappa, r) -> coeffs`` of the generalised P(ε),
    ascending powers of ε (k enters through k² only: odd powers of k are checked absent)."""
    omega2, lam, k2, kappa, r = (ca.SX.sym(n) for n in ("omega2", "lam", "k2", "kappa", "r"))
    monomials = markov_epsilon_monomials(discretisation)
    degree = max(alpha[0] for alpha, _ in monomials)
    coeffs = [ca.SX(0) for _ in range(degree + 1)]
    for (i, j, l, m, p, q), c in monomials:
        if m % 2:
            raise ValueError("the generalised ε polynomial has an odd power of k")
        coeffs[i] += c * omega2**j * lam**l * k2 ** (m // 2) * kappa**p * r**q
    return ca.Function(
        f"markov_epsilon_polynomial_{discretisation}", [omega2, lam, k2, kappa, r],
        [ca.vertcat(*coeffs)], ["omega2", "lam", "k2", "kappa", "r"], ["coeffs"],
    )
