r"""The velocity distributions of Section 3.1 and their two-part superpositions.

The simulator draws its noise η_n = V_n − E V from an empirical distribution of the velocity v
(NOTES.md §3).  The paper (Section 3.1, "CDFs of the three distributions") uses three families on a
support (a, b), velocities in the data's unit:

* uniform on (a, b):  F_u(v, (a, b)) = 1/2 + 1/2 (2v − a − b)/(b − a) = (v − a)/(b − a),
  mean (a + b)/2 ("centered at (a+b)/2"), variance (b − a)²/12;
* Wigner semicircle on (a, b), with x = (2v − a − b)/(b − a):
  F_W(v, (a, b)) = 1/2 + arcsin(x)/π + x √(1 − x²)/π, mean (a + b)/2, variance (b − a)²/16;
* triangular on (a, b) with mode c (a ≤ c ≤ b):
  F_t = (v − a)²/((b − a)(c − a)) for a < v ≤ c and 1 − (b − v)²/((b − a)(b − c)) for c < v ≤ b,
  mean (a + b + c)/3, variance (a² + b² + c² − ab − ac − bc)/18 (evaluated as the equal
  ((a − b)² + (a − c)² + (b − c)²)/36, free of cancellation far from the origin);

and the superposition of two of one family with weight w on the first (low-velocity) part, in the
paper's notation F_{u2}(v, w, (a1, b1), (a2, b2)), F_{W2}(v, w, (a1, b1), (a2, b2)) and
F_{t2}(v, w, (a1, c1, b1), (a2, c2, b2)) (NOTES.md §4):  F = w F_1 + (1 − w) F_2.

The cdf and the moments are written once, as CasADi SX expressions (:func:`family_expressions`,
:func:`superposition_expressions`); the pdf is the CasADi derivative ∂F/∂v of the cdf (the paper
prints only the cdfs), and every numeric function here is a CasADi Function built from those
expressions and mapped over numpy arrays.

The sampling stream contract
----------------------------
The simulator's C loop reimplements the sampling bit for bit, so the stream and the floating-point
expressions are part of the interface and must not change:

1. ``Superposition.sample(n, rng)`` draws ``u = rng.random((n, 3))``: three doubles per sample, in
   row-major order, so the stream order is u[0,0], u[0,1], u[0,2], u[1,0], ….
   ``Uniform/Wigner/Triangular.sample(n, rng)`` draws ``u = rng.random((n, 2))`` (two doubles per
   sample, same order) and uses (u1, u2) = (u[i,0], u[i,1]).
2. Sample i of a superposition takes the first part if ``u[i,0] < weight`` and the second part
   otherwise; within the chosen part it uses (u1, u2) = (u[i,1], u[i,2]).
3. Within a part, with its parameters a, b (and mode), exactly these expressions, evaluated in this
   order (IEEE double, left to right, ``sqrt``/``cos`` of the C library, π = ``np.pi`` =
   3.141592653589793 = ``M_PI``):

   * uniform:     ``a + (b - a) * u1``                               (u2 is drawn and unused)
   * triangular:  ``a + sqrt(u1 * (b - a) * (mode - a))``     if ``u1 < (mode - a) / (b - a)``,
                  ``b - sqrt((1 - u1) * (b - a) * (b - mode))`` otherwise (inverse cdf; u2 unused)
   * wigner:      ``0.5 * (a + b) + 0.5 * (b - a) * sqrt(u1) * cos(2 * pi * u2)``
                  (disc projection: the point (√u1 cos 2πu2, √u1 sin 2πu2) is uniform in the unit
                  disc, and its projection on a diameter is semicircle-distributed on (−1, 1)).

:func:`transform_uniforms` is that whole map (u → V) as one vectorised function; the C kernel copies
it.  ``rng.random`` is numpy's ``Generator.random`` (float64, for PCG64: ``(next_uint64 >> 11) *
2**-53``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping, Sequence

import casadi as ca
import numpy as np

from ..errors import SymfallError

__all__ = [
    "FAMILIES",
    "PAPER_WEIGHT",
    "Uniform",
    "Wigner",
    "Triangular",
    "Superposition",
    "family_expressions",
    "superposition_expressions",
    "distribution_from_dict",
    "superposition_from_dict",
    "transform_uniforms",
]

from ..vocabulary import FAMILIES, PAPER_WEIGHT  # noqa: E402 - re-exported (docs/paper.md §4, §5)

#: Parameter names of each family, in the order the CasADi expressions take them.
_PARAM_NAMES: dict[str, tuple[str, ...]] = {
    "uniform": ("a", "b"),
    "wigner": ("a", "b"),
    "triangular": ("a", "mode", "b"),
}


def _check_family(family: str) -> str:
    if family not in FAMILIES:
        raise SymfallError(f"unknown distribution family {family!r}; choose one of {', '.join(FAMILIES)}")
    return family


# --------------------------------------------------------------------------------------------
# The CasADi expressions (written once)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FamilyExpressions:
    """CasADi SX expressions of one family: cdf, pdf = ∂cdf/∂v, mean and variance.

    ``v`` is the velocity symbol, ``params`` the parameter symbols in :data:`_PARAM_NAMES` order.
    """

    family: str
    v: ca.SX
    params: tuple
    cdf: ca.SX
    pdf: ca.SX
    mean: ca.SX
    variance: ca.SX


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
    """(mean, variance) of ``family`` as printed in Section 3.1."""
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
def family_expressions(family: str) -> FamilyExpressions:
    """The CasADi expressions (cdf, pdf, mean, variance) of one family, on fresh symbols."""
    _check_family(family)
    v = ca.SX.sym("v")
    params = tuple(ca.SX.sym(n) for n in _PARAM_NAMES[family])
    cdf = _cdf_expression(family, v, params)
    pdf = ca.jacobian(cdf, v)
    mean, variance = _moment_expressions(family, params)
    return FamilyExpressions(family, v, params, cdf, pdf, mean, variance)


@dataclass(frozen=True)
class SuperpositionExpressions:
    """CasADi expressions of F = w F_1 + (1 − w) F_2 (F_{u2}, F_{W2}, F_{t2}).

    ``params`` is (w, first part's parameters…, second part's parameters…).  The mean is
    w m_1 + (1 − w) m_2 and the variance follows from the law of total variance,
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


