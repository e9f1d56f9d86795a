r"""The ε solver of (epsilonequation).

The ε equation is derived from the recursion in :mod:`symfall.symbolic.derivations` (never typed in): its
polynomial form P(ε) = 0 is, for the printed discretisation, 8 times the paper's
(2 − ω² − ελ)(ω² + ελ)ε − ω⁴k² = 0, a cubic in ε, linear when λ = 0 (docs/paper.md §3).

Algorithm
---------
1. P's monomials (integers times (ω²)^j λ^l (k²)^m, per power of ε) are read off the derived
   coefficient function :func:`~symfall.symbolic.derivations.epsilon_polynomial_function` once,
   and P's coefficients are evaluated *exactly* (rational arithmetic) at the given (ω², λ, k²):
   no cancellation, e.g. in 16ω² − 8ω⁴ = 8ω²(2 − ω²) near ω² = 2.
2. λ = 0: P is linear; its root −P₀/P₁ is the limit λ → 0, ε = ω²k²/(2 − ω²) (printed
   discretisation), rounded once.
3. λ > 0: every real root is bracketed by exact signs of P (:mod:`symfall.symbolic.realroots`:
   Cauchy bounds, cuts at the roots of P′, geometric bisection), so the roots at ≈ −ω²/λ, ≈ (2 − ω²)/λ
   and the finite one are found however far apart they are.  Each bracket is shrunk to relative
   width 2⁻²⁰ and the root polished by CasADi's Newton ``rootfinder`` on P (scaled, with the exact
   coefficients rounded once); the result is kept when exact signs of P confirm a root within a
   relative 2⁻⁴² of it, else the bracket is bisected to adjacent floats.  Every real root of odd
   multiplicity is so found to 2.3e-13 relative.  Roots closer than 4 ulps (relative) are merged.
4. Admissibility is decided exactly for the true root: ε > 0 and 0 < ω² + ελ < 2 (ω²/2 in place of
   ω² for the consistent discretisation), the region where the recursion's AR(2) characteristic
   polynomial z² − φ1 z − φ2 has both roots inside the unit circle.  P = −8ω⁴k² ≠ 0 on these
   boundaries, so the true root is never on one, and comparing it with a boundary point B is the sign
   of P(B) within its bracket: no rounded spectral radius enters.
5. The selected root is the admissible one with the smallest spectral radius ρ, the fastest-mixing
   recursion (docs/paper.md §3: the other admissible root tends to put a characteristic root near
   −1).  ρ is compared through the spectral gap 1 − ρ, evaluated without cancellation (so ρ ≈ 1 − 1e-12
   is still ordered); gaps equal within 8 ulps (relative) are a tie, broken by the smaller ε (the
   weaker Stokes term).

Regime-switching noise (beyond the paper, docs/paper.md §7).  With the chain's persistence κ and the
persistent share r of var η (:mod:`symfall.symbolic.regime_drive`), ``solve_epsilon(…, kappa=κ, r=r)``
solves the generalised equation γ(0) = σ_η², the quartic
ε(1 − a²)D − ω⁴k²[D + 2κr(a(1 + ε) − (1 − ε)κ)] = 0 (a = 1 − ω² − ελ, D = (1 + ε) − 2κa + (1 − ε)κ²),
derived from the recursion, with the same steps 1–5: the same exact signs, brackets, Newton polish,
the same stationarity conditions (the recursion's AR(2) part does not depend on the drive) and the
same selection.  Only the spectral gap of step 5 uses 1 − a² = s(2 − s) computed exactly (the iid
shortcut 1 − a² = ω⁴k²/ε holds only at a root of the paper's cubic).  κ = 0 or r = 0 is the
paper's white drive: the paper's cubic is solved, so the roots are today's bit for bit (the quartic
is then (1 + ε) or D times the cubic, whose extra root is never admissible: D = (1 + ε)κ²p(1/κ) ≠ 0
while the AR(2) roots lie inside the unit circle).

Units: ω² per step², λ per step, ε, k², κ and r dimensionless.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np

from . import expressions as sym
from . import realroots
from .algebra import degree_bound, taylor_coefficients
from .derivations import effective_omega2, epsilon_polynomial_function
from .regime_drive import markov_epsilon_monomials
from ..errors import InadmissibleError, SymfallError
from ..vocabulary import DISCRETISATIONS

__all__ = ["EpsilonSolution", "solve_epsilon", "spectral_radius", "ar2_spectral_radius",
           "polynomial_coefficients"]

_ULP = np.finfo(float).eps
_HANDOFF = 2.0 ** -20  # relative bracket width at which Newton takes over
_VERIFY = 2.0 ** -42  # relative distance within which exact signs must confirm Newton's root


@dataclass(frozen=True)
class EpsilonSolution:
    """Every real root of the ε equation, judged, and the selected one.

    Attributes
    ----------
    roots : real roots ε of (epsilonequation), ascending.
    admissible : for each root, whether ε > 0 and 0 < ω² + ελ < 2 (ω²/2 for the consistent
        discretisation), decided exactly for the true root: the recursion is stationary (ρ < 1).
    spectral_radius : for each root, ρ = max abs(z) over the roots of z² − φ1 z − φ2; for an
        admissible root 1 − (1 − ρ) with the gap 1 − ρ free of cancellation (it may round to 1).
    conditions : for each root, the stationarity condition it fails ("" if admissible).
    selected : the admissible root with the smallest ρ (None when none is admissible).
    selected_index : its index in ``roots`` (None when none is admissible).
    coefficients : P(ε)'s coefficients, ascending powers (the derived polynomial).
    kappa, r : the regime-switching drive's κ and r the polynomial was built for (0: the paper's
        white drive); ``to_dict`` holds them only when one is non-zero.
    """

    omega2: float
    lam: float
    k2: float
    discretisation: str
    roots: tuple[float, ...]
    admissible: tuple[bool, ...]
    spectral_radius: tuple[float, ...]
    conditions: tuple[str, ...]
    selected: float | None
    selected_index: int | None
    coefficients: tuple[float, ...] = field(repr=False)
    kappa: float = 0.0
    r: float = 0.0

    def to_dict(self) -> dict:
        """The JSON form (keys ``roots``, ``admissible``, ``selected``, ``spectral_radius`` …)."""
        return {
            "roots": list(self.roots),
            "admissible": list(self.admissible),
            "spectral_radius": list(self.spectral_radius),
            "conditions": list(self.conditions),
            "selected": self.selected,
            "selected_index": self.selected_index,
            "discretisation": self.discretisation,
            "omega2": self.omega2,
            "lam": self.lam,
            "k2": self.k2,
            "coefficients": list(self.coefficients),
            **({"kappa": self.kappa, "r": self.r} if self.kappa or self.r else {}),
        }

    def require_admissible(self) -> float:
        """The selected ε, or :class:`InadmissibleError` naming the condition that fails."""
        if self.selected is None:
            raise InadmissibleError(self.failure_reason())
        return self.selected

    def failure_reason(self) -> str:
        """One line saying why no root is admissible."""
        if not self.roots:
            return (f"no admissible ε: the ε equation has no real root "
                    f"(ω²={self.omega2:.6g}, λ={self.lam:.6g}, k²={self.k2:.6g})")
        parts = [f"ε={r:.6g} fails {c}" for r, c in zip(self.roots, self.conditions)]
        return "no admissible ε: " + "; ".join(parts)


def _validate(omega2: float, lam: float, k2: float, discretisation: str) -> tuple[float, float, float]:
    try:
        values = (float(omega2), float(lam), float(k2))
    except (TypeError, ValueError) as exc:
        raise SymfallError(f"ω², λ and k² must be numbers ({exc})") from None
    names = ("ω² (--omega2)", "λ (--lam)", "k² (--k2)")
    for name, value in zip(names, values):
        if not math.isfinite(value):
            raise SymfallError(f"{name} must be finite, got {value}")
    omega2, lam, k2 = values
    if omega2 <= 0:
        raise SymfallError(f"ω² (--omega2) must be > 0, got {omega2:g}")
    if lam < 0:
        raise SymfallError(f"λ (--lam) must be >= 0, got {lam:g}")
    if k2 <= 0:
        raise SymfallError(f"k² (--k2) must be > 0, got {k2:g}")
    if discretisation not in DISCRETISATIONS:
        raise SymfallError(f"unknown discretisation {discretisation!r}; choose "
                           f"{' or '.join(DISCRETISATIONS)}")
    return omega2, lam, k2


@functools.lru_cache(maxsize=None)
def _monomials(discretisation: str) -> tuple[tuple[tuple[int, int, int, int], int], ...]:
    """P's monomials ((i, j, l, m), c): c ε^i (ω²)^j λ^l (k²)^m, c an integer.

    Read off :func:`~symfall.symbolic.derivations.epsilon_polynomial_function` as Taylor
    coefficients at the origin in (ω², λ, k²) (exact for a polynomial, up to its degree bound).
    """
    w, lam, k2 = ca.SX.sym("omega2"), ca.SX.sym("lam"), ca.SX.sym("k2")
    coeffs = epsilon_polynomial_function(discretisation)(w, lam, k2)
    degree = max(degree_bound(coeffs[i], [w, lam, k2])[0] for i in range(coeffs.numel()))
    out = []
    for i, taylor in enumerate(taylor_coefficients(coeffs, [w, lam, k2], degree)):
        for alpha, c in taylor.coefficients.items():
            if not math.isfinite(c) or abs(c - round(c)) > 1e-9 * max(1.0, abs(c)):
                raise ValueError(f"the ε polynomial's coefficient {c!r} is not an integer")
            if round(c):
                out.append(((i, *(alpha.count(v) for v in range(3))), int(round(c))))
    return tuple(sorted(out))


def _validate_chain(kappa: float, r: float) -> tuple[float, float]:
    """κ in (−1, 1) and r in [0, 1], finite (the chain's own bounds on κ, which need w, are the
    caller's: :func:`symfall.mixtures.chain.chain_parameters`)."""
    try:
        kappa, r = float(kappa), float(r)
    except (TypeError, ValueError) as exc:
        raise SymfallError(f"κ and r must be numbers ({exc})") from None
    if not (math.isfinite(kappa) and -1 < kappa < 1):
        raise SymfallError(f"the chain's persistence κ must be in (−1, 1), got {kappa:g}")
    if not (math.isfinite(r) and 0 <= r <= 1):
        raise SymfallError(f"the persistent share r of var η must be in [0, 1], got {r:g}")
    return kappa, r


def _markov_exact_coefficients(omega2: float, lam: float, k2: float, kappa: float, r: float,
                               discretisation: str) -> list[Fraction]:
    """The generalised P's coefficients, ascending powers of ε, exactly at (ω², λ, k², κ, r)."""
    x = [Fraction(omega2), Fraction(lam), Fraction(k2), Fraction(kappa), Fraction(r)]
    monomials = markov_epsilon_monomials(discretisation)
    coeffs = [Fraction(0)] * (max(alpha[0] for alpha, _ in monomials) + 1)
    for (i, j, l, m, p, q), c in monomials:  # k^m, m even (checked where they are read off)
        coeffs[i] += c * x[0] ** j * x[1] ** l * x[2] ** (m // 2) * x[3] ** p * x[4] ** q
    return coeffs


def _exact_coefficients(omega2: float, lam: float, k2: float,
                        discretisation: str) -> list[Fraction]:
    """P's coefficients, ascending powers of ε, exactly at the given (binary) ω², λ, k²."""
    x = (Fraction(omega2), Fraction(lam), Fraction(k2))
    degree = max(i for (i, _, _, _), _ in _monomials(discretisation))
    coeffs = [Fraction(0)] * (degree + 1)
    for (i, j, l, m), c in _monomials(discretisation):
        coeffs[i] += c * x[0] ** j * x[1] ** l * x[2] ** m
    return coeffs


def polynomial_coefficients(omega2: float, lam: float, k2: float, discretisation: str = "paper",
                            kappa: float = 0.0, r: float = 0.0) -> np.ndarray:
    """P(ε)'s coefficients, ascending powers of ε, from the derived ε equation (each the exact
    value rounded once); with κ ≠ 0 and r ≠ 0 the generalised equation's (the polynomial
    :func:`solve_epsilon` solves for those κ, r)."""
    if kappa == 0 or r == 0:
        exact = _exact_coefficients(omega2, lam, k2, discretisation)
    else:
        exact = _markov_exact_coefficients(omega2, lam, k2, kappa, r, discretisation)
    return np.array([float(c) for c in exact])


@functools.lru_cache(maxsize=None)
def _newton(degree: int) -> ca.Function:
    """CasADi Newton rootfinder (x0, d) -> x of Σ d_i x^i = 0 (P(S x)/N, scaled so that x ≈ 1
    and max |d_i| = 1: an absolute tolerance on it is relative to the size of P's terms)."""
    x = ca.SX.sym("x")
    d = ca.SX.sym("d", degree + 1)
    g = d[degree]
    for i in range(degree - 1, -1, -1):
        g = g * x + d[i]
    return ca.rootfinder(
        f"epsilon_newton_{degree}", "newton", {"x": x, "p": d, "g": g},
        {"error_on_fail": False, "abstol": 1e-15, "abstolStep": 0.0, "max_iter": 30,
         "show_eval_warnings": False},
    )


def _polish(coeffs: list[Fraction], bracket: realroots.Bracket) -> tuple[float, realroots.Bracket]:
    """The root in ``bracket`` and a bracket around it no wider than a relative 2⁻⁴² (or the
    adjacent floats): CasADi's Newton from the shrunk bracket, confirmed by exact signs."""
    b = realroots.shrink(coeffs, bracket, _HANDOFF)
    if b.exact:
        return b.lo, b
    mid = b.lo / 2 + b.hi / 2
    scale = 2.0 ** math.frexp(abs(mid))[1]  # a power of 2: ε = S x is exact
    scaled = [c * Fraction(scale) ** i for i, c in enumerate(coeffs)]
    norm = max(abs(c) for c in scaled)
    d = [float(c / norm) for c in scaled]
    x = float(_newton(len(d) - 1)(mid / scale, d))
    root = x * scale
    if math.isfinite(root) and bracket.lo <= root <= bracket.hi:
        lo, hi = root - _VERIFY * abs(root), root + _VERIFY * abs(root)
        if bracket.lo <= lo and hi <= bracket.hi:
            s_lo, s_hi = realroots.sign_at(coeffs, lo), realroots.sign_at(coeffs, hi)
            if s_lo == bracket.sign_lo and s_hi == -bracket.sign_lo:
                return root, realroots.Bracket(lo, hi, s_lo)
    b = realroots.shrink(coeffs, b)  # Newton not confirmed: bisect to adjacent floats
    return (b.lo if b.exact else b.lo / 2 + b.hi / 2), b


def _roots(coeffs: list[Fraction]) -> list[tuple[float, realroots.Bracket]]:
    """Every real root (ascending) with its bracket; the linear case (λ = 0) in closed form."""
    c = realroots.trim(coeffs)
    if len(c) == 2:  # λ = 0: the limit λ → 0 of the cubic, one root
        r = -c[0] / c[1]
        return [(float(r), realroots.Bracket(float(r), float(r), 0))] if abs(r) <= \
            Fraction(np.finfo(float).max) else []
    out: list[tuple[float, realroots.Bracket]] = []
    for bracket in realroots.real_root_brackets(c):
        root, b = _polish(c, bracket)
        if out and abs(root - out[-1][0]) <= 4 * _ULP * max(abs(root), abs(out[-1][0])):
            continue  # the same root twice (an exact zero at a cut)
        out.append((root, b))
    return out


def _root_vs(coeffs: list[Fraction], root: float, bracket: realroots.Bracket, point) -> int:
    """Sign of (true root − point); a closed-form root (λ = 0) is compared through its exact
    value."""
    c = realroots.trim(coeffs)
    if len(c) == 2:
        r = -c[0] / c[1]
        return (r > point) - (r < point)
    return realroots.compare_root(c, bracket, point)


def spectral_radius(eps: float, omega2: float, lam: float, discretisation: str = "paper") -> float:
    """ρ = max |z| over the roots of z² − φ1 z − φ2, the AR(2) form of the recursion.

    (φ1, φ2) come from :func:`symfall.symbolic.ar2_coefficients_function`; v̄ and k do not enter.
    """
    phi1, phi2, _, _ = sym.ar2_coefficients_function(discretisation)(eps, omega2, lam, 0.0, 1.0)
    return ar2_spectral_radius(float(phi1), float(phi2))


def ar2_spectral_radius(phi1: float, phi2: float) -> float:
    """ρ = max |z| over the roots of the AR(2) characteristic polynomial z² − φ1 z − φ2 of
    (newmain1): the recursion is stationary iff ρ < 1.  The one definition symfall uses."""
    roots = np.roots([1.0, -phi1, -phi2])
    return float(np.max(np.abs(roots)))


def _spectral_gap(eps: float, omega2: float, lam: float, k2: float, discretisation: str,
                  white: bool = True) -> float:
    """1 − ρ at an admissible root, without cancellation (ρ ≈ 1 − 1e-12 keeps its digits).

    With s = w + ελ (w = ω², or ω²/2 for the consistent discretisation), a = 1 − s,
    φ1 = 2a/(1 + ε), φ2 = −(1 − ε)/(1 + ε) (docs/paper.md §3), and at a root of (epsilonequation)
    s(2 − s) = 1 − a² = q := w²k²/ε, so that X = a² + ε² − 1 = ε² − q = (1 + ε)²(φ1² + 4φ2)/4:
    complex roots (X < 0): ρ² = (1 − ε)/(1 + ε), 1 − ρ = (2ε/(1 + ε))/(1 + ρ);
    real roots: ρ = (|a| + √X)/(1 + ε), 1 − ρ = 2m/(ε + m + √X) with m = min(s, 2 − s) = 1 − |a|.
    m is taken from s where s is away from 0 and 2, else as the small root q/(1 + √(1 − q)) of
    m(2 − m) = q: near a boundary it then inherits ε's relative accuracy, not the rounding of
    ε λ against w or 2 (the root ε ≈ (2 − w)/λ).  Differences are exact (rational arithmetic).
    ``white=False`` (a root of the generalised equation): q = s(2 − s) and m = min(s, 2 − s),
    exactly from the rounded root.
    """
    e = Fraction(eps)
    w = effective_omega2(Fraction(omega2), discretisation)
    s = w + e * Fraction(lam)
    q = w * w * Fraction(k2) / e if white else s * (2 - s)
    x = e * e - q
    if x < 0:
        rho = math.sqrt(float((1 - e) / (1 + e)))
        return float(2 * e / (1 + e)) / (1 + rho)
    if Fraction(1, 4) <= s <= Fraction(7, 4) or not white:
        m = float(min(s, 2 - s))
    else:
        m = float(q) / (1 + math.sqrt(max(0.0, float(1 - q))))
    return 2 * m / (float(e) + m + _sqrt(x))


def _sqrt(x: Fraction) -> float:
    """√x of a rational x >= 0, also beyond the double range of x itself (ε ~ 1/λ, λ tiny)."""
    shift = max(0, (x.numerator.bit_length() - x.denominator.bit_length() - 1000) // 2)
    return math.sqrt(float(x / 4 ** shift)) * 2.0 ** shift


def _condition(coeffs: list[Fraction], root: float, bracket: realroots.Bracket, omega2: float,
               lam: float, discretisation: str) -> str:
    """The stationarity condition the true root fails, in the paper's terms ("" if none):
    ε > 0, 0 < ω² + ελ, ω² + ελ < 2 (ω²/2 for the consistent discretisation), decided exactly."""
    w = effective_omega2(Fraction(omega2), discretisation)
    w_name = "ω²" if discretisation == "paper" else "ω²/2"
    s = float(w + Fraction(root) * Fraction(lam))  # for the message
    if _root_vs(coeffs, root, bracket, 0) <= 0:
        return "ε > 0"
    if lam == 0:
        return "" if w < 2 else f"{w_name}+ελ < 2 (= {s:.6g})"
    if _root_vs(coeffs, root, bracket, -w / Fraction(lam)) <= 0:
        return f"0 < {w_name}+ελ (= {s:.6g})"
    if _root_vs(coeffs, root, bracket, (2 - w) / Fraction(lam)) >= 0:
        return f"{w_name}+ελ < 2 (= {s:.6g})"
    return ""


def _select(roots: tuple[float, ...], admissible: tuple[bool, ...],
            gaps: list[float]) -> int | None:
    """The admissible root with the largest spectral gap (smallest ρ); gaps within 8 ulps
    (relative) tie, and the smaller ε wins."""
    candidates = [i for i, ok in enumerate(admissible) if ok]
    if not candidates:
        return None
    best = max(gaps[i] for i in candidates)
    tied = [i for i in candidates if gaps[i] >= best * (1 - 8 * _ULP)]
    return min(tied, key=lambda i: roots[i])


def solve_epsilon(omega2: float, lam: float, k2: float, discretisation: str = "paper",
                  kappa: float = 0.0, r: float = 0.0) -> EpsilonSolution:
    """Solve (epsilonequation) for ε: every real root, which are admissible, the selected one.

    Parameters
    ----------
    omega2 : ω² > 0, per step² (ω² = β6/(2β9), new-model1).
    lam : λ >= 0, per step (λ = sqrt(E v'² / E (v − v̄)²)); λ = 0 is valid (the cubic degenerates
        to a linear equation, root ω²k²/(2 − ω²) for the printed discretisation).
    k2 : k² > 0, dimensionless (k² = (σ_η² + 2v̄c(1−d))/σ_η², newmainresult).
    discretisation : "paper" (as printed) or "consistent" (docs/paper.md §3).
    kappa, r : the regime-switching drive's persistence κ in (−1, 1) and persistent share r of
        var η in [0, 1] (beyond the paper; module docstring).  κ = 0 or r = 0 (default): the
        paper's (epsilonequation) exactly.

    Every real root is found to a relative 2.3e-13 (see the module's algorithm); roots beyond the
    double range (|ε| > 1.8e308, only for λ below ~1e-308) are dropped.

    Raises
    ------
    SymfallError : invalid input (non-finite, ω² <= 0, λ < 0, k² <= 0, unknown discretisation,
        κ outside (−1, 1), r outside [0, 1]).
    The result may hold no admissible root; :meth:`EpsilonSolution.require_admissible` raises
    :class:`InadmissibleError` then.
    """
    omega2, lam, k2 = _validate(omega2, lam, k2, discretisation)
    kappa, r = _validate_chain(kappa, r)
    white = kappa == 0 or r == 0
    coeffs = (_exact_coefficients(omega2, lam, k2, discretisation) if white else
              _markov_exact_coefficients(omega2, lam, k2, kappa, r, discretisation))
    found = _roots(coeffs)
    roots = tuple(r for r, _ in found)
    conditions = tuple(_condition(coeffs, r, b, omega2, lam, discretisation) for r, b in found)
    admissible = tuple(c == "" for c in conditions)
    gaps = [_spectral_gap(x, omega2, lam, k2, discretisation, white) if ok else 0.0
            for x, ok in zip(roots, admissible)]
    rhos = tuple(1.0 - g if ok else _radius(x, omega2, lam, discretisation)
                 for x, g, ok in zip(roots, gaps, admissible))
    index = _select(roots, admissible, gaps)
    return EpsilonSolution(
        omega2, lam, k2, discretisation, roots, admissible, rhos, conditions,
        roots[index] if index is not None else None, index, tuple(_as_float(c) for c in coeffs),
        kappa, r,
    )


def _radius(eps: float, omega2: float, lam: float, discretisation: str) -> float:
    """ρ of an inadmissible root; inf at ε = −1 exactly (L1 = 1 + ε = 0: no recursion)."""
    return math.inf if eps == -1 else spectral_radius(eps, omega2, lam, discretisation)


def _as_float(c) -> float:
    """An exact coefficient as a float, ±inf beyond the double range (λ near 1e300: λ³ overflows)."""
    try:
        return float(c)
    except OverflowError:
        return math.inf if c > 0 else -math.inf


def k2_for_epsilon(eps: float, omega2: float, lam: float, discretisation: str = "paper",
                   kappa: float = 0.0, r: float = 0.0) -> float:
    """The k² for which ``eps`` solves (epsilonequation) (or the generalised equation of the
    regime drive κ, r): the variance identity γ(0) = σ_η² read for k² with ε held.  The equation
    is P(ε) = P₀(ε) + k² P₁(ε) = 0, affine in k² (ω⁴k² is its only k² term), so
    k² = −P₀(ε)/P₁(ε), with P₀ and P₁ from the derived polynomial at two values of k².  This is
    how a model fitted by the recursion's likelihood (ε from its dynamics) gets its k²."""
    p1 = polynomial_coefficients(omega2, lam, 1.0, discretisation, kappa=kappa, r=r)
    p2 = polynomial_coefficients(omega2, lam, 2.0, discretisation, kappa=kappa, r=r)
    slope = p2 - p1
    base = p1 - slope
    at = np.polynomial.polynomial.polyval
    k2 = -float(at(eps, base)) / float(at(eps, slope))
    if not (math.isfinite(k2) and k2 > 0):
        raise InadmissibleError(f"no k² > 0 makes ε = {eps:.6g} solve the ε equation "
                                f"(ω² = {omega2:.6g}, λ = {lam:.6g}): k² = {k2:.6g}")
    return k2


def with_selected(solution: EpsilonSolution, eps: float) -> EpsilonSolution:
    """``solution`` with the root nearest ``eps`` selected (it must be within 1e-7 relative and
    admissible): the ε a likelihood fit chose, among the roots of its own equation."""
    import dataclasses

    if not solution.roots:
        raise InadmissibleError(solution.failure_reason())
    i = min(range(len(solution.roots)), key=lambda j: abs(solution.roots[j] - eps))
    if abs(solution.roots[i] - eps) > 1e-7 * abs(eps) or not solution.admissible[i]:
        raise InadmissibleError(f"ε = {eps:.10g} is not an admissible root of its equation "
                                f"(roots {', '.join(f'{x:.10g}' for x in solution.roots)})")
    return dataclasses.replace(solution, selected=solution.roots[i], selected_index=i)


__all__ += ["k2_for_epsilon", "with_selected"]
