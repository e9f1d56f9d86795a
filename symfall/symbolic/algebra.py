r"""Exact algebra on CasADi SX expressions: degree bounds, Taylor coefficients, expectations.

CasADi has no rational simplifier, so symfall proves polynomial and rational identities the way a
numerical analyst would, yet exactly:

* :func:`degree_bound` walks the expression graph and bounds the total degree of the numerator
  and denominator of a rational expression (it refuses anything that is not rational).
* :func:`taylor_coefficients` returns every Taylor coefficient up to a given total degree,
  computed with CasADi derivatives at an expansion point (the origin, or a shifted origin where a
  denominator would vanish).
* An identity F ≡ 0 with F = P/Q, P of degree ≤ D, holds if and only if the Taylor coefficients of
  F up to degree D vanish at any point where Q ≠ 0: P = F·Q as power series, so P would vanish to
  order D + 1 there, and a polynomial of degree ≤ D that does so is the zero polynomial.
* :func:`expectation` is the linear expectation operator on polynomials in random symbols, given
  the moments as symbols: E Σ c_α X^α = Σ c_α m_α.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import casadi as ca
import numpy as np

__all__ = [
    "NotRationalError",
    "degree_bound",
    "taylor_coefficients",
    "expectation",
    "solve_affine",
    "symbols_of",
    "Frac",
]


class NotRationalError(ValueError):
    """The expression uses an operation that is not rational (sqrt, sin, …)."""


def symbols_of(expr) -> list:
    """The free symbols of an SX expression, sorted by name (deterministic order)."""
    syms = ca.symvar(ca.SX(expr))
    return sorted(syms, key=lambda s: s.name())


_OP_NAMES = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}


def degree_bound(expr, variables: Sequence | None = None) -> tuple[int, int]:
    """Upper bounds (deg numerator, deg denominator) of a scalar rational SX expression.

    The degree is the total degree in ``variables`` (default: all free symbols); other symbols are
    treated as constants.  Raises :class:`NotRationalError` for non-rational operations.

    Denominators are tracked as products of factors, each factor being one node of the expression
    graph, so that a sum of fractions over the same denominator node does not multiply it (the
    common denominator is the least common multiple of the factor multisets).
    """
    expr = ca.SX(expr)
    if variables is None:
        variables = symbols_of(expr)
    if not variables:
        return 0, 0
    x = ca.vertcat(*variables)
    others = [s for s in symbols_of(expr) if not any(ca.is_equal(s, v) for v in variables)]
    inputs = [x] + ([ca.vertcat(*others)] if others else [])
    f = ca.Function("degree_probe", inputs, [expr])
    factor_degree: dict[int, int] = {}
    work: dict[int, _Rat] = {}
    result = (0, 0)
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins = f.instruction_input(k)
        out = f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[out[0]] = _Rat(1 if ins[0] == 0 else 0, {}, None, k)
        elif op == ca.OP_CONST:
            work[out[0]] = _Rat(0, {}, float(f.instruction_constant(k)), k)
        elif op == ca.OP_OUTPUT:
            r = work[ins[0]]
            result = (r.num, _den_degree(r.den, factor_degree))
        else:
            a = work[ins[0]]
            b = work[ins[1]] if len(ins) > 1 else None
            work[out[0]] = _degree_op(op, a, b, k, factor_degree)
    return result


@dataclass(frozen=True)
class _Rat:
    num: int                 # degree bound of the numerator
    den: dict                # denominator: factor key -> multiplicity
    const: float | None      # the value, when it is a known constant
    node: int                # instruction that produced it


def _den_degree(den: dict, factor_degree: dict) -> int:
    return sum(factor_degree[key] * m for key, m in den.items())


def _is_const(r: _Rat) -> bool:
    return r.num == 0 and not r.den


def _degree_op(op, a: _Rat, b: _Rat | None, k: int, fdeg: dict) -> _Rat:
    def const(fn):
        try:
            return fn() if a.const is not None and (b is None or b.const is not None) else None
        except (ZeroDivisionError, OverflowError, ValueError):
            return None

    def as_factor(r: _Rat) -> dict:  # the numerator of r as one denominator factor
        if r.num == 0:
            return {}
        fdeg[r.node] = r.num
        return {r.node: 1}

    if op in (ca.OP_ADD, ca.OP_SUB):
        keys = set(a.den) | set(b.den)
        lcm = {key: max(a.den.get(key, 0), b.den.get(key, 0)) for key in keys}
        extra_a = {key: lcm[key] - a.den.get(key, 0) for key in keys}
        extra_b = {key: lcm[key] - b.den.get(key, 0) for key in keys}
        num = max(a.num + _den_degree(extra_a, fdeg), b.num + _den_degree(extra_b, fdeg))
        val = const(lambda: a.const + b.const if op == ca.OP_ADD else a.const - b.const)
        return _Rat(num, {kk: m for kk, m in lcm.items() if m}, val, k)
    if op == ca.OP_MUL:
        den = dict(a.den)
        for key, m in b.den.items():
            den[key] = den.get(key, 0) + m
        return _Rat(a.num + b.num, den, const(lambda: a.const * b.const), k)
    if op == ca.OP_DIV:
        if _is_const(b):
            return _Rat(a.num, dict(a.den), const(lambda: a.const / b.const), k)
        den = dict(a.den)
        for key, m in as_factor(b).items():
            den[key] = den.get(key, 0) + m
        return _Rat(a.num + _den_degree(b.den, fdeg), den, None, k)
    if op == ca.OP_NEG:
        return _Rat(a.num, dict(a.den), const(lambda: -a.const), k)
    if op == ca.OP_SQ:
        return _Rat(2 * a.num, {key: 2 * m for key, m in a.den.items()},
                    const(lambda: a.const * a.const), k)
    if op == ca.OP_TWICE:
        return _Rat(a.num, dict(a.den), const(lambda: 2 * a.const), k)
    if op == ca.OP_INV:
        if _is_const(a):
            return _Rat(0, {}, const(lambda: 1 / a.const), k)
        return _Rat(_den_degree(a.den, fdeg), as_factor(a), None, k)
    if op in (ca.OP_CONSTPOW, ca.OP_POW) and _is_const(b) and b.const is not None \
            and float(b.const).is_integer():
        p = int(b.const)
        if p >= 0:
            return _Rat(p * a.num, {key: p * m for key, m in a.den.items()}, None, k)
        inv = _degree_op(ca.OP_INV, a, None, k, fdeg)
        return _Rat(-p * inv.num, {key: -p * m for key, m in inv.den.items()}, None, k)
    if op == ca.OP_ASSIGN:
        return a
    if _is_const(a) and (b is None or _is_const(b)):
        return _Rat(0, {}, None, k)  # any function of constants is a constant
    raise NotRationalError(f"operation {_OP_NAMES.get(op, op)} is not rational in the variables")


def _multi_indices(n: int, degree: int):
    """Multi-indices as sorted tuples of variable positions, total degree exactly ``degree``."""
    return itertools.combinations_with_replacement(range(n), degree)


@dataclass(frozen=True)
class TaylorCoefficients:
    """Taylor coefficients of a scalar expression at an expansion point.

    ``coefficients[alpha]`` is (1/α!) ∂^α F at ``point``, α a sorted tuple of variable positions.
    """

    variables: tuple[str, ...]
    point: tuple[float, ...]
    coefficients: dict[tuple[int, ...], float]

    def max_abs(self) -> float:
        return max((abs(c) for c in self.coefficients.values()), default=0.0)


def taylor_coefficients(expr, variables: Sequence, degree: int,
                        point: Sequence[float] | None = None) -> list[TaylorCoefficients]:
    """All Taylor coefficients of each entry of ``expr`` in ``variables`` up to total ``degree``.

    Derivatives are built with CasADi's algorithmic differentiation, level by level (each level is
    one Jacobian of the vector of the previous level's unique entries: the derivatives ∂^α with α
    a sorted multi-index), and all of them are evaluated in one Function call at ``point``
    (default: the origin).  Every free symbol of ``expr`` must be among ``variables``.
    Returns one :class:`TaylorCoefficients` per entry of ``expr``.
    """
    expr = ca.vec(ca.SX(expr))
    m = expr.numel()
    x = ca.vertcat(*variables)
    n = x.numel()
    extra = [s for s in symbols_of(expr) if not any(ca.is_equal(s, v) for v in variables)]
    if extra:
        raise ValueError(f"free symbols not among the variables: {[s.name() for s in extra]}")
    point = np.zeros(n) if point is None else np.asarray(point, dtype=float)
    keys: list[tuple[int, ...]] = [()]
    level_keys: list[tuple[int, ...]] = [()]
    level = expr  # rows: entry-major blocks of m
    outputs = [expr]
    for _ in range(degree):
        jac = ca.jacobian(level, x)  # (len(level_keys)*m) x n
        rows, new_keys = [], []
        for i, alpha in enumerate(level_keys):
            start = alpha[-1] if alpha else 0
            for j in range(start, n):
                new_keys.append(alpha + (j,))
                rows.append(jac[i * m:(i + 1) * m, j])
        if not rows:
            break
        level_keys = new_keys
        level = ca.vertcat(*rows)
        keys.extend(level_keys)
        outputs.append(level)
    f = ca.Function("taylor", [x], [ca.vertcat(*outputs)])
    values = np.asarray(f(point)).ravel().reshape(-1, m)
    names = tuple(v.name() for v in variables)
    result = []
    for e in range(m):
        coefficients = {}
        for alpha, val in zip(keys, values[:, e]):
            factorial = math.prod(math.factorial(alpha.count(j)) for j in set(alpha))
            coefficients[alpha] = float(val) / factorial
        result.append(TaylorCoefficients(names, tuple(float(p) for p in point), coefficients))
    return result


class Frac:
    """A rational SX expression kept as (numerator, denominator), never divided out.

    Arithmetic (+, −, ×, ÷, integer powers) on Fracs, SX and numbers builds numerator and
    denominator polynomials separately, so an identity between rational expressions becomes a
    polynomial identity after clearing denominators: a/b ≡ c/d iff a·d − c·b ≡ 0.  Passing Fracs
    to the paper's formulas in :mod:`symfall.symbolic` (which use only these operators) yields
    their cleared forms without retyping them.
    """

    __array_priority__ = 1000

    def __init__(self, num, den=1):
        self.num = ca.SX(num)
        self.den = ca.SX(den)

    @staticmethod
    def of(value) -> "Frac":
        return value if isinstance(value, Frac) else Frac(value)

    def __add__(self, other):
        o = Frac.of(other)
        if ca.is_equal(self.den, o.den, 2):
            return Frac(self.num + o.num, self.den)
        return Frac(self.num * o.den + o.num * self.den, self.den * o.den)

    __radd__ = __add__

    def __neg__(self):
        return Frac(-self.num, self.den)

    def __sub__(self, other):
        return self + (-Frac.of(other))

    def __rsub__(self, other):
        return Frac.of(other) + (-self)

    def __mul__(self, other):
        o = Frac.of(other)
        return Frac(self.num * o.num, self.den * o.den)

    __rmul__ = __mul__

    def __truediv__(self, other):
        o = Frac.of(other)
        return Frac(self.num * o.den, self.den * o.num)

    def __rtruediv__(self, other):
        return Frac.of(other) / self

    def __pow__(self, p: int):
        if not float(p).is_integer():
            raise ValueError("Frac supports integer powers only")
        p = int(p)
        if p < 0:
            return Frac(self.den**(-p), self.num**(-p))
        return Frac(self.num**p, self.den**p)

    def value(self):
        """The rational expression num/den as one SX (with a division)."""
        return self.num / self.den


def expectation(expr, randoms: Sequence, moments: Mapping[tuple[int, ...], object]):
    """E[expr] for ``expr`` polynomial in the random symbols ``randoms``.

    ``moments`` maps exponent tuples (one exponent per random symbol) to the moment
    E Π X_i^{α_i} (an SX expression or a number); the moment of exponent (0, …, 0) is 1.  The
    polynomial's coefficients are read off symbolically as Taylor coefficients at X = 0 (exact for
    a polynomial), up to the degree given by :func:`degree_bound`; a monomial whose moment is
    not given raises ``KeyError``.
    """
    expr = ca.SX(expr)
    x = ca.vertcat(*randoms)
    n = x.numel()
    deg_num, deg_den = degree_bound(expr, randoms)
    if deg_den != 0:
        raise ValueError("expectation needs an expression polynomial in the random symbols")
    zero = ca.SX.zeros(n)
    total = ca.SX(0)
    level = {(): expr}
    for d in range(deg_num + 1):
        if d > 0:
            nxt = {}
            for alpha, e in level.items():
                start = alpha[-1] if alpha else 0
                grad = ca.jacobian(e, x)
                for j in range(start, n):
                    nxt[alpha + (j,)] = grad[j]
            level = nxt
        for alpha, e in level.items():
            exps = tuple(alpha.count(j) for j in range(n))
            factorial = math.prod(math.factorial(c) for c in exps)
            coef = ca.substitute(e, x, zero) / factorial
            if coef.is_zero():  # structurally absent monomial: no moment needed
                continue
            moment = 1 if d == 0 else moments[exps]
            total = total + coef * moment
    return total


def solve_affine(equation, unknown, *, form: str = "root"):
    """The root of ``equation`` (= 0), which must be affine in ``unknown``: −E(0)/E'.

    The one affine solve of symfall: E = E(0) + E'·unknown, with E' = ∂E/∂unknown checked free of
    ``unknown`` (``ValueError`` otherwise).  A :class:`Frac` equation is solved through its
    numerator (a/b = 0 iff a = 0 where b ≠ 0).  ``form`` chooses what is returned:

    * ``"root"`` (default): the root −E(0)/E' as one SX (with a division);
    * ``"fraction"``: the root as the :class:`Frac` (−E(0), E'), never divided;
    * ``"parts"``: the pair (E(0), E'), both without division.
    """
    if form not in ("root", "fraction", "parts"):
        raise ValueError(f"unknown form {form!r} (root, fraction or parts)")
    if isinstance(equation, Frac):
        equation = equation.num
    slope = ca.jacobian(equation, unknown)
    if ca.depends_on(slope, unknown):
        raise ValueError(f"equation is not affine in {unknown}")
    at_zero = ca.substitute(equation, unknown, ca.SX(0))
    if form == "parts":
        return at_zero, slope
    if form == "fraction":
        return Frac(-at_zero, slope)
    return -at_zero / slope