@functools.lru_cache(maxsize=None)
def superposition_expressions(family: str) -> SuperpositionExpressions:
    """The CasADi expressions of the two-part superposition of ``family``."""
    e = family_expressions(family)
    w = ca.SX.sym("w")
    names = _PARAM_NAMES[family]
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
    return SuperpositionExpressions(family, e.v, params, cdf, ca.jacobian(cdf, e.v), mean, variance)


@functools.lru_cache(maxsize=None)
def _density_function(kind: str, family: str) -> ca.Function:
    """CasADi Function (v, params…) -> (cdf, pdf); ``kind`` is "single" or "superposition"."""
    e = family_expressions(family) if kind == "single" else superposition_expressions(family)
    return ca.Function(f"{kind}_{family}_density", [e.v, *e.params], [e.cdf, e.pdf])


@functools.lru_cache(maxsize=None)
def _moments_function(kind: str, family: str) -> ca.Function:
    """CasADi Function (params…) -> (mean, variance)."""
    e = family_expressions(family) if kind == "single" else superposition_expressions(family)
    return ca.Function(f"{kind}_{family}_moments", list(e.params), [e.mean, e.variance])


@functools.lru_cache(maxsize=64)
def _mapped(kind: str, family: str, n: int) -> ca.Function:
    return _density_function(kind, family).map(n)


def _evaluate_density(kind: str, family: str, params: Sequence[float], v, which: int):
    """cdf (which=0) or pdf (which=1) at ``v`` (scalar or array, any shape)."""
    arr = np.asarray(v, dtype=float)
    flat = np.ascontiguousarray(arr.ravel())
    if flat.size == 0:
        return np.zeros(arr.shape)
    out = _mapped(kind, family, flat.size)(flat[None, :], *params)[which]
    res = np.asarray(out).reshape(arr.shape)
    return float(res) if arr.ndim == 0 else res


