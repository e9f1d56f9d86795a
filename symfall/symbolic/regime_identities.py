r"""The regime-switching model's identities (beyond the paper), each with a negative twin.

Each row compares a form derived from the recursion with the chain's drive
(:mod:`symfall.symbolic.regime_drive`) with a closed form typed in here only as the reference it is checked
against (derived by hand in the module docstring of :mod:`symfall.symbolic.regime_drive`; ω² reads
ω²/2 for the consistent discretisation).  The check is the catalogue's
(:func:`symfall.symbolic.identities.check`: cleared denominators, every Taylor coefficient, random
witnesses).  The last row checks that κ = 0 reduces each derived quantity to the paper's, derived
from the same recursion by :func:`symfall.symbolic.derivations.derive`.

Symbols: ε, ω², λ, k, κ, r (dimensionless but ω² per step², λ per step), σ_η² = ``var_eta``
(velocity²), a = 1 − ω² − ελ, D = (1 + ε) − 2κa + (1 − ε)κ².
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .algebra import Frac
from .derivations import derive, effective_omega2
from .claims import Identity
from .regime_drive import MarkovDerivation, derive_markov, lag_relations

__all__ = ["markov_identities"]

_DOMAIN = {"eps": (0.05, 2.0), "omega2": (0.05, 1.5), "lam": (0.0, 1.0), "k": (0.2, 2.0),
           "kappa": (-0.9, 0.95), "r": (0.0, 1.0), "var_eta": (0.1, 3.0), "g": (-1.0, 1.0),
           "gamma0": (0.1, 3.0), "gamma1": (-1.0, 1.0), "gamma2": (-1.0, 1.0)}


@dataclass(frozen=True)
class _Terms:
    """The derivation and the closed forms' building blocks for one discretisation."""

    d: MarkovDerivation
    e: ca.SX      # ε
    w: ca.SX      # ω² of the printed forms (effective_omega2)
    k: ca.SX      # k
    kappa: ca.SX  # κ
    r: ca.SX      # r
    s2: ca.SX     # σ_η²
    a: ca.SX      # 1 − ω² − ελ
    big_d: ca.SX  # D = (1 + ε) − 2κa + (1 − ε)κ²


def _terms(discretisation: str) -> _Terms:
    d = derive_markov(discretisation)
    s = d.s
    w = effective_omega2(s.omega2, discretisation)
    a = 1 - w - s.eps * s.lam
    big_d = (1 + s.eps) - 2 * d.kappa * a + (1 - s.eps) * d.kappa**2
    return _Terms(d, s.eps, w, s.k, d.kappa, d.r, d.var_eta, a, big_d)


def _one_minus_a2_eps(t: _Terms):
    """−8 ε (1 − a²): the (γ(0), γ(1)) block's determinant, a factor of every det M_i."""
    return -8 * t.e * (1 - t.a**2)


def _g_ref(t: _Terms, sign_d: float = -1.0) -> list:
    """Cramer's numerator and denominator of g = E x_n η_n = 2κω²k r σ_η² / D, with the common
    factor −8ε(1 − a²) (``sign_d`` = +1: the twin's D with +2κa)."""
    big_d = (1 + t.e) + sign_d * 2 * t.kappa * t.a + (1 - t.e) * t.kappa**2
    f = _one_minus_a2_eps(t)
    return [f * 2 * t.kappa * t.w * t.k * t.r * t.s2, f * big_d]


def _burst_term(t: _Terms, two: float = 2.0):
    """2κ r (a(1 + ε) − (1 − ε)κ): the chain's share in the variance (``two`` = 1: the twin)."""
    return two * t.kappa * t.r * (t.a * (1 + t.e) - (1 - t.e) * t.kappa)


def _gamma0_ref(t: _Terms, two: float = 2.0) -> list:
    """Cramer's numerator and denominator of γ(0) = ω⁴k²σ_η² [D + 2κr(a(1+ε) − (1−ε)κ)] /
    (ε (1 − a²) D): −8ω⁴k²σ_η² [D + …] and −8ε(1 − a²)D."""
    return [-8 * t.w**2 * t.k**2 * t.s2 * (t.big_d + _burst_term(t, two)),
            _one_minus_a2_eps(t) * t.big_d]


def _epsilon_ref(t: _Terms, sign: float = 1.0):
    """8 [ε(1 − a²)D − ω⁴k²(D + 2κr(a(1+ε) − (1−ε)κ))] (``sign`` = −1: the twin)."""
    return 8 * (t.e * (1 - t.a**2) * t.big_d - t.w**2 * t.k**2 * (t.big_d + sign * _burst_term(t)))


def _at_kappa0(t: _Terms, value):
    return ca.substitute(value, t.kappa, 0)


