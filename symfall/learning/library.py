r"""The library matrix Θ and its Gram matrix G = ΘᵀΘ/n, the data the L1 fit sees.

Each row of Θ is one interior sample of a trajectory (:class:`~symfall.series.differences.Derivatives`),
each column one of the nine quadric terms θ_j(v, v', v'') of (model-equation), built by
:func:`symfall.symbolic.library_terms` (v in the data's unit, v' per step, v'' per step²).  The fit
needs only G, a len(terms) × len(terms) matrix whatever the number n of rows.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import SymfallError
from ..series.differences import Derivatives
from ..symbolic.expressions import TERM_NAMES, library_terms
from .stationarity import MIN_TRAJECTORY

__all__ = ["TERM_SETS", "FIXED_TERM", "library_matrix", "library_gram", "gram_matrix",
           "minimum_samples"]

#: Library term sets: the full nine-term library and the paper's four-term compressed model.
TERM_SETS: dict[str, tuple[str, ...]] = {
    "all": TERM_NAMES,
    "paper": ("v", "ddv", "v*ddv", "ddv^2"),
}
#: The term whose coefficient is normalized to one (b9 = 1, the coefficient of ``ddv^2``).
FIXED_TERM: str = "ddv^2"


def library_matrix(d: Derivatives, terms: Sequence[str] = TERM_NAMES) -> np.ndarray:
    """Θᵀ: the library columns as rows, shape (len(terms), n) (C-contiguous, fast to multiply).

    The terms are computed by :func:`symfall.symbolic.library_terms` — the same function that
    builds the CasADi expressions — applied to numpy arrays (vectorised over the n rows).
    """
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is refused by gram_matrix
        cols = dict(zip(TERM_NAMES, library_terms(d.v, d.dv, d.ddv)))
    out = np.empty((len(terms), d.n))
    for i, name in enumerate(terms):
        out[i] = cols[name]
    return out


def library_gram(theta: np.ndarray, d: Derivatives) -> np.ndarray:
    """G = ΘᵀΘ/n from Θᵀ (:func:`library_matrix` of ``d``), symmetrized; refuses an overflow."""
    if d.n == 0:
        raise SymfallError("no library rows to fit")
    with np.errstate(over="ignore", invalid="ignore"):
        g = theta @ theta.T / d.n
    if not np.all(np.isfinite(g)):
        raise SymfallError("the library's products overflow (velocities or derivatives too large "
                           f"for double precision, |v| up to {np.max(np.abs(d.v)):.3g}): rescale "
                           "the series (another velocity unit)")
    return 0.5 * (g + g.T)


def gram_matrix(d: Derivatives, terms: Sequence[str] = TERM_NAMES) -> np.ndarray:
    """G = ΘᵀΘ/n over the chosen terms (len(terms) × len(terms))."""
    if d.n == 0:
        raise SymfallError("no library rows to fit")
    return library_gram(library_matrix(d, terms), d)


def minimum_samples(terms: str | Sequence[str] = "all", n_groups: int = 1) -> int:
    """The fewest samples the fit truly needs.

    With p free coefficients (8 for the nine-term library, 3 for the paper's four terms) the
    least-squares problem needs p + 1 library rows (p to determine the coefficients and one
    residual degree of freedom), and each trajectory loses 2 samples to the central differences
    and needs :data:`~symfall.learning.stationarity.MIN_TRAJECTORY` = 4 samples for the
    diagnostics' unit-root regression.
    """
    names = TERM_SETS[terms] if isinstance(terms, str) else tuple(terms)
    rows = len(names)  # p + 1 with p = len(names) − 1 free coefficients
    return max(rows + 2 * n_groups, MIN_TRAJECTORY * n_groups)
