r"""The CasADi expressions of the velocity distributions, written once, and their numerics.

The paper (Section 3.1) prints the cdfs of its three families and their moments; they are typed in
here once, as CasADi SX expressions of the velocity v and the family's parameters
(:func:`family_expressions`), and the two-part superposition F = w F_1 + (1 − w) F_2 is built from
them by substitution (:func:`superposition_expressions`).  The pdf is the CasADi derivative ∂F/∂v
of the cdf (the paper prints only the cdfs).  :class:`ExpressionNumerics` evaluates cdf, pdf, mean
and variance of a distribution object from those expressions, as CasADi Functions mapped over
numpy arrays: the single families and the superposition share it (docs/paper.md §4).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import ClassVar, Sequence

import casadi as ca
import numpy as np

from ..errors import SymfallError
from ..vocabulary import FAMILIES

__all__ = [
    "PARAM_NAMES",
    "check_family",
    "DistributionExpressions",
    "FamilyExpressions",
    "SuperpositionExpressions",
    "family_expressions",
    "superposition_expressions",
    "evaluate_density",
    "evaluate_moments",
    "ExpressionNumerics",
]

#: Parameter names of each family, in the order the CasADi expressions take them.
PARAM_NAMES: dict[str, tuple[str, ...]] = {
    "uniform": ("a", "b"),
    "wigner": ("a", "b"),
    "triangular": ("a", "mode", "b"),
}


def check_family(family: str) -> str:
    """``family`` itself when it is one of :data:`~symfall.vocabulary.FAMILIES`, else an error."""
    if family not in FAMILIES:
        raise SymfallError(f"unknown distribution family {family!r}; choose one of {', '.join(FAMILIES)}")
    return family


@dataclass(frozen=True)
class DistributionExpressions:
    """CasADi SX expressions of one distribution: cdf, pdf = ∂cdf/∂v, mean and variance.

    ``v`` is the velocity symbol and ``params`` the parameter symbols: for a single family in
    :data:`PARAM_NAMES` order; for a two-part superposition F = w F_1 + (1 − w) F_2 (F_{u2},
    F_{W2}, F_{t2}) (w, first part's parameters…, second part's parameters…), with mean
    w m_1 + (1 − w) m_2 and, by the law of total variance,
    w (σ_1² + m_1²) + (1 − w)(σ_2² + m_2²) − mean² = w σ_1² + (1 − w) σ_2² + w (1 − w)(m_1 − m_2)²
    (the last form is the one evaluated: it does not cancel).
    """

    family: str
    v: ca.SX
    params: tuple
    cdf: ca.SX
    pdf: ca.SX
    mean: ca.SX
    variance: ca.SX


#: The expressions of a single family and of a superposition are one kind of object.
FamilyExpressions = DistributionExpressions
SuperpositionExpressions = DistributionExpressions


def _cdf_expression(family: str, v, p):
    """The paper's cdf of ``family`` at v, 0 left of the support and 1 right of it."""
    if family == "uniform":
        a, b = p
        inside = (v - a) / (b - a)  # = 1/2 + 1/2 (2v − a − b)/(b − a), Section 3.1
        return ca.if_else(v <= a, 0, ca.if_else(v >= b, 1, inside))
    if family == "wigner":
        a, b = p
        x = (2 * v - a - b) / (b - a)
        inside = 0.5 + ca.asin(x) / ca.pi + x * ca.sqrt(1 - x**2) / ca.pi
        return ca.if_else(x <= -1, 0, ca.if_else(x >= 1, 1, inside))
    a, c, b = p
    left = (v - a) ** 2 / ((b - a) * (c - a))
    right = 1 - (b - v) ** 2 / ((b - a) * (b - c))
    return ca.if_else(v <= a, 0, ca.if_else(v <= c, left, ca.if_else(v <= b, right, 1)))


def _moment_expressions(family: str, p):
    """(mean [velocity], variance [velocity²]) of ``family`` as printed in Section 3.1."""
    if family == "uniform":
        a, b = p
        return (a + b) / 2, (b - a) ** 2 / 12
    if family == "wigner":
        a, b = p
        return (a + b) / 2, (b - a) ** 2 / 16
    a, c, b = p
    # (a² + b² + c² − ab − ac − bc)/18 as printed, written as the equal sum of squares
    # ((a − b)² + (a − c)² + (b − c)²)/36, which does not cancel when |a| ≫ b − a.
    return (a + b + c) / 3, ((a - b) ** 2 + (a - c) ** 2 + (b - c) ** 2) / 36