def _bisect_quantile(cdf, lo: float, hi: float, u) -> np.ndarray | float:
    """Vectorised bisection for F(v) = u on [lo, hi] (F continuous, non-decreasing)."""
    arr = np.asarray(u, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any((arr < 0) | (arr > 1)):
        raise SymfallError("quantile needs probabilities u in [0, 1]")
    flat = arr.ravel()
    low = np.full(flat.shape, lo)
    high = np.full(flat.shape, hi)
    for _ in range(80):  # (hi − lo) 2^-80: below one ulp of any v in the support
        mid = 0.5 * (low + high)
        below = np.asarray(cdf(mid)) < flat
        low = np.where(below, mid, low)
        high = np.where(below, high, mid)
    res = 0.5 * (low + high)
    res = np.where(flat <= 0, lo, np.where(flat >= 1, hi, res)).reshape(arr.shape)
    return float(res) if arr.ndim == 0 else res


# --------------------------------------------------------------------------------------------
# The stream contract: uniforms -> velocities
# --------------------------------------------------------------------------------------------
def _part_transform(family: str, params: Sequence[float], u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """One part's map (u1, u2) -> V, exactly the expressions of the module docstring."""
    if family == "uniform":
        a, b = params
        return a + (b - a) * u1
    if family == "wigner":
        a, b = params
        return 0.5 * (a + b) + 0.5 * (b - a) * np.sqrt(u1) * np.cos(2 * np.pi * u2)
    a, mode, b = params
    left = u1 < (mode - a) / (b - a)
    # Each branch is evaluated only where it applies (no sqrt of a negative number elsewhere).
    out = np.empty_like(u1)
    ul, ur = u1[left], u1[~left]
    out[left] = a + np.sqrt(ul * (b - a) * (mode - a))
    out[~left] = b - np.sqrt((1 - ur) * (b - a) * (b - mode))
    return out


def _params_of(component: Any, family: str) -> tuple[float, ...]:
    if isinstance(component, Mapping):
        try:
            return tuple(float(component[n]) for n in _PARAM_NAMES[family])
        except KeyError as exc:
            raise SymfallError(f"{family} component needs key {exc.args[0]!r}") from None
    if getattr(component, "family", None) != family:
        raise SymfallError(f"component {component!r} is not of family {family!r}")
    return component.params


def transform_uniforms(u, weight: float, family: str, components: Sequence[Any]) -> np.ndarray:
    """Map uniforms u (n × 3) to velocities of the two-part superposition (the stream contract).

    Parameters
    ----------
    u : array_like, shape (n, 3)
        Uniforms on [0, 1), as drawn by ``rng.random((n, 3))``.
    weight : float
        w, the probability of the first (low-velocity) part.
    family : {"uniform", "wigner", "triangular"}
    components : sequence of two distributions (or dicts with ``a``, ``b`` [, ``mode``])

    Returns
    -------
    numpy.ndarray, shape (n,)
        V_i: from the first part if ``u[i, 0] < weight``, else from the second, each part mapping
        (u1, u2) = (u[i, 1], u[i, 2]) by the expressions of the module docstring.
    """
    _check_family(family)
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != 3:
        raise SymfallError(f"transform_uniforms needs u of shape (n, 3), got {u.shape}")
    if len(components) != 2:
        raise SymfallError(f"a superposition has two components, got {len(components)}")
    p1, p2 = (_params_of(c, family) for c in components)
    first = u[:, 0] < weight
    out = np.empty(u.shape[0])
    out[first] = _part_transform(family, p1, u[first, 1], u[first, 2])
    out[~first] = _part_transform(family, p2, u[~first, 1], u[~first, 2])
    return out


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise SymfallError(f"the number of samples must be an integer >= 0, got {n!r}")
    return int(n)


def _check_rng(rng) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (int, np.integer)):
        return np.random.default_rng(rng)
    raise SymfallError("rng must be a numpy.random.Generator or an integer seed")


# --------------------------------------------------------------------------------------------
# The three families
# --------------------------------------------------------------------------------------------
class _Distribution:
    """Shared numerics of the single-family distributions (built from the CasADi expressions)."""

    family: ClassVar[str]

    @property
    def params(self) -> tuple[float, ...]:
        """The parameters in the order the CasADi expressions take them."""
        return tuple(getattr(self, n) for n in _PARAM_NAMES[self.family])

    def _validate(self) -> None:
        values = self.params
        names = _PARAM_NAMES[self.family]
        for name, value in zip(names, values):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise SymfallError(f"{self.family} parameter {name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise SymfallError(f"{self.family} parameter {name} must be finite, got {value!r}")
        for name, value in zip(names, values):
            object.__setattr__(self, name, float(value))
        if not self.a < self.b:
            raise SymfallError(f"{self.family} support needs a < b, got a = {self.a!r}, b = {self.b!r}")

    def cdf(self, v):
        """F(v): the paper's cdf (Section 3.1) at ``v`` (velocity; scalar or array)."""
        return _evaluate_density("single", self.family, self.params, v, 0)

    def pdf(self, v):
        """f(v) = ∂F/∂v (CasADi derivative of the cdf), per velocity unit; 0 off (a, b)."""
        return _evaluate_density("single", self.family, self.params, v, 1)

    @property
    def mean(self) -> float:
        """E V (velocity)."""
        return float(_moments_function("single", self.family)(*self.params)[0])

    @property
    def variance(self) -> float:
        """var V (velocity²)."""
        return float(_moments_function("single", self.family)(*self.params)[1])

    def to_dict(self) -> dict[str, float]:
        """``{"a": …, "b": …}`` (plus ``"mode"`` for triangular): a model file's component."""
        return {n: getattr(self, n) for n in ("a", "mode", "b") if n in _PARAM_NAMES[self.family]}

    def sample(self, n: int, rng) -> np.ndarray:
        """n draws: ``u = rng.random((n, 2))``, (u1, u2) = (u[i,0], u[i,1]) (stream contract)."""
        n = _check_n(n)
        u = _check_rng(rng).random((n, 2))
        return _part_transform(self.family, self.params, u[:, 0], u[:, 1])


@dataclass(frozen=True)
class Uniform(_Distribution):
    """Uniform distribution on (a, b) [velocity]: F_u(v, (a, b)) = (v − a)/(b − a)."""

    a: float
    b: float
    family: ClassVar[str] = "uniform"

    def __post_init__(self):
        self._validate()

    def quantile(self, u):
        """F⁻¹(u) = a + (b − a) u (closed form)."""
        u = _check_probabilities(u)
        return _as_output(self.a + (self.b - self.a) * u)


@dataclass(frozen=True)
class Wigner(_Distribution):
    """Wigner semicircle distribution on (a, b) [velocity], centred at (a + b)/2 (Section 3.1)."""

    a: float
    b: float
    family: ClassVar[str] = "wigner"

    def __post_init__(self):
        self._validate()

    def quantile(self, u):
        """F_W⁻¹(u), numerically: bisection on the cdf (no closed form)."""
        return _bisect_quantile(self.cdf, self.a, self.b, u)


@dataclass(frozen=True)
class Triangular(_Distribution):
    """Triangular distribution on (a, b) with mode c = ``mode``, a ≤ c ≤ b [velocity]."""

    a: float
    mode: float
    b: float
    family: ClassVar[str] = "triangular"

    def __post_init__(self):
        self._validate()
        if not self.a <= self.mode <= self.b:
            raise SymfallError(
                f"triangular mode must lie in [a, b], got a = {self.a!r}, mode = {self.mode!r}, b = {self.b!r}"
            )

    def quantile(self, u):
        """F_t⁻¹(u): a + √(u(b−a)(c−a)) for u < (c−a)/(b−a), else b − √((1−u)(b−a)(b−c))."""
        u = _check_probabilities(u)
        a, c, b = self.a, self.mode, self.b
        left = u < (c - a) / (b - a)
        with np.errstate(invalid="ignore"):
            res = np.where(left, a + np.sqrt(u * (b - a) * (c - a)),
                           b - np.sqrt((1 - u) * (b - a) * (b - c)))
        return _as_output(res)


def _check_probabilities(u) -> np.ndarray:
    arr = np.asarray(u, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any((arr < 0) | (arr > 1)):
        raise SymfallError("quantile needs probabilities u in [0, 1]")
    return arr


def _as_output(x):
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


_CLASSES = {"uniform": Uniform, "wigner": Wigner, "triangular": Triangular}


def distribution_from_dict(family: str, d: Mapping[str, Any]):
    """A single distribution of ``family`` from ``{"a", "b"[, "mode"]}``, validated."""
    _check_family(family)
    if not isinstance(d, Mapping):
        raise SymfallError(f"a {family} component must be an object with keys "
                           f"{', '.join(_PARAM_NAMES[family])}, got {d!r}")
    missing = [n for n in _PARAM_NAMES[family] if n not in d]
    if missing:
        raise SymfallError(f"{family} component is missing {', '.join(missing)}")
    return _CLASSES[family](**{n: d[n] for n in _PARAM_NAMES[family]})


# --------------------------------------------------------------------------------------------
# The two-part superposition
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Superposition:
    """F = w F_1 + (1 − w) F_2: the paper's F_{u2}, F_{W2}, F_{t2} (Section 3).

    Parameters
    ----------
    weight : float
        w in (0, 1), the weight of the first (low-velocity) part.
    first, second : Uniform | Wigner | Triangular
        The two parts, of the same family.
    """

    weight: float
    first: Any
    second: Any

    def __post_init__(self):
        w = self.weight
        if isinstance(w, bool) or not isinstance(w, (int, float, np.floating, np.integer)) \
                or not math.isfinite(w) or not 0 < w < 1:
            raise SymfallError(f"superposition weight must be a number in (0, 1), got {w!r}")
        object.__setattr__(self, "weight", float(w))
        for part in (self.first, self.second):
            if not isinstance(part, _Distribution):
                raise SymfallError(f"superposition parts must be distributions, got {part!r}")
        if self.first.family != self.second.family:
            raise SymfallError(
                f"superposition parts must be of one family, got {self.first.family} and {self.second.family}"
            )

    @property
    def family(self) -> str:
        """The family of both parts: "uniform", "wigner" or "triangular"."""
        return self.first.family

    @property
    def components(self) -> tuple:
        """(first, second)."""
        return (self.first, self.second)

    @property
    def params(self) -> tuple[float, ...]:
        """(w, first part's parameters…, second part's parameters…), the CasADi input order."""
        return (self.weight, *self.first.params, *self.second.params)

    def cdf(self, v):
        """F(v) = w F_1(v) + (1 − w) F_2(v) at ``v`` (velocity; scalar or array)."""
        return _evaluate_density("superposition", self.family, self.params, v, 0)

    def pdf(self, v):
        """f(v) = ∂F/∂v (CasADi derivative), per velocity unit."""
        return _evaluate_density("superposition", self.family, self.params, v, 1)

    @property
    def mean(self) -> float:
        """E V = w m_1 + (1 − w) m_2 (velocity): the v̄ the simulator uses (NOTES.md §3)."""
        return float(_moments_function("superposition", self.family)(*self.params)[0])

    @property
    def variance(self) -> float:
        """var V (velocity²), by the law of total variance: the σ_η² of (newmainresult)."""
        return float(_moments_function("superposition", self.family)(*self.params)[1])

    def quantile(self, u):
        """F⁻¹(u), numerically (bisection on the cdf over the union of the supports)."""
        lo = min(self.first.a, self.second.a)
        hi = max(self.first.b, self.second.b)
        return _bisect_quantile(self.cdf, lo, hi, u)

    def sample(self, n: int, rng) -> np.ndarray:
        """n draws: ``u = rng.random((n, 3))`` then :func:`transform_uniforms` (stream contract)."""
        n = _check_n(n)
        u = _check_rng(rng).random((n, 3))
        return transform_uniforms(u, self.weight, self.family, self.components)

    def to_dict(self) -> dict[str, Any]:
        """``{"family", "weight", "components": [first, second]}`` (the model file's mixture core)."""
        return {
            "family": self.family,
            "weight": self.weight,
            "components": [self.first.to_dict(), self.second.to_dict()],
        }


def superposition_from_dict(d: Mapping[str, Any]) -> Superposition:
    """A :class:`Superposition` from a model file's ``mixture`` object, validated.

    Needs ``family`` (one of :data:`FAMILIES`), ``weight`` (0 < w < 1) and ``components`` (two
    objects with finite ``a`` < ``b`` and, for triangular, a ≤ ``mode`` ≤ b).  Other keys (``mean``,
    ``variance``, ``k2``, ``epsilon``, …) are ignored.  Raises :class:`SymfallError` otherwise.
    """
    if not isinstance(d, Mapping):
        raise SymfallError(f"mixture must be an object, got {type(d).__name__}")
    for key in ("family", "weight", "components"):
        if key not in d:
            raise SymfallError(f"mixture is missing {key!r}")
    family = d["family"]
    if not isinstance(family, str):
        raise SymfallError(f"mixture family must be a string, got {family!r}")
    _check_family(family)
    comps = d["components"]
    if not isinstance(comps, Sequence) or isinstance(comps, str) or len(comps) != 2:
        raise SymfallError("mixture components must be a list of two objects")
    first, second = (distribution_from_dict(family, c) for c in comps)
    return Superposition(d["weight"], first, second)
