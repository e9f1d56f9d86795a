r"""The selected root of (epsilonequation) for many (ω², λ, k²) at once: :func:`selected_epsilons`.

A bootstrap asks for the selected ε of hundreds of replicates; :func:`~symfall.symbolic.epsilon.solve_epsilon`
brackets every root in exact rational arithmetic, about 10 ms each.  Here the paper's noise
(white: the cubic P(ε) of :func:`~symfall.symbolic.epsilon.polynomial_coefficients`) is solved
for all replicates together: the roots as the eigenvalues of the companion matrices, the real
ones polished by Newton's method in double precision, admissible when ε > 0 and
0 < w + ελ < 2 (w = ω², or ω²/2 for the consistent discretisation), the one with the smallest
spectral radius of the AR(2) step selected (the smaller ε on a tie), as ``solve_epsilon``
selects.  Where that could decide otherwise than the exact solver — a root near an
admissibility boundary or near another root, two admissible roots of nearly one radius, a root
whose imaginary part is neither clearly zero nor clearly not, λ = 0 — the replicate is solved by
``solve_epsilon`` itself.  The roots agree with the exact solver's to about 1e-14 relative.
"""

from __future__ import annotations

import numpy as np

from .derivations import effective_omega2
from .epsilon import polynomial_coefficients, solve_epsilon

__all__ = ["selected_epsilons"]

#: Relative margins within which the exact solver decides instead: between two roots or two
#: radii, and between w + ελ and the admissibility bounds 0 and 2 (a few hundred times the
#: rounding of w + ελ: the root ε ≈ (2 − w)/λ sits just below 2, decided right in doubles).
_CLOSE, _BOUND = 1e-7, 1e-12


def _batch_roots(coeffs: np.ndarray) -> np.ndarray:
    """The complex roots of the cubics (B, 4) (ascending coefficients), by companion matrices."""
    c = coeffs / coeffs[:, 3:4]
    comp = np.zeros((coeffs.shape[0], 3, 3))
    comp[:, 1, 0] = comp[:, 2, 1] = 1.0
    comp[:, :, 2] = -c[:, :3]
    return np.linalg.eigvals(comp)


def _polish(coeffs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Three Newton steps on P (B, 4) from the real roots x (B, 3)."""
    a0, a1, a2, a3 = (coeffs[:, i:i + 1] for i in range(4))
    for _ in range(3):
        f = ((a3 * x + a2) * x + a1) * x + a0
        d = (3 * a3 * x + 2 * a2) * x + a1
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(d != 0, f / d, 0.0)
        x = x - step
    return x


def _radius(eps: np.ndarray, s: np.ndarray) -> np.ndarray:
    """ρ of the AR(2) step, φ1 = 2(1 − s)/(1 + ε), φ2 = −(1 − ε)/(1 + ε)."""
    phi1, phi2 = 2 * (1 - s) / (1 + eps), -(1 - eps) / (1 + eps)
    disc = phi1 * phi1 + 4 * phi2
    with np.errstate(invalid="ignore"):
        return np.where(disc < 0, np.sqrt(np.abs(phi2)), (np.abs(phi1) + np.sqrt(np.abs(disc))) / 2)


def _select(roots: np.ndarray, w: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(selected ε or NaN, whether the exact solver must decide) of each replicate's roots."""
    real = np.abs(roots.imag) <= 1e-12 * np.maximum(np.abs(roots.real), 1e-300)
    unclear = (~real) & (np.abs(roots.imag) <= 1e-5 * np.abs(roots.real))
    eps = np.where(real, roots.real, np.nan)
    s = w[:, None] + eps * lam[:, None]
    near = (np.abs(eps) < 1e-300) | (np.abs(s) < _BOUND) | (np.abs(s - 2) < _BOUND)
    ok = real & (eps > 0) & (s > 0) & (s < 2)
    rho = np.where(ok, _radius(eps, s), np.inf)
    best = np.min(rho, axis=1)
    tie = np.sum(ok & (rho <= best[:, None] * (1 + _CLOSE)), axis=1) > 1
    sorted_eps = np.sort(np.where(real, eps, np.inf), axis=1)
    with np.errstate(invalid="ignore"):
        gap = np.diff(sorted_eps, axis=1)
        twins = np.any(np.isfinite(gap) & (np.abs(gap) <= _CLOSE * np.abs(sorted_eps[:, 1:])),
                       axis=1)
    pick = np.argmin(rho, axis=1)
    chosen = np.where(np.isfinite(best), eps[np.arange(eps.shape[0]), pick], np.nan)
    doubt = np.any(unclear | (real & near), axis=1) | tie | twins
    return chosen, doubt


def selected_epsilons(omega2, lam, k2, discretisation: str = "paper") -> np.ndarray:
    """The selected ε (:attr:`~symfall.symbolic.epsilon.EpsilonSolution.selected`) of each
    (ω², λ, k²) (arrays of one shape), NaN where the inputs are not finite with ω² > 0, k² > 0,
    λ ≥ 0, or no root is admissible (module docstring)."""
    from ..errors import SymfallError

    w2, la, kk = (np.asarray(x, dtype=float) for x in (omega2, lam, k2))
    out = np.full(w2.shape, np.nan)
    flat = [i for i in np.ndindex(w2.shape) if np.isfinite(w2[i]) and np.isfinite(la[i])
            and np.isfinite(kk[i]) and w2[i] > 0 and kk[i] > 0 and la[i] >= 0]
    cubic = [i for i in flat if la[i] > 0]
    exact = [i for i in flat if la[i] == 0]
    if cubic:
        coeffs = np.array([polynomial_coefficients(float(w2[i]), float(la[i]), float(kk[i]),
                                                   discretisation) for i in cubic])
        roots = _batch_roots(coeffs)
        roots = np.where(np.abs(roots.imag) <= 1e-12 * np.abs(roots.real),
                         _polish(coeffs, roots.real) + 0j, roots)
        w = np.array([float(effective_omega2(float(w2[i]), discretisation)) for i in cubic])
        chosen, doubt = _select(roots, w, np.array([la[i] for i in cubic]))
        for i, x, unsure in zip(cubic, chosen, doubt):
            if unsure:
                exact.append(i)
            else:
                out[i] = x
    for i in exact:
        try:
            sel = solve_epsilon(float(w2[i]), float(la[i]), float(kk[i]), discretisation).selected
        except SymfallError:
            sel = None
        out[i] = np.nan if sel is None else sel
    return out
