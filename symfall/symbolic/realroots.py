r"""Real roots of a polynomial with rational coefficients, bracketed by exact signs.

The ε solver (:mod:`symfall.symbolic.epsilon`, docs/paper.md §3) needs every real root of the ε
equation to full relative precision over a range where the cubic's roots differ by sixteen orders
of magnitude (λ → 0: one root stays finite, two go to ±1/λ).  Floating-point root finders (a
companion matrix, a Newton iteration from a guess) lose the small root there.  Here the
polynomial is evaluated *exactly* (``fractions.Fraction`` at binary floating-point points), so
every sign is the true sign:

1. Bounds: every nonzero real root r has L <= |r| <= U (Cauchy's bounds).
2. The real line is cut at ±L, ±U and at the real roots of P' (found the same way, recursively);
   P is monotone between consecutive cuts, so each interval whose ends have opposite signs holds
   exactly one root, and an end where P is exactly 0 is a root.
3. Each such bracket is shrunk by bisection (geometric while its ends differ by more than a factor
   2, so that tiny and huge roots cost a few dozen steps).

A root of even multiplicity that is not a binary floating-point number (a tangent double root) has
no sign change and is not reported; nor are two roots closer together than one unit in the last
place.  Both are limits of double precision, not of the method.

Coefficients are in ascending powers: ``c[0] + c[1] x + … + c[n] xⁿ``.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from fractions import Fraction
from typing import Sequence

__all__ = ["Bracket", "evaluate", "sign_at", "real_root_brackets", "shrink", "compare_root",
           "trim"]

_TINY = 5e-324  # the smallest positive double
_HUGE = sys.float_info.max


@dataclass(frozen=True)
class Bracket:
    """A root r of P in [lo, hi] (floats) and P's sign at lo (0 when lo == hi is an exact root).

    P is monotone on [lo, hi] and r is its only root there.
    """

    lo: float
    hi: float
    sign_lo: int

    @property
    def exact(self) -> bool:
        return self.sign_lo == 0


def trim(coeffs: Sequence[Fraction]) -> list[Fraction]:
    """The coefficients without exactly-zero leading (highest-power) terms."""
    c = [Fraction(x) for x in coeffs]
    while c and c[-1] == 0:
        c.pop()
    return c


def evaluate(coeffs: Sequence[Fraction], x) -> Fraction:
    """P(x) exactly (Horner), x a float or Fraction."""
    x = Fraction(x)
    value = Fraction(0)
    for c in reversed(coeffs):
        value = value * x + c
    return value


def _integers(coeffs: Sequence[Fraction]) -> tuple[int, ...]:
    """P times the (positive) least common multiple of its denominators: integer coefficients,
    the same signs everywhere."""
    coeffs = [Fraction(c) for c in coeffs]
    lcm = 1
    for c in coeffs:
        lcm = lcm * c.denominator // math.gcd(lcm, c.denominator)
    return tuple(int(c * lcm) for c in coeffs)


def _sign(ints: tuple[int, ...], x) -> int:
    """The exact sign of P(x), x = n/d: integer Horner on P(n/d)·d^deg."""
    n, d = x.as_integer_ratio()
    value, power = ints[-1], 1
    for c in reversed(ints[:-1]):
        power *= d
        value = value * n + c * power
    return (value > 0) - (value < 0)


def sign_at(coeffs: Sequence[Fraction], x) -> int:
    """The exact sign of P(x): -1, 0 or 1, x a float or Fraction."""
    return _sign(_integers(coeffs), Fraction(x))


def _bounds(c: list[Fraction]) -> tuple[float, float]:
    """(L, U) floats with L <= |r| <= U for every nonzero root (c[0] != 0, degree >= 1)."""
    n = len(c) - 1
    upper = 1 + max(abs(c[i] / c[n]) for i in range(n))
    lower = abs(c[0]) / (abs(c[0]) + max(abs(c[i]) for i in range(1, n + 1)))
    u = _HUGE if upper > Fraction(_HUGE) else math.nextafter(float(upper), math.inf)
    lo = float(lower)
    lo = _TINY if lo <= _TINY else math.nextafter(lo, 0.0)
    return lo, min(u, _HUGE)


def _midpoint(lo: float, hi: float) -> float:
    """A point strictly inside (lo, hi) when there is one: geometric for a wide same-sign
    interval, arithmetic otherwise."""
    if lo > 0 and hi > 2 * lo:
        return math.sqrt(lo) * math.sqrt(hi)
    if hi < 0 and lo < 2 * hi:
        return -(math.sqrt(-lo) * math.sqrt(-hi))
    return lo / 2 + hi / 2


def shrink(coeffs: Sequence[Fraction], bracket: Bracket, rel: float = 0.0) -> Bracket:
    """Bisect ``bracket`` until hi − lo <= rel · min(|lo|, |hi|) or lo, hi are adjacent floats."""
    lo, hi, s_lo = bracket.lo, bracket.hi, bracket.sign_lo
    if s_lo == 0:
        return bracket
    ints = _integers(coeffs)
    while True:
        if hi - lo <= rel * min(abs(lo), abs(hi)):
            return Bracket(lo, hi, s_lo)
        mid = _midpoint(lo, hi)
        if not lo < mid < hi:
            return Bracket(lo, hi, s_lo)
        s = _sign(ints, mid)
        if s == 0:
            return Bracket(mid, mid, 0)
        if s == s_lo:
            lo = mid
        else:
            hi = mid


def _cuts(c: list[Fraction], lower: float, upper: float) -> list[float]:
    """The points that cut the real line into intervals where P is monotone (ascending)."""
    points = {-upper, -lower, lower, upper}
    if len(c) > 2:
        derivative = [i * c[i] for i in range(1, len(c))]
        for b in real_root_brackets(derivative):
            b = shrink(derivative, b)
            points.update((b.lo, b.hi))
    return sorted(p for p in points if -upper <= p <= upper)


def real_root_brackets(coeffs: Sequence[Fraction]) -> list[Bracket]:
    """Brackets of every real root of odd multiplicity (and of every exactly representable
    root), ascending; each bracket holds one root and P is monotone on it."""
    c = trim(coeffs)
    if len(c) <= 1:
        return []  # a nonzero constant (or P ≡ 0, which has no isolated roots)
    zero = []
    while c[0] == 0:  # x = 0 is a root: deflate
        c = c[1:]
        zero = [Bracket(0.0, 0.0, 0)]
    if len(c) == 1:
        return zero
    lower, upper = _bounds(c)
    cuts = _cuts(c, lower, upper)
    ints = _integers(c)
    signs = [_sign(ints, x) for x in cuts]
    out = list(zero)
    for i, (x, s) in enumerate(zip(cuts, signs)):
        if s == 0:
            out.append(Bracket(x, x, 0))
        elif i + 1 < len(cuts) and signs[i + 1] == -s and not (x < 0 < cuts[i + 1]):
            out.append(Bracket(x, cuts[i + 1], s))
    out.sort(key=lambda b: b.lo)
    return out


def compare_root(coeffs: Sequence[Fraction], bracket: Bracket, point) -> int:
    """Sign of r − point for the (true, exact) root r in ``bracket``: -1, 0 or 1."""
    point = Fraction(point)
    lo, hi = Fraction(bracket.lo), Fraction(bracket.hi)
    if bracket.exact:
        return (lo > point) - (lo < point)
    if point >= hi:
        return -1
    if point <= lo:
        return 1
    s = sign_at(coeffs, point)
    if s == 0:
        return 0
    return 1 if s == bracket.sign_lo else -1
