r"""The ε solver of (epsilonequation).

The ε equation is derived from the recursion in :mod:`symfall.symbolic.derivations` (never typed in): its
polynomial form P(ε) = 0 is, for the printed discretisation, 8 times the paper's
(2 − ω² − ελ)(ω² + ελ)ε − ω⁴k² = 0, a cubic in ε (a quadratic when λ = 0).

Algorithm
---------
1. The coefficients of P come from one CasADi Function of (ω², λ, k²).
2. Every root of P is seeded by the eigenvalues of its companion matrix (numpy), the real ones
   (up to a relative imaginary part of 1e-7) are polished with CasADi's Newton ``rootfinder`` on
   P itself, and duplicates merged.
3. Each real root is judged: admissible iff ε > 0 and the recursion's AR(2) characteristic
   polynomial z² − φ1 z − φ2 has both roots inside the unit circle (spectral radius ρ < 1); for
   the printed discretisation this is the region ε > 0, 0 < ω² + ελ < 2.
4. The selected root is the admissible one with the smallest spectral radius: the fastest-mixing
   recursion (docs/paper.md §3: the other admissible root tends to put a characteristic root near −1).

Units: ω² per step², λ per step, ε and k² dimensionless.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import expressions as sym
from .derivations import epsilon_polynomial, epsilon_polynomial_function
from ..errors import InadmissibleError, SymfallError

__all__ = ["EpsilonSolution", "solve_epsilon", "spectral_radius", "ar2_spectral_radius",
           "polynomial_coefficients"]

_IMAG_TOL = 1e-7


@dataclass(frozen=True)
class EpsilonSolution:
    """Every real root of the ε equation, judged, and the selected one.

    Attributes
    ----------
    roots : real roots ε of (epsilonequation), ascending.
    admissible : for each root, whether ε > 0 and the recursion is stationary (ρ < 1).
    spectral_radius : for each root, ρ = max |z| over the roots of z² − φ1 z − φ2.
    conditions : for each root, the stationarity condition it fails ("" if admissible).
    selected : the admissible root with the smallest ρ (None when none is admissible).
    selected_index : its index in ``roots`` (None when none is admissible).
    coefficients : P(ε)'s coefficients, ascending powers (the derived polynomial).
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
    if discretisation not in sym.DISCRETISATIONS:
        raise SymfallError(f"unknown discretisation {discretisation!r}; choose "
                           f"{' or '.join(sym.DISCRETISATIONS)}")
    return omega2, lam, k2


def polynomial_coefficients(omega2: float, lam: float, k2: float,
                            discretisation: str = "paper") -> np.ndarray:
    """P(ε)'s coefficients, ascending powers of ε, from the derived ε equation."""
    return np.asarray(epsilon_polynomial_function(discretisation)(omega2, lam, k2)).ravel()


@functools.lru_cache(maxsize=None)
def _newton(discretisation: str) -> ca.Function:
    poly, eps, omega2, lam, k2 = epsilon_polynomial(discretisation)
    scale = ca.SX.sym("scale")  # size of P's terms near the root: makes the tolerance relative
    return ca.rootfinder(
        f"epsilon_newton_{discretisation}", "newton",
        {"x": eps, "p": ca.vertcat(omega2, lam, k2, scale), "g": poly / scale},
        {"error_on_fail": False, "abstol": 1e-15, "abstolStep": 0.0, "max_iter": 60,
         "show_eval_warnings": False},
    )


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


def _condition(eps: float, omega2: float, lam: float, rho: float, discretisation: str) -> str:
    """The stationarity condition a root fails, in the paper's terms ("" if none)."""
    w = omega2 if discretisation == "paper" else omega2 / 2
    w_name = "ω²" if discretisation == "paper" else "ω²/2"
    if not eps > 0:
        return "ε > 0"
    s = w + eps * lam
    if not s > 0:
        return f"0 < {w_name}+ελ (= {s:.6g})"
    if not s < 2:
        return f"{w_name}+ελ < 2 (= {s:.6g})"
    if not rho < 1:  # on the boundary within rounding
        return f"spectral radius < 1 (= {rho:.6g})"
    return ""


def _real_roots(coeffs: np.ndarray) -> list[float]:
    """Real roots of the ascending-coefficient polynomial, seeded by companion eigenvalues."""
    c = np.asarray(coeffs, dtype=float)
    if not np.any(c):
        return []
    # degenerate leading terms: exactly zero for λ = 0; so small (λ below ~1e-150) that the
    # monic form overflows, i.e. a root beyond the floating-point range, which is dropped
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        while c.size > 1 and (c[-1] == 0 or not np.all(np.isfinite(c[:-1] / c[-1]))):
            c = c[:-1]
    degree = c.size - 1
    if degree < 1:
        return []
    monic = c[:-1] / c[-1]
    companion = np.zeros((degree, degree))
    companion[1:, :-1] = np.eye(degree - 1)
    companion[:, -1] = -monic
    eig = np.linalg.eigvals(companion)
    return [float(z.real) for z in eig if abs(z.imag) <= _IMAG_TOL * max(1.0, abs(z))]


def solve_epsilon(omega2: float, lam: float, k2: float,
                  discretisation: str = "paper") -> EpsilonSolution:
    """Solve (epsilonequation) for ε: every real root, which are admissible, the selected one.

    Parameters
    ----------
    omega2 : ω² > 0, per step² (ω² = β6/(2β9), new-model1).
    lam : λ >= 0, per step (λ = sqrt(E v'² / E (v − v̄)²)); λ = 0 is valid (the cubic degenerates).
    k2 : k² > 0, dimensionless (k² = (σ_η² + 2v̄c(1−d))/σ_η², newmainresult).
    discretisation : "paper" (as printed) or "consistent" (docs/paper.md §3).

    Raises
    ------
    SymfallError : invalid input (non-finite, ω² <= 0, λ < 0, k² <= 0, unknown discretisation).
    The result may hold no admissible root; :meth:`EpsilonSolution.require_admissible` raises
    :class:`InadmissibleError` then.
    """
    omega2, lam, k2 = _validate(omega2, lam, k2, discretisation)
    coeffs = polynomial_coefficients(omega2, lam, k2, discretisation)
    newton = _newton(discretisation)
    polished: list[float] = []
    residual = np.polynomial.polynomial.Polynomial(coeffs)
    magnitude = np.polynomial.polynomial.Polynomial(np.abs(coeffs))
    for seed in _real_roots(coeffs):
        root = float(newton(seed, [omega2, lam, k2, magnitude(abs(seed)) or 1.0]))
        if not (math.isfinite(root) and abs(residual(root)) <= abs(residual(seed))
                and abs(root - seed) <= 1e-2 * max(1.0, abs(seed))):
            root = seed  # Newton did not improve on the eigenvalue (e.g. a double root)
        if all(abs(root - r) > 1e-9 * max(1.0, abs(r)) for r in polished):
            polished.append(root)
    polished.sort()
    rhos = tuple(spectral_radius(r, omega2, lam, discretisation) for r in polished)
    conditions = tuple(_condition(r, omega2, lam, rho, discretisation)
                       for r, rho in zip(polished, rhos))
    admissible = tuple(c == "" for c in conditions)
    candidates = [i for i, ok in enumerate(admissible) if ok]
    index = min(candidates, key=lambda i: rhos[i]) if candidates else None
    return EpsilonSolution(
        omega2, lam, k2, discretisation, tuple(polished), admissible, rhos, conditions,
        polished[index] if index is not None else None, index, tuple(float(x) for x in coeffs),
    )
