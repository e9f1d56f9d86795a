r"""Errors in variables: the library's moments freed of Gaussian tracking noise, derived in CasADi.

A row's base quantities u = (v, v', v'') are observed as u + e, e Gaussian with mean 0 and
covariance Σ = σ² S (:mod:`symfall.series.noise`).  For a polynomial P, E P(u + e) = exp(½D) P(u)
with the operator D = Σ_ab Σ_ab ∂²/∂u_a∂u_b (the heat equation's solution at time Σ).  So

    Q = exp(−½D) P = P − ½ D P + ⅛ D² P − …                                    (eiv)

has E Q(u + e) = P(u) exactly: the mean of Q over the rows of noisy data estimates the mean of P
over the noise-free rows without bias (the Wick, or Hermite, correction).  The library's products
θ_i θ_j are quadric×quadric, of degree ≤ 4, so the series stops at D²; the terms θ_j of degree
≤ 2 stop at D.  With Σ = σ² S the corrected Gram matrix is a polynomial in σ²:

    G(σ²) = G₀ − σ² G₁ + σ⁴ G₂,   G₀ = mean θθᵀ,  G₁ = ½ mean D_S(θθᵀ),  G₂ = ⅛ D_S²(θθᵀ),
    m(σ²) = m₀ − σ² m₁,            m₀ = mean θ,    m₁ = ½ D_S θ                (constant).

Everything here is built from :func:`symfall.symbolic.expressions.library_terms` with CasADi's
``hessian``: the operator is never typed in term by term.
"""

from __future__ import annotations

import functools
from typing import Sequence

import casadi as ca
import numpy as np

from .expressions import TERM_NAMES, library_terms

__all__ = ["BASIS", "heat_operator", "noise_free_expectation", "operator_coefficients",
           "constant_terms", "shape_symbols"]


def shape_symbols() -> tuple[ca.SX, ca.SX, ca.SX]:
    """(u = (v, dv, ddv), s, S) as CasADi symbols: S symmetric, its six free entries
    s = (S_vv, S_v dv, S_v ddv, S_dv dv, S_dv ddv, S_ddv ddv)."""
    u = ca.SX.sym("u", 3)
    s = ca.SX.sym("s", 6)
    S = ca.vertcat(ca.horzcat(s[0], s[1], s[2]), ca.horzcat(s[1], s[3], s[4]),
                   ca.horzcat(s[2], s[4], s[5]))
    return u, s, S


def heat_operator(expr: ca.SX, u: ca.SX, S: ca.SX) -> ca.SX:
    """D expr = Σ_ab S_ab ∂²expr/∂u_a∂u_b (CasADi's symbolic Hessian contracted with S)."""
    hess, _ = ca.hessian(expr, u)
    return ca.trace(ca.mtimes(S, hess))


def noise_free_expectation(expr: ca.SX, u: ca.SX, S: ca.SX, degree: int = 4) -> ca.SX:
    """Q = exp(−½D) expr for a polynomial of degree ≤ ``degree`` (module docstring, (eiv))."""
    out, term, factor = expr, expr, 1.0
    for k in range(1, degree // 2 + 1):
        term = heat_operator(term, u, S)
        factor *= -0.5 / k
        out = out + factor * term
    return out


def _products(names: Sequence[str]):
    u, s, S = shape_symbols()
    terms = dict(zip(TERM_NAMES, library_terms(u[0], u[1], u[2])))
    theta = [terms[n] for n in names]
    return u, s, S, theta


#: The basis of a quadratic polynomial in u: the constant, then the nine library terms.
BASIS: tuple[str, ...] = ("1",) + TERM_NAMES


@functools.lru_cache(maxsize=16)
def _operator_function(names: tuple[str, ...]) -> ca.Function:
    """``eiv(u, s) -> [D θθᵀ entries, their gradient, their Hessian]`` (upper triangle, k(k+1)/2
    entries): D_S(θ_iθ_j) is a quadratic polynomial in u, read off at u = 0."""
    u, s, S, theta = _products(names)
    k = len(theta)
    d = ca.vertcat(*[heat_operator(theta[i] * theta[j], u, S)
                     for i in range(k) for j in range(i, k)])
    jac = ca.jacobian(d, u)
    hess = ca.vertcat(*[ca.reshape(ca.hessian(d[r], u)[0], 1, 9) for r in range(d.numel())])
    return ca.Function("eiv_operator", [u, s], [d, jac, hess])


def operator_coefficients(names: Sequence[str], shape: np.ndarray) -> np.ndarray:
    """A with D_S(θ_iθ_j)(u) = Σ_l A[i, j, l] b_l(u) over :data:`BASIS` (k × k × 10): the part
    of G₁ that depends on the data is then ½ A · (1, mean of the nine library terms)."""
    names = tuple(names)
    k = len(names)
    d, jac, hess = (np.asarray(x) for x in _operator_function(names)(np.zeros(3), _s6(shape)))
    index = {b: i for i, b in enumerate(BASIS)}
    linear = {0: "v", 1: "dv", 2: "ddv"}
    square = {(0, 0): "v^2", (1, 1): "dv^2", (2, 2): "ddv^2", (0, 1): "v*dv", (0, 2): "v*ddv",
              (1, 2): "dv*ddv"}
    out = np.zeros((k, k, len(BASIS)))
    r = 0
    for i in range(k):
        for j in range(i, k):
            row = np.zeros(len(BASIS))
            row[0] = d[r, 0]
            for a, name in linear.items():
                row[index[name]] = jac[r, a]
            h = hess[r].reshape(3, 3)
            for (a, b), name in square.items():
                row[index[name]] = 0.5 * h[a, a] if a == b else h[a, b]
            out[i, j] = out[j, i] = row
            r += 1
    return out


@functools.lru_cache(maxsize=16)
def _constants_function(names: tuple[str, ...]) -> ca.Function:
    u, s, S, theta = _products(names)
    k = len(theta)
    d1 = ca.vertcat(*[heat_operator(t, u, S) for t in theta])
    d2 = ca.SX(k, k)
    for i in range(k):
        for j in range(i, k):
            p = theta[i] * theta[j]
            d2[i, j] = d2[j, i] = heat_operator(heat_operator(p, u, S), u, S)
    return ca.Function("eiv_constants", [u, s], [d1, d2])


def _s6(shape: np.ndarray) -> np.ndarray:
    s = np.asarray(shape, dtype=float)
    return np.array([s[0, 0], s[0, 1], s[0, 2], s[1, 1], s[1, 2], s[2, 2]])


def constant_terms(names: Sequence[str], shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m₁, G₂) of the module docstring for the shape S: ½ D_S θ (k) and ⅛ D_S²(θθᵀ) (k×k),
    constants for the quadric library (evaluated at u = 0; :func:`operator_coefficients` has
    the rest)."""
    d1, d2 = _constants_function(tuple(names))(np.zeros(3), _s6(shape))
    return 0.5 * np.asarray(d1).ravel(), 0.125 * np.asarray(d2)
