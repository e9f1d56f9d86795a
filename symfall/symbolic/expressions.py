r"""Every expression of the paper, written once, as CasADi SX.

This module is the single place where the paper's formulas are typed in.  Everything numeric in
symfall (the library matrix of the fit, the reformulation, the ε equation, the generated C step,
the identity checks) is built from these expressions.

Units.  Time is measured in samples (the time step is one sample, as in the paper's recursions), so
``v`` is a velocity [length/time], ``v' = dv`` is in velocity per step and ``v'' = ddv`` in velocity
per step².  ω² and λ are per step (ω² per step², λ per step).  ε, k, c·(1−d)/v̄ are dimensionless.

Contents
--------
* The nine-term quadric ADE library (model-equation), in the paper's order.
* The compressed four-term model (model-equation) and its completed-square reformulation ζ
  (new-model1) with ω² = β6/(2β9), c = β3/β6, 1−d = 2β1β9/(β3β6).
* The soft-Lasso quantities ξ, η (newmainresult) and k² = (σ_η² + 2v̄c(1−d))/σ_η².
* The discrete soft-Lasso term (discrete-soft-Lasso), the discrete Stokes term
  (discrete-newton-stokes), their combination (newmain) and the solved one-step recursion.

The paper's numbering mismatch (docs/paper.md §1).  The paper's library lists
{v, v', v'', vv', vv'', v'v'', v², v'², v''²} as β1…β9, so β6 is v'v''.  Its compressed model
β9 v''² + β6 v''v − β3 v'' − β1 v = 0 however uses "β6" for the v·v'' term (β5 in its own list).
symfall numbers the library as listed and maps the four surviving terms explicitly:

==========  =============  ====================================
term name   paper's label  sign in (model-equation)
==========  =============  ====================================
``ddv^2``   β9             +β9 v''²
``v*ddv``   "β6"           +β6 v''v
``ddv``     "β3"           −β3 v''
``v``       "β1"           −β1 v
==========  =============  ====================================

so a fitted coefficient vector b (keyed by term name) gives β9 = b[ddv^2], β6 = b[v*ddv],
β3 = −b[ddv], β1 = −b[v] (:func:`paper_betas`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Mapping

import casadi as ca
import numpy as np

from .algebra import solve_affine
from ..vocabulary import DISCRETISATIONS

__all__ = [
    "TERM_NAMES",
    "PAPER_TERMS",
    "PAPER_TERM_SIGNS",
    "library_terms",
    "library_function",
    "evaluate_library",
    "paper_betas",
    "model_equation",
    "reformulation",
    "reformulation_function",
    "zeta",
    "zeta_completed_square",
    "soft_lasso_xi_eta",
    "k2_expression",
    "RecursionSymbols",
    "recursion_symbols",
    "soft_lasso_term",
    "stokes_term",
    "newmain_residual",
    "newmain_printed",
    "newmain1_printed",
    "recursion_step",
    "ar2_coefficients",
    "ar2_coefficients_function",
]

#: The nine quadric terms of the ADE library, in the paper's order β1 … β9.
TERM_NAMES: tuple[str, ...] = ("v", "dv", "ddv", "v*dv", "v*ddv", "dv*ddv", "v^2", "dv^2", "ddv^2")

#: The paper's four-term labels (model-equation) mapped to symfall's term names (docs/paper.md §1).
PAPER_TERMS: dict[str, str] = {"beta9": "ddv^2", "beta6": "v*ddv", "beta3": "ddv", "beta1": "v"}

#: Sign with which each paper label enters (model-equation): β9 v''² + β6 v''v − β3 v'' − β1 v.
PAPER_TERM_SIGNS: dict[str, float] = {"beta9": 1.0, "beta6": 1.0, "beta3": -1.0, "beta1": -1.0}


# --------------------------------------------------------------------------------------------
# The ADE library
# --------------------------------------------------------------------------------------------
def library_terms(v, dv, ddv) -> list:
    """The nine quadric terms [v, v', v'', v v', v v'', v' v'', v², v'², v''²] (paper's order).

    Works on CasADi symbols and on numbers alike.  ``dv`` is v' (velocity per step), ``ddv`` is
    v'' (velocity per step²).
    """
    return [v, dv, ddv, v * dv, v * ddv, dv * ddv, v * v, dv * dv, ddv * ddv]


@functools.lru_cache(maxsize=None)
def library_function() -> ca.Function:
    """CasADi Function ``ade_library(v, dv, ddv) -> theta`` (9×1) of the nine library terms."""
    v, dv, ddv = ca.SX.sym("v"), ca.SX.sym("dv"), ca.SX.sym("ddv")
    return ca.Function(
        "ade_library", [v, dv, ddv], [ca.vertcat(*library_terms(v, dv, ddv))],
        ["v", "dv", "ddv"], ["theta"],
    )


@functools.lru_cache(maxsize=16)
def _mapped_library(n: int) -> ca.Function:
    return library_function().map(n)


def evaluate_library(v, dv, ddv) -> np.ndarray:
    """The library matrix Θ (n × 9, columns in :data:`TERM_NAMES` order) on sample arrays.

    One CasADi Function mapped over the n samples (no Python loop per sample).
    """
    v = np.ascontiguousarray(v, dtype=float).ravel()
    dv = np.ascontiguousarray(dv, dtype=float).ravel()
    ddv = np.ascontiguousarray(ddv, dtype=float).ravel()
    if not (v.shape == dv.shape == ddv.shape):
        raise ValueError(f"v, dv, ddv must have the same length, got {v.size}, {dv.size}, {ddv.size}")
    n = v.size
    if n == 0:
        return np.zeros((0, len(TERM_NAMES)))
    out = _mapped_library(n)(v[None, :], dv[None, :], ddv[None, :])
    return np.asarray(out).T.copy()


# --------------------------------------------------------------------------------------------
# The compressed model and its reformulation
# --------------------------------------------------------------------------------------------
def paper_betas(coefficients: Mapping[str, float]) -> dict[str, float]:
    """The paper's (β9, β6, β3, β1) from fitted coefficients keyed by term name (docs/paper.md §1).

    ``coefficients`` holds the coefficient b_j of each library term in Σ b_j θ_j = 0, so
    β9 = b[ddv^2], β6 = b[v*ddv], β3 = −b[ddv], β1 = −b[v].
    """
    return {
        label: PAPER_TERM_SIGNS[label] * float(coefficients.get(term, 0.0))
        for label, term in PAPER_TERMS.items()
    }


def model_equation(v, ddv, beta9, beta6, beta3, beta1):
    """Left side of (model-equation): β9 v''² + β6 v''v − β3 v'' − β1 v."""
    return beta9 * ddv**2 + beta6 * ddv * v - beta3 * ddv - beta1 * v


def reformulation(beta9, beta6, beta3, beta1):
    """(ω², c, d) of (new-model1): ω² = β6/(2β9), c = β3/β6, 1−d = 2β1β9/(β3β6).

    ω² is per step², c has the units of v, d is dimensionless.
    """
    omega2 = beta6 / (2 * beta9)
    c = beta3 / beta6
    one_minus_d = 2 * beta1 * beta9 / (beta3 * beta6)
    return omega2, c, 1 - one_minus_d


@functools.lru_cache(maxsize=None)
def reformulation_function() -> ca.Function:
    """CasADi Function ``(beta9, beta6, beta3, beta1) -> (omega2, c, d)`` of (new-model1)."""
    b = [ca.SX.sym(n) for n in ("beta9", "beta6", "beta3", "beta1")]
    return ca.Function(
        "reformulation", b, list(reformulation(*b)),
        ["beta9", "beta6", "beta3", "beta1"], ["omega2", "c", "d"],
    )


def zeta(x, v, c, d):
    """ζ of (new-model1), first line: x² + 2xv − 2cx − 2c(1−d)v, with x = v''/ω².

    It is (model-equation) divided by β9 ω⁴.
    """
    return x**2 + 2 * x * v - 2 * c * x - 2 * c * (1 - d) * v


def zeta_completed_square(x, v, c, d):
    """ζ of (new-model1), second line: (x + (v − c))² − c² − (v − dc)² + (dc)²."""
    return (x + (v - c)) ** 2 - c**2 - (v - d * c) ** 2 + (d * c) ** 2


def soft_lasso_xi_eta(x, v, vbar):
    """ξ = v''/ω² + (v − v̄) and η = v − v̄ of (newmainresult); ``x`` is v''/ω²."""
    return x + (v - vbar), v - vbar


def k2_expression(sigma2, vbar, c, d):
    """k² = (σ_η² + 2v̄c(1−d)) / σ_η², the squared soft-matching factor of (newmainresult)."""
    return (sigma2 + 2 * vbar * c * (1 - d)) / sigma2


# --------------------------------------------------------------------------------------------
# The recursion
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RecursionSymbols:
    """Symbols of the recursion: states v_{n−1}, v_n, v_{n+1}, noise η_n, parameters.

    Parameters: ε (dimensionless), ω² (per step²), λ (per step), v̄ (velocity), k (dimensionless).
    """

    v_prev: ca.SX
    v_n: ca.SX
    v_next: ca.SX
    eta: ca.SX
    eps: ca.SX
    omega2: ca.SX
    lam: ca.SX
    vbar: ca.SX
    k: ca.SX

    @property
    def params(self) -> list:
        """The parameter symbols in the order (ε, ω², λ, v̄, k)."""
        return [self.eps, self.omega2, self.lam, self.vbar, self.k]


def recursion_symbols() -> RecursionSymbols:
    """Fresh SX symbols for the recursion."""
    names = ("v_prev", "v_n", "v_next", "eta", "eps", "omega2", "lam", "vbar", "k")
    return RecursionSymbols(*(ca.SX.sym(n) for n in names))


def _check_discretisation(discretisation: str) -> None:
    if discretisation not in DISCRETISATIONS:
        raise ValueError(
            f"unknown discretisation {discretisation!r}; choose one of {', '.join(DISCRETISATIONS)}"
        )


def soft_lasso_term(s: RecursionSymbols, discretisation: str = "paper"):
    r"""Residual of (discrete-soft-Lasso), "@" read as equality with noise η_n.

    ``paper`` (as printed): v_{n+1} − 2v_n + v_{n−1} + 2ω²(v_n − v̄) − 2ω²kη_n.

    ``consistent``: the plain second difference v_{n+1} − 2v_n + v_{n−1} ≈ v'' of a unit step
    turns v''/ω² + (v − v̄) = kη into v_{n+1} − 2v_n + v_{n−1} + ω²(v_n − v̄) − ω²kη_n (ω² in place
    of the printed 2ω² on both sides; docs/paper.md §3).
    """
    _check_discretisation(discretisation)
    w = 2 * s.omega2 if discretisation == "paper" else s.omega2
    return s.v_next - 2 * s.v_n + s.v_prev + w * (s.v_n - s.vbar) - w * s.k * s.eta


def stokes_term(s: RecursionSymbols):
    """Residual of (discrete-newton-stokes): v_{n+1} − v_{n−1} + 2λ(v_n − v̄)."""
    return s.v_next - s.v_prev + 2 * s.lam * (s.v_n - s.vbar)


def newmain_residual(s: RecursionSymbols, discretisation: str = "paper"):
    """(newmain) as built: the soft-Lasso term plus ε times the Stokes term (= 0)."""
    return soft_lasso_term(s, discretisation) + s.eps * stokes_term(s)


def newmain_printed(s: RecursionSymbols):
    """(newmain) exactly as printed (left side minus right side), paper discretisation.

    (1+ε)v_{n+1} − 2(1−ω²−ελ)v_n + (1−ε)v_{n−1} − 2(ω²+ελ)v̄ − 2ω²kη_n.
    """
    e, w, lam = s.eps, s.omega2, s.lam
    return ((1 + e) * s.v_next - 2 * (1 - w - e * lam) * s.v_n + (1 - e) * s.v_prev
            - 2 * (w + e * lam) * s.vbar - 2 * w * s.k * s.eta)


def newmain1_printed(s: RecursionSymbols):
    """(newmain1) exactly as printed (left side minus right side), paper discretisation.

    (1+ε)(v_{n+1} − v̄) − [2(1−ω²−ελ)(v_n − v̄) − (1−ε)(v_{n−1} − v̄) + 2ω²kη_n].
    """
    e, w, lam, vb = s.eps, s.omega2, s.lam, s.vbar
    return ((1 + e) * (s.v_next - vb)
            - (2 * (1 - w - e * lam) * (s.v_n - vb) - (1 - e) * (s.v_prev - vb) + 2 * w * s.k * s.eta))


def recursion_step(s: RecursionSymbols, discretisation: str = "paper"):
    """v_{n+1} as a function of (v_{n−1}, v_n, η_n), solved from (newmain).

    The residual is affine in v_{n+1}; the solve is done symbolically
    (:func:`symfall.symbolic.algebra.solve_affine`): v_{n+1} = −R|_{v_{n+1}=0} / (∂R/∂v_{n+1}).
    """
    return solve_affine(newmain_residual(s, discretisation), s.v_next)


def ar2_coefficients(s: RecursionSymbols, discretisation: str = "paper"):
    """(φ1, φ2, ψ, μ) with v_{n+1} = μ + φ1 v_n + φ2 v_{n−1} + ψ η_n, from the solved step.

    Derived by differentiation of :func:`recursion_step`, not typed in; the step is affine in
    (v_{n−1}, v_n, η_n), so these four numbers (functions of ε, ω², λ, v̄, k) are the whole step.
    This is what the simulator precomputes once per parameter set.
    """
    step = recursion_step(s, discretisation)
    phi1 = ca.jacobian(step, s.v_n)
    phi2 = ca.jacobian(step, s.v_prev)
    psi = ca.jacobian(step, s.eta)
    mu = ca.substitute(step, ca.vertcat(s.v_prev, s.v_n, s.eta), ca.SX.zeros(3))
    return phi1, phi2, psi, mu


@functools.lru_cache(maxsize=None)
def ar2_coefficients_function(discretisation: str = "paper") -> ca.Function:
    """CasADi Function ``(eps, omega2, lam, vbar, k) -> (phi1, phi2, psi, mu)``."""
    s = recursion_symbols()
    return ca.Function(
        f"ar2_coefficients_{discretisation}", s.params, list(ar2_coefficients(s, discretisation)),
        ["eps", "omega2", "lam", "vbar", "k"], ["phi1", "phi2", "psi", "mu"],
    )


@functools.lru_cache(maxsize=None)
def step_function(discretisation: str = "paper") -> ca.Function:
    """CasADi Function ``(v_prev, v_n, eta, eps, omega2, lam, vbar, k) -> v_next`` (newmain)."""
    s = recursion_symbols()
    return ca.Function(
        f"soft_lasso_step_{discretisation}", [s.v_prev, s.v_n, s.eta, *s.params],
        [recursion_step(s, discretisation)],
        ["v_prev", "v_n", "eta", "eps", "omega2", "lam", "vbar", "k"], ["v_next"],
    )


__all__ += ["step_function"]

