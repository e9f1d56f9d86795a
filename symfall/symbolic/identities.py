r"""The paper's identities, each checked exactly and with a second, random-point witness.

Every identity compares a form derived symbolically (from :mod:`symfall.symbolic.expressions`
and :mod:`symfall.symbolic.derivations`) with the paper's printed form, typed in here *only* as
the reference it is checked against.  For the consistent discretisation the printed forms are
taken with ω² replaced by ω²/2 (:func:`symfall.symbolic.derivations.effective_omega2`).

How an identity F := lhs − rhs ≡ 0 is checked
--------------------------------------------
1. Exactly: both sides are kept as fractions a/b and c/d
   (:class:`symfall.symbolic.algebra.Frac`: the paper's formulas evaluated on Fracs never
   divide), so lhs ≡ rhs is the polynomial identity a·d ≡ c·b after clearing denominators.
   :func:`symfall.symbolic.algebra.degree_bound` gives its degree
   D, and every Taylor coefficient of a·d and of c·b up to total degree D is computed with CasADi
   derivatives at the origin; the identity holds iff they agree (to 1e-9 relative to the
   largest coefficient).  The denominators b, d must not vanish identically (checked).
2. Witness: lhs and rhs are evaluated at 64 random points of the identity's domain (fixed seed);
   they must agree to 1e-9 relative.

The stationarity region is checked as three factorisations of the Jury conditions of the AR(2)
characteristic polynomial (exactly, as above) plus a witness that the printed region
{ε > 0, 0 < ω² + ελ < 2} is exactly where the spectral radius is below one, at random points.

Every identity has a negative control (:attr:`Identity.wrong`): a deliberately wrong variant of
the printed form (a sign flipped, a factor 2 dropped) which the same check must report as not
holding.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from . import expressions as sym
from .algebra import (Frac, degree_bound, expectation, solve_affine, symbols_of,
                      taylor_coefficients)
from .claims import Identity, RegionWitness
from .derivations import RecursionDerivation, derive, effective_omega2
from .regime_identities import markov_identities
from ..vocabulary import DISCRETISATIONS

__all__ = ["CheckResult", "identities", "check", "check_identities"]

_TOL = 1e-9
_N_WITNESS = 64


@dataclass(frozen=True)
class CheckResult:
    """Outcome of checking one identity (``to_dict`` is the ``--json`` row)."""

    name: str
    label: str
    discretisation: str | None
    holds: bool
    method: str
    exact: bool
    witness: bool
    degree: int
    max_residual_coefficient: float

    def to_dict(self) -> dict:
        return {
            "name": self.name, "label": self.label, "discretisation": self.discretisation,
            "holds": self.holds, "method": self.method, "exact": self.exact,
            "witness": self.witness, "degree": self.degree,
            "max_residual_coefficient": self.max_residual_coefficient,
        }


# --------------------------------------------------------------------------------------------
# The catalogue
# --------------------------------------------------------------------------------------------
def _substitute_affine(expr, unknown, value: Frac) -> Frac:
    """``expr`` (SX, affine in ``unknown``) with ``unknown`` replaced by the Frac ``value``."""
    e0, e1 = solve_affine(expr, unknown, form="parts")
    return e0 + e1 * value


def _reformulation_identities() -> list[Identity]:
    x, v, c, d = (ca.SX.sym(n) for n in ("x", "v", "c", "d"))
    z = sym.zeta(x, v, c, d)
    square = sym.zeta_completed_square(x, v, c, d)
    wrong_square = (x + (v - c)) ** 2 - c**2 - (v - d * c) ** 2 - (d * c) ** 2  # sign flipped
    out = [Identity(
        "completed square of ζ", "new-model1", None, z, square, wrong_square,
        description="x² + 2xv − 2cx − 2c(1−d)v = (x + (v−c))² − c² − (v−dc)² + (dc)²",
    )]
    # (model-equation) divided by β9 ω⁴ is ζ, with ω², c, d the paper's functions of β
    ddv = Frac(ca.SX.sym("ddv"))
    v = Frac(v)
    b9, b6, b3, b1 = (Frac(ca.SX.sym(n)) for n in ("beta9", "beta6", "beta3", "beta1"))
    omega2, cc, dd = sym.reformulation(b9, b6, b3, b1)
    model = sym.model_equation(v, ddv, b9, b6, b3, b1)
    scaled = b9 * omega2**2 * sym.zeta(ddv / omega2, v, cc, dd)
    wrong_omega2 = b6 / b9  # factor 2 dropped in ω² = β6/(2β9)
    wrong = b9 * wrong_omega2**2 * sym.zeta(ddv / wrong_omega2, v, cc, dd)
    out.append(Identity(
        "model-equation = β9 ω⁴ ζ", "new-model1", None, model, scaled, wrong,
        description="β9v''² + β6v''v − β3v'' − β1v = β9ω⁴ζ with ω²=β6/(2β9), c=β3/β6, "
        "1−d=2β1β9/(β3β6)",
    ))
    return out


def _soft_lasso_identities() -> list[Identity]:
    """E ζ = E ξ² − E η² − 2v̄c(1−d) given E v'' = 0, and the k² of (newmainresult)."""
    x, v, c, d, vbar = (ca.SX.sym(n) for n in ("x", "v", "c", "d", "vbar"))
    m20, m11, sigma2 = ca.SX.sym("E_x2"), ca.SX.sym("E_xv"), ca.SX.sym("sigma2")
    # moments of (x, v), x = v''/ω²: E x = 0 (E v'' = 0), E v = v̄, E v² = σ² + v̄²
    moments = {(1, 0): 0, (0, 1): vbar, (2, 0): m20, (1, 1): m11, (0, 2): sigma2 + vbar**2}
    xi, eta = sym.soft_lasso_xi_eta(x, v, vbar)
    e_zeta = expectation(sym.zeta(x, v, c, d), [x, v], moments)
    e_xi2 = expectation(xi * xi, [x, v], moments)
    e_eta2 = expectation(eta * eta, [x, v], moments)
    printed = e_xi2 - e_eta2 - 2 * vbar * c * (1 - d)
    wrong = e_xi2 - e_eta2 - vbar * c * (1 - d)  # factor 2 dropped
    domain = {"sigma2": (0.1, 3.0)}
    out = [Identity(
        "soft-Lasso decomposition", "new-model1 (the E ζ display after it)", None,
        e_zeta, printed, wrong, domain,
        description="E ζ = E ξ² − E η² − 2v̄c(1−d) given E v'' = 0, E v = v̄",
    )]
    # E ζ = 0 fixes E x²; then E ξ² = k² E η² with the printed k²
    m20_solved = solve_affine(e_zeta, m20, form="fraction")
    k2_derived = _substitute_affine(e_xi2, m20, m20_solved) / e_eta2
    k2_printed = sym.k2_expression(Frac(sigma2), vbar, c, d)
    k2_wrong = (Frac(sigma2) - 2 * vbar * c * (1 - d)) / sigma2  # sign flipped
    out.append(Identity(
        "soft matching factor k²", "newmainresult", None, k2_derived, k2_printed, k2_wrong,
        domain, description="E ζ = 0 ⇒ E ξ² = k² σ_η², k² = (σ_η² + 2v̄c(1−d))/σ_η²",
    ))
    return out


_PARAM_DOMAIN = {"eps": (0.05, 2.0), "omega2": (0.05, 1.5), "lam": (0.0, 1.0),
                 "k": (0.2, 2.0), "gamma0": (0.1, 3.0), "var_eta": (0.1, 3.0)}


@dataclass(frozen=True)
class _PrintedTerms:
    """The symbols and shared subexpressions the printed recursion forms are written in."""

    d: RecursionDerivation  # the derivation from the recursion of one discretisation
    e: ca.SX                # ε (dimensionless)
    lam: ca.SX              # λ (per step)
    k: ca.SX                # k (dimensionless)
    vbar: ca.SX             # v̄ (velocity)
    w: ca.SX                # ω² of the printed forms (per step², effective_omega2)
    a: ca.SX                # 1 − ω² − ελ, the printed lag-1 factor (relation0and1)
    g0: ca.SX               # γ(0) (velocity²)
    g1: ca.SX               # γ(1) (velocity²)
    s2: ca.SX               # var(η) (velocity²)


def _printed_terms(discretisation: str) -> _PrintedTerms:
    """The derivation of ``discretisation`` and the terms (ε, λ, k, v̄, ω̃², 1 − ω̃² − ελ, γ's)."""
    d = derive(discretisation)
    s = d.s
    e, lam, k, vbar = s.eps, s.lam, s.k, s.vbar
    w = effective_omega2(s.omega2, discretisation)  # ω² of the printed forms
    a = 1 - w - e * lam
    return _PrintedTerms(d, e, lam, k, vbar, w, a, d.gamma0, d.gamma1, d.var_eta)


def _recursion_form_identities(t: _PrintedTerms) -> list[Identity]:
    """(newmain) and (newmain1) as printed, against the residual built from its two terms."""
    d, e, w, k, vbar, a = t.d, t.e, t.w, t.k, t.vbar, t.a
    s, disc = d.s, d.discretisation
    resid = sym.newmain_residual(s, disc)
    printed = ((1 + e) * s.v_next - 2 * a * s.v_n + (1 - e) * s.v_prev - 2 * (w + e * t.lam) * vbar
               - 2 * w * k * s.eta)
    wrong = printed + 2 * e * s.v_prev  # sign of (1−ε) flipped to (1+ε)
    printed1 = ((1 + e) * (s.v_next - vbar)
                - (2 * a * (s.v_n - vbar) - (1 - e) * (s.v_prev - vbar) + 2 * w * k * s.eta))
    wrong1 = printed1 + 2 * w * k * s.eta - w * k * s.eta  # factor 2 dropped on the noise
    return [Identity(
        "soft-Lasso term + ε·Stokes term", "newmain", disc, resid, printed, wrong,
        _PARAM_DOMAIN, description="(discrete-soft-Lasso) + ε (discrete-newton-stokes) = (newmain)",
    ), Identity(
        "centred form", "newmain1", disc, resid, printed1, wrong1, _PARAM_DOMAIN,
        description="(newmain) rewritten in v − v̄",
    )]


def _moment_identities(t: _PrintedTerms) -> list[Identity]:
    """Unbiasedness (newmain1), the lag-1 covariance (relation0and1) and the variance identity."""
    d, e, w, k, a, g0, g1 = t.d, t.e, t.w, t.k, t.a, t.g0, t.g1
    disc = d.discretisation
    out = [Identity(  # unbiasedness: E v_{n+1} = v̄
        "unbiasedness", "newmain1", disc, d.mean_next, t.vbar, -t.vbar, _PARAM_DOMAIN,
        description="E v_{n+1} = v̄ given E v_n = E v_{n−1} = v̄, E η = 0 (the step is affine)",
    )]
    # covariance equation (1+ε)γ(1) = 2aγ(0) − (1−ε)γ(1), solved for γ(1) on both sides
    cov_printed = solve_affine((1 + e) * g1 - (2 * a * g0 - (1 - e) * g1), g1, form="fraction")
    cov_wrong = solve_affine((1 + e) * g1 - (2 * a * g0 + (1 - e) * g1), g1,  # sign flipped
                             form="fraction")
    out.append(Identity(
        "lag-1 covariance equation", "relation0and1 (the display before it)", disc,
        d.gamma1_solved, cov_printed, cov_wrong,
        _PARAM_DOMAIN, description="Cov(v_n − v̄, newmain1): (1+ε)γ(1) = 2(1−ω²−ελ)γ(0) − (1−ε)γ(1)",
    ))
    out.append(Identity(
        "lag-1 covariance", "relation0and1", disc, d.gamma1_solved, a * g0,
        (1 - 2 * w - e * t.lam) * g0, _PARAM_DOMAIN,
        description="γ(1) = (1 − ω² − ελ) γ(0)",
    ))
    # variance identity εγ(0) = a²εγ(0) + ω⁴k²var(η), solved for γ(0) on both sides
    var_printed = solve_affine(e * g0 - (a**2 * e * g0 + w**2 * k**2 * t.s2), g0, form="fraction")
    var_wrong = solve_affine(e * g0 - (a**2 * e * g0 + 2 * w**2 * k**2 * t.s2), g0,  # factor 2 more
                             form="fraction")
    out.append(Identity(
        "variance identity", "epsilonequation (the display before it)", disc,
        d.gamma0_solved, var_printed, var_wrong,
        _PARAM_DOMAIN, description="εγ(0) = (1−ω²−ελ)² εγ(0) + ω⁴k² var(η)",
    ))
    return out


def _epsilon_identity(t: _PrintedTerms) -> Identity:
    """(epsilonequation): γ(0) = var(η)  <=>  (2−ω²−ελ)(ω²+ελ)ε = ω⁴k²."""
    e, w, lam = t.e, t.w, t.lam
    printed_ratio = Frac(w**2 * t.k**2) / ((2 - w - e * lam) * (w + e * lam) * e)
    wrong_ratio = Frac(w**2 * t.k**2) / ((2 + w - e * lam) * (w + e * lam) * e)  # sign flipped
    return Identity(
        "ε equation", "epsilonequation", t.d.discretisation, t.d.variance_ratio, printed_ratio,
        wrong_ratio, _PARAM_DOMAIN,
        description="γ(0)/var(η) = ω⁴k² / ((2−ω²−ελ)(ω²+ελ)ε), so γ(0) = var(η) iff "
        "(2−ω²−ελ)(ω²+ελ)ε = ω⁴k²",
    )


def _stationarity_identity(t: _PrintedTerms) -> Identity:
    """Stationarity: the Jury conditions of z² − φ1 z − φ2 factorised in the paper's terms."""
    d, e, w, lam = t.d, t.e, t.w, t.lam
    jury_lhs = [d.char_at_1 * (1 + e), d.char_at_minus1 * (1 + e), (1 - d.phi2**2) * (1 + e) ** 2]
    jury_rhs = [2 * (w + e * lam), 2 * (2 - w - e * lam), 4 * e]
    jury_wrong = [2 * (w + e * lam), 2 * (1 - w - e * lam), 4 * e]  # factor 2 dropped
    return Identity(
        "stationarity region", "newmain (AR(2) characteristic polynomial)", d.discretisation,
        jury_lhs, jury_rhs, jury_wrong, {"eps": (-0.5, 2.0), **{kk: vv for kk, vv in
                                         _PARAM_DOMAIN.items() if kk != "eps"}},
        description="(1+ε)p(1) = 2(ω²+ελ), (1+ε)p(−1) = 2(2−ω²−ελ), (1+ε)²(1−φ2²) = 4ε: "
        "stationary iff ε > 0 and 0 < ω²+ελ < 2",
        region=RegionWitness(d.discretisation),
    )


def _recursion_identities(discretisation: str) -> list[Identity]:
    """The recursion's identities for one discretisation, in the paper's order (newmain …)."""
    t = _printed_terms(discretisation)
    return [*_recursion_form_identities(t), *_moment_identities(t), _epsilon_identity(t),
            _stationarity_identity(t)]


@functools.lru_cache(maxsize=None)
def identities(discretisations: Sequence[str] = DISCRETISATIONS) -> tuple[Identity, ...]:
    """The catalogue: reformulation and soft-Lasso identities, then the recursion's per
    discretisation, then the regime-switching model's (:mod:`symfall.symbolic.regime_identities`,
    beyond the paper)."""
    out = _reformulation_identities() + _soft_lasso_identities()
    for disc in discretisations:
        out += _recursion_identities(disc)
    for disc in discretisations:  # the regime-switching model (beyond the paper, docs/paper.md §7)
        out += markov_identities(disc)
    return tuple(out)


# --------------------------------------------------------------------------------------------
# Checking
# --------------------------------------------------------------------------------------------
def _fracs(side) -> list[Frac]:
    items = side if isinstance(side, (list, tuple)) else [side]
    return [Frac.of(item) for item in items]


def _cleared(identity: Identity) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """(a·d, c·b, lhs, rhs) stacked over the identity's entries: a/b ≡ c/d iff a·d ≡ c·b."""
    lhs, rhs = _fracs(identity.lhs), _fracs(identity.rhs)
    if len(lhs) != len(rhs):
        raise ValueError("both sides of an identity must have the same number of entries")
    ad = ca.vertcat(*[l.num * r.den for l, r in zip(lhs, rhs)])
    cb = ca.vertcat(*[r.num * l.den for l, r in zip(lhs, rhs)])
    dens = ca.vertcat(*[l.den for l in lhs], *[r.den for r in rhs])
    values = ca.vertcat(*[l.value() for l in lhs], *[r.value() for r in rhs])
    return ad, cb, dens, values


def _exact(ad, cb, variables) -> tuple[bool, int, float]:
    degree = max(degree_bound(e, variables)[0] for e in (*ca.vertsplit(ad), *ca.vertsplit(cb)))
    coefficients = taylor_coefficients(ca.vertcat(ad, cb), variables, degree)
    m = ad.numel()
    worst = 0.0
    for i in range(m):
        left, right = coefficients[i].coefficients, coefficients[m + i].coefficients
        scale = max(1.0, max(abs(c) for c in left.values()), max(abs(c) for c in right.values()))
        diff = max(abs(left[alpha] - right[alpha]) for alpha in left)
        worst = max(worst, diff / scale)
    return worst <= _TOL, degree, worst


def _witness(identity: Identity, dens, values, variables, seed: int) -> tuple[bool, bool]:
    """(sides agree at random points, denominators not identically zero)."""
    rng = np.random.default_rng(seed)
    f = ca.Function("witness", [ca.vertcat(*variables)], [dens, values])
    lows = np.array([identity.domain.get(v.name(), (-2.0, 2.0))[0] for v in variables])
    highs = np.array([identity.domain.get(v.name(), (-2.0, 2.0))[1] for v in variables])
    n = values.numel() // 2
    agree, nonzero_den = True, False
    for _ in range(_N_WITNESS):
        point = rng.uniform(lows, highs)
        den, val = (np.asarray(x).ravel() for x in f(point))
        if np.any(den == 0) or not np.all(np.isfinite(val)):
            continue
        nonzero_den = True
        lhs, rhs = val[:n], val[n:]
        if np.any(np.abs(lhs - rhs) > 1e-9 * np.maximum(1.0, np.abs(lhs) + np.abs(rhs))):
            agree = False
    return agree, nonzero_den


def check(identity: Identity, seed: int = 0) -> CheckResult:
    """Check one identity exactly (cleared denominators, Taylor coefficients) and by witness."""
    ad, cb, dens, values = _cleared(identity)
    variables = symbols_of(ca.vertcat(ad, cb, values))
    exact, degree, worst = _exact(ad, cb, variables)
    agree, nonzero_den = _witness(identity, dens, values, variables, seed)
    exact = exact and nonzero_den
    witness = agree
    method = (f"cleared denominators; Taylor coefficients to degree {degree} in "
              f"{len(variables)} variables at the origin "
              f"{'all agree' if exact else 'differ'}; {_N_WITNESS} random points "
              f"{'agree' if agree else 'disagree'}")
    if identity.region is not None:
        region_ok, region_msg = identity.region.holds(seed)
        witness = witness and region_ok
        method = (f"Jury conditions factorised exactly (cleared denominators, Taylor coefficients "
                  f"to degree {degree} at the origin); {region_msg}")
    if not exact:
        method += f" [largest coefficient mismatch {worst:.3g}]"
    if not nonzero_den:
        method += " [a denominator vanishes identically]"
    return CheckResult(identity.name, identity.label, identity.discretisation,
                       bool(exact and witness), method, bool(exact), bool(witness), degree, worst)


def check_identities(discretisations: Sequence[str] = DISCRETISATIONS,
                     negative: bool = False) -> list[CheckResult]:
    """Check the whole catalogue (``negative=True``: the negative controls instead).

    Every check is deterministic (exact coefficients, witnesses at a fixed seed) and a row is
    the same object in every catalogue that holds it, so each row's result is computed once per
    process (keyed by name, discretisation and ``negative``) and reused.
    """
    out = []
    for identity in identities(tuple(discretisations)):
        key = (identity.name, identity.discretisation, bool(negative))
        if key not in _RESULTS:
            _RESULTS[key] = check(identity.negative() if negative else identity)
        out.append(_RESULTS[key])
    return out


_RESULTS: dict[tuple, CheckResult] = {}
