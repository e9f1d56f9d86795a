"""The paper's estimator's parameters at a given tracking-noise level, and their sensitivity.

The four-term fit's moments are polynomials in the noise variance σ² (:mod:`symfall.learning.
moments`), so the paper's ω², c, d, k², λ and ε can be had at any σ² from the same sums:
:func:`parameters_at` at one level, :func:`sensitivity` at σ̂² ± one standard error and with no
correction (what the report's noise table shows); :func:`epsilon_of` the selected root of the
ε equation (epsilonequation) of a parameter set.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError
from ..series.noise import NoiseModel
from .library import FIXED_TERM, TERM_SETS
from .moments import LibraryMoments
from .options import FitOptions

__all__ = ["epsilon_of", "parameters_at", "sensitivity"]


def epsilon_of(params: dict, discretisation: str) -> float | None:
    """The selected root of the paper's ε equation (epsilonequation), or None."""
    from ..symbolic.epsilon import solve_epsilon

    if params.get("omega2") is None or params.get("k2") is None or params.get("lam") is None:
        return None
    try:
        return solve_epsilon(params["omega2"], params["lam"], params["k2"], discretisation).selected
    except SymfallError:
        return None


def parameters_at(moments: LibraryMoments, sigma2: float, options: FitOptions) -> dict:
    """ω², c, d, k², λ, ε of the four-term least squares (β9 = 1, the options' constraint) on
    the moments corrected at ``sigma2`` (None for what is undefined or inadmissible)."""
    from .intervals import constrained_fit, paper_parameters

    corr = moments.at(sigma2)
    idx = [moments.names.index(t) for t in TERM_SETS["paper"]] \
        if all(t in moments.names for t in TERM_SETS["paper"]) else None
    if idx is None:
        return {}
    gram, means = corr.gram[np.ix_(idx, idx)], corr.means[idx]
    b = constrained_fit(gram, means if options.constraint == "soft-lasso" else None,
                        TERM_SETS["paper"].index(FIXED_TERM))
    p = {k: float(v) for k, v in paper_parameters(b, corr, TERM_SETS["paper"]).items()}
    p = {k: (v if math.isfinite(v) else None) for k, v in p.items()}
    ok = p["omega2"] is not None and p["omega2"] > 0 and p["k2"] is not None and p["k2"] > 0
    p["epsilon"] = epsilon_of(p, options.discretisation) if ok else None
    return p


def sensitivity(moments: LibraryMoments, noise: NoiseModel, options: FitOptions) -> dict:
    """ω², c, d, k², λ, ε at the noise level σ̂² − se, σ̂², σ̂² + se and with no correction."""
    levels = {"uncorrected": 0.0, "estimate": noise.variance}
    if noise.method == "estimated" and noise.variance_se > 0:
        raw = float(noise.details.get("variance_raw", noise.variance))
        levels["minus_se"] = max(raw - noise.variance_se, 0.0)
        levels["plus_se"] = max(raw + noise.variance_se, 0.0)
    return {name: {"variance": s2, **parameters_at(moments, s2, options)}
            for name, s2 in levels.items()}