def _kappa0_row(t: _Terms) -> Identity:
    """κ = 0: g = 0, γ(1) = aγ(0) and γ(0) are the paper's, the ε polynomial is (1 + ε) times it.

    The paper's side is :func:`~symfall.symbolic.derivations.derive` of the same recursion: its
    γ(0) = −g0/g1 and γ(1) = α γ(0)/c1 (relation0and1).  At κ = 0 Cramer's det M_i carry the
    factor −(1 + ε) (det M = −8ε(1 − a²)(1 + ε)), so the rows compare the cleared forms.
    """
    d, iid = t.d, derive(t.d.discretisation)
    s = d.s
    old = ca.vertcat(iid.s.eps, iid.s.omega2, iid.s.lam, iid.s.k, iid.s.vbar, iid.var_eta)
    new = ca.vertcat(s.eps, s.omega2, s.lam, s.k, s.vbar, d.var_eta)

    def mine(expr):  # the paper's derivation in this derivation's symbols
        return ca.substitute(expr, old, new)

    num_iid, den_iid = mine(iid.gamma0_solved.num), mine(iid.gamma0_solved.den)
    alpha = mine(ca.jacobian(iid.gamma1_solved.num, iid.gamma0))  # γ(1) = α γ(0) / c1
    c1 = mine(iid.gamma1_solved.den)
    p_iid = ca.substitute(mine(iid.variance_equation), ca.vertcat(iid.gamma0, d.var_eta, s.vbar),
                          ca.vertcat(1, 1, 0))
    lhs = [_at_kappa0(t, d.g_solved.num), _at_kappa0(t, d.gamma1_solved.num) * c1,
           _at_kappa0(t, d.gamma0_solved.num), _at_kappa0(t, d.gamma0_solved.den),
           _at_kappa0(t, d.epsilon_equation)]
    one = -(1 + t.e)
    rhs = [ca.SX(0), one * alpha * num_iid, one * num_iid, one * den_iid, (1 + t.e) * p_iid]
    wrong = rhs[:4] + [p_iid]  # the factor 1 + ε dropped
    return Identity(
        "markov: κ = 0 is the paper's model", "relation0and1, epsilonequation (κ = 0)",
        d.discretisation, lhs, rhs, wrong, _DOMAIN,
        description="at κ = 0: E x_n η_n = 0, γ(1) and γ(0) are the paper's, and the generalised "
        "ε polynomial is (1 + ε) times the paper's",
    )


def _moment_rows(t: _Terms) -> list[Identity]:
    d, vbar = t.d, t.d.s.vbar
    return [Identity(
        "markov: unbiasedness", "newmain1 (chain drive)", d.discretisation, d.mean_next, vbar,
        -vbar, _DOMAIN, description="E v_{n+1} = v̄ given E c = E e = 0",
    ), Identity(
        "markov: drive–state covariance", "beyond the paper", d.discretisation,
        [d.g_solved.num, d.g_solved.den], _g_ref(t), _g_ref(t, +1.0), _DOMAIN,
        description="E x_n η_n = 2κω²k r σ_η² / D, D = (1+ε) − 2κa + (1−ε)κ² (Lyapunov, Cramer)",
    ), Identity(
        "markov: lag-1 relation", "relation0and1 (generalised)", d.discretisation,
        d.gamma1_relation, t.a * d.gamma0 + t.w * t.k * d.g, t.a * d.gamma0 - t.w * t.k * d.g,
        _DOMAIN, description="γ(1) = (1 − ω² − ελ) γ(0) + ω² k E[x_n η_n]",
    ), Identity(
        "markov: variance", "epsilonequation (generalised, the display before it)",
        d.discretisation, [d.gamma0_solved.num, d.gamma0_solved.den], _gamma0_ref(t),
        _gamma0_ref(t, 1.0), _DOMAIN,
        description="ε(1 − a²)γ(0) = ω⁴k²σ_η² [1 + 2κr(a(1+ε) − (1−ε)κ)/D]",
    )]


def _lag_row(t: _Terms) -> Identity:
    derived, gammas, g = lag_relations(t.d.discretisation, (2, 3))

    def printed(j, power):
        return Frac(2 * t.a * gammas[j - 1] - (1 - t.e) * gammas[j - 2]
                    + 2 * t.w * t.k * t.kappa**power * g, 1 + t.e)

    return Identity(
        "markov: lag-j relation", "beyond the paper (j = 2, 3)", t.d.discretisation, derived,
        [printed(2, 1), printed(3, 2)], [printed(2, 2), printed(3, 3)], _DOMAIN,
        description="(1+ε)γ(j) = 2aγ(j−1) − (1−ε)γ(j−2) + 2ω²k κ^{j−1} E[x_n η_n]",
    )


def _epsilon_row(t: _Terms) -> Identity:
    return Identity(
        "markov: ε equation", "epsilonequation (generalised)", t.d.discretisation,
        t.d.epsilon_equation, _epsilon_ref(t), _epsilon_ref(t, -1.0), _DOMAIN,
        description="γ(0) = σ_η² iff ε(1−a²)D − ω⁴k²[D + 2κr(a(1+ε) − (1−ε)κ)] = 0 (times 8)",
    )


def markov_identities(discretisation: str) -> list[Identity]:
    """The regime-switching rows for one discretisation, in the order of the derivation."""
    t = _terms(discretisation)
    return [*_moment_rows(t), _lag_row(t), _epsilon_row(t), _kappa0_row(t)]
