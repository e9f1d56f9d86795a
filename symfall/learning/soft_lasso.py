r"""The soft Lasso's premise E ζ = 0 measured on a fit, and the refit on the paper's four terms.

**Diagnostics** (:func:`soft_lasso_diagnostics`, docs/paper.md §2).  On the paper's four terms
(``v``, ``ddv``, ``v*ddv``, ``ddv^2``) the ADE's left side is Θb = β9 ω⁴ ζ with
ζ = x² + 2xv − 2cx − 2c(1−d)v and x = v''/ω² (new-model1), so ζ = Θ_P b_P/(β9 ω⁴) row by row
(P the paper's terms).  With ξ = x + (v − v̄), η = v − v̄ and E v'' = 0,
E ζ = E ξ² − E η² − 2v̄c(1−d), so E ζ = 0 is the same as E ξ²/E η² = k² (newmainresult).
Recorded: ``E_zeta_over_sd_zeta`` (sample mean of ζ over its standard deviation),
``k2_formula`` (k² = (σ² + 2v̄c(1−d))/σ², as ``params.k2``), ``xi2_over_eta2_measured``
(the sample E ξ²/E η²), ``coefficients_from`` (``"fit"`` or ``"paper_refit"``: the coefficients
the parameters were derived from) and ``constraint``.

**Refit on the paper's support** (:func:`paper_refit`).  When the nine-term fit keeps a term
outside the paper's four, ω², c, d, k² and admissibility are taken from least squares on the
four terms (b9 = 1; with the soft-Lasso constraint m·b = 0 when the fit had it), and the record
states it: ``reason``, ``extra_terms``, ``coefficients`` (the refit's, all nine names),
``residual_paper`` r₄ and ``residual_fit`` r (both (1/2n)‖Θb‖²), and
``extra_share_of_residual`` = (r₄ − r)/r₄, the share of the four-term refit's residual that the
nine-term fit removes (what the extra terms explain; negative when the penalized nine-term fit
has the larger residual).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..symbolic.expressions import TERM_NAMES
from .lasso import least_squares_on_support
from .library import FIXED_TERM, TERM_SETS

__all__ = ["PAPER_TERMS_ORDER", "extra_terms", "paper_refit", "soft_lasso_diagnostics"]

#: The paper's four terms, in the library's order.
PAPER_TERMS_ORDER: tuple[str, ...] = TERM_SETS["paper"]


def extra_terms(names: Sequence[str], b: np.ndarray) -> list[str]:
    """The terms with a non-zero coefficient outside the paper's four."""
    return [t for j, t in enumerate(names) if t not in PAPER_TERMS_ORDER and b[j] != 0.0]


def paper_refit(g_raw: np.ndarray, names: Sequence[str], b: np.ndarray, means: np.ndarray,
                constraint: str) -> tuple[dict, dict] | None:
    """(coefficients of the four-term refit over all nine names, the ``paper_refit`` record),
    or None when the fit keeps no term outside the paper's four (or lacks one of them).

    The refit is least squares on G_PP (the paper's rows and columns of G; b9 = 1), under
    m_P·b_P = 0 when ``constraint`` is ``"soft-lasso"``.
    """
    extra = extra_terms(names, b)
    if not extra or not all(t in names for t in PAPER_TERMS_ORDER):
        return None
    idx = [list(names).index(t) for t in PAPER_TERMS_ORDER]
    g_pp = g_raw[np.ix_(idx, idx)]
    m_p = np.asarray(means, dtype=float)[idx] if constraint == "soft-lasso" else None
    b_p = least_squares_on_support(g_pp, np.ones(len(idx)), PAPER_TERMS_ORDER.index(FIXED_TERM),
                                   m_p)
    r4 = 0.5 * float(b_p @ g_pp @ b_p)
    r = 0.5 * float(b @ g_raw @ b)
    coefficients = {t: 0.0 for t in TERM_NAMES}
    coefficients.update({t: float(x) for t, x in zip(PAPER_TERMS_ORDER, b_p)})
    record = {
        "reason": ("the nine-term fit keeps terms outside the paper's four (v, ddv, v*ddv, "
                   "ddv^2); omega2, c, d, k2 and admissibility are derived from the "
                   "least-squares refit on those four terms"
                   + (" under the soft-Lasso constraint" if m_p is not None else "")),
        "extra_terms": extra,
        "coefficients": coefficients,
        "residual_paper": r4,
        "residual_fit": r,
        "extra_share_of_residual": (r4 - r) / r4 if r4 > 0 else None,
    }
    return coefficients, record


def soft_lasso_diagnostics(corr, names: Sequence[str], coefficients: dict,
                           params: dict) -> dict | None:
    """E ζ/sd ζ, the k² of the formula and the measured E ξ²/E η² (module docstring), from the
    moments the fit solved with (``corr``, :class:`~symfall.learning.moments.Corrected` over
    ``names``: corrected for the tracking noise), or None when β9, β6 or β3 is zero, a paper
    term is missing from ``names`` or ω², k² are undefined.  ``coefficients`` are those
    ``params`` were derived from (the four-term refit's when there is one)."""
    from ..symbolic.expressions import TERM_NAMES

    betas = params.get("betas") or {}
    omega2, k2 = params.get("omega2"), params.get("k2")
    if (not all(t in names for t in PAPER_TERMS_ORDER) or omega2 is None or k2 is None
            or any(not betas.get(k) for k in ("beta9", "beta6", "beta3"))):
        return None
    rows = [list(names).index(t) for t in PAPER_TERMS_ORDER]
    b_p = np.array([coefficients[t] for t in PAPER_TERMS_ORDER])
    scale = betas["beta9"] * omega2**2
    mean = float(corr.means[rows] @ b_p) / scale
    second = float(b_p @ corr.gram[np.ix_(rows, rows)] @ b_p) / scale**2
    sd = math.sqrt(second - mean**2) if second > mean**2 else 0.0
    mu = dict(zip(TERM_NAMES, np.asarray(corr.means9, dtype=float)))
    vbar, var = float(corr.vbar), float(corr.var)
    xi2 = (mu["ddv^2"] / omega2**2 + 2.0 * (mu["v*ddv"] - vbar * mu["ddv"]) / omega2 + var)
    return {
        "E_zeta_over_sd_zeta": mean / sd if sd > 0 else None,
        "k2_formula": float(k2),
        "xi2_over_eta2_measured": xi2 / var if var > 0 else None,
    }