@functools.lru_cache(maxsize=None)
def family_expressions(family: str) -> DistributionExpressions:
    """The CasADi expressions (cdf, pdf, mean, variance) of one family, on fresh symbols."""
    check_family(family)
    v = ca.SX.sym("v")
    params = tuple(ca.SX.sym(n) for n in PARAM_NAMES[family])
    cdf = _cdf_expression(family, v, params)
    pdf = ca.jacobian(cdf, v)
    mean, variance = _moment_expressions(family, params)
    return DistributionExpressions(family, v, params, cdf, pdf, mean, variance)


@functools.lru_cache(maxsize=None)
def superposition_expressions(family: str) -> DistributionExpressions:
    """The CasADi expressions of the two-part superposition of ``family``."""
    e = family_expressions(family)
    w = ca.SX.sym("w")
    names = PARAM_NAMES[family]
    p1 = [ca.SX.sym(f"{n}1") for n in names]
    p2 = [ca.SX.sym(f"{n}2") for n in names]
    old = ca.vertcat(*e.params)

    def part(expr, p):
        return ca.substitute(expr, old, ca.vertcat(*p))

    cdf = w * part(e.cdf, p1) + (1 - w) * part(e.cdf, p2)
    m1, m2 = part(e.mean, p1), part(e.mean, p2)
    s1, s2 = part(e.variance, p1), part(e.variance, p2)
    mean = w * m1 + (1 - w) * m2
    # w (σ1² + m1²) + (1 − w)(σ2² + m2²) − mean², written without the cancellation:
    variance = w * s1 + (1 - w) * s2 + w * (1 - w) * (m1 - m2) ** 2
    params = (w, *p1, *p2)
    return DistributionExpressions(family, e.v, params, cdf, ca.jacobian(cdf, e.v), mean, variance)


def _expressions(kind: str, family: str) -> DistributionExpressions:
    """The expressions of ``kind`` ("single" or "superposition") of ``family``."""
    return family_expressions(family) if kind == "single" else superposition_expressions(family)


@functools.lru_cache(maxsize=None)
def _density_function(kind: str, family: str) -> ca.Function:
    """CasADi Function (v, params…) -> (cdf, pdf); ``kind`` is "single" or "superposition"."""
    e = _expressions(kind, family)
    return ca.Function(f"{kind}_{family}_density", [e.v, *e.params], [e.cdf, e.pdf])


@functools.lru_cache(maxsize=None)
def _moments_function(kind: str, family: str) -> ca.Function:
    """CasADi Function (params…) -> (mean, variance)."""
    e = _expressions(kind, family)
    return ca.Function(f"{kind}_{family}_moments", list(e.params), [e.mean, e.variance])


@functools.lru_cache(maxsize=64)
def _mapped(kind: str, family: str, n: int) -> ca.Function:
    """The density Function of ``kind`` and ``family`` mapped over n velocities."""
    return _density_function(kind, family).map(n)


def evaluate_density(kind: str, family: str, params: Sequence[float], v, which: int):
    """cdf (which=0) or pdf (which=1, per velocity unit) at ``v`` (scalar or array, any shape)."""
    arr = np.asarray(v, dtype=float)
    flat = np.ascontiguousarray(arr.ravel())
    if flat.size == 0:
        return np.zeros(arr.shape)
    out = _mapped(kind, family, flat.size)(flat[None, :], *params)[which]
    res = np.asarray(out).reshape(arr.shape)
    return float(res) if arr.ndim == 0 else res


def evaluate_moments(kind: str, family: str, params: Sequence[float], which: int) -> float:
    """The mean (which=0, velocity) or the variance (which=1, velocity²) at ``params``."""
    return float(_moments_function(kind, family)(*params)[which])


class ExpressionNumerics:
    """cdf, pdf, mean and variance of a distribution object, from its CasADi expressions.

    A subclass sets ``_kind`` ("single" or "superposition") and has ``family`` and ``params`` (the
    CasADi input order).
    """

    _kind: ClassVar[str]
    family: str
    params: tuple[float, ...]

    def cdf(self, v):
        """F(v) at ``v`` (velocity; scalar or array): the paper's cdf (Section 3.1), or
        w F_1(v) + (1 − w) F_2(v) for a superposition."""
        return evaluate_density(self._kind, self.family, self.params, v, 0)

    def pdf(self, v):
        """f(v) = ∂F/∂v (CasADi derivative of the cdf), per velocity unit; 0 off the support."""
        return evaluate_density(self._kind, self.family, self.params, v, 1)

    @property
    def mean(self) -> float:
        """E V (velocity); w m_1 + (1 − w) m_2 for a superposition, the v̄ the simulator uses
        (docs/paper.md §3)."""
        return evaluate_moments(self._kind, self.family, self.params, 0)

    @property
    def variance(self) -> float:
        """var V (velocity²); for a superposition by the law of total variance, the σ_η² of
        (newmainresult)."""
        return evaluate_moments(self._kind, self.family, self.params, 1)
