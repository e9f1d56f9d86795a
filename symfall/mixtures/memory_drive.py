r"""The drive's regimes, read through the recursion: a two-state chain that the data determine.

Beyond the paper (docs/paper.md §10).  §7's regime-switching drive η_n = c_n + e_n has c_n the
chain's centred part mean (E[c_{n+1} | c_n] = κ c_n, var c = r σ_η²) and e_n white of variance
(1 − r) σ_η², so ρ_η(h) = r κ^|h|.  §7 takes the chain's parts to be the *velocity's* slow and
fast parts; but the velocity is the recursion's smoothing of the drive, whose gain at ω = 0,
1/(1 − φ1 − φ2), is some 60 on the shipped benchmark: a chain over the velocity's parts moves
the level sixty times too far, and its persistent share (0.52 of σ_η² there) makes the simulated
acf and bursts far from the data's.

Here the drive's regimes are the velocity's parts read back through the recursion
(φ1, φ2 the likelihood's, :mod:`symfall.learning.likelihood`):

* the step between the regimes' drive levels is the one whose steady response is the step
  between the velocity's parts, Δ_u = (m_high − m_low)(1 − φ1 − φ2) (the recursion x_{n+1} =
  φ1 x_n + φ2 x_{n−1} + u_n settles at u/(1 − φ1 − φ2));
* the white part's variance is the one whose response is the parts' own variance within them,
  v_e = (w var_low + (1 − w) var_high)/G, G = γ(0)/σ_u² the recursion's variance gain;
* so the persistent share is r = w(1 − w)Δ_u² / (w(1 − w)Δ_u² + v_e) (0.067 on the benchmark's
  first 70 %, where the likelihood's own drive memory, a second-order fit, has 0.036);
* the chain's persistence is the likelihood's κ (fitted with the recursion and the tracking
  noise), the low share w the split's: P(low → high) = (1 − w)(1 − κ), P(high → low) = w(1 − κ).

:func:`memory_parts` writes that drive as a two-part superposition the simulator already draws
(``mixture.noise`` "markov"): the weight w, the mean and the variance σ_η² those of the
velocity's parts (v̄ and σ_η² as for the paper's drive), the parts' means
m_low = v̄ − (1 − w) Δ and m_high = v̄ + w Δ with w(1 − w)Δ² = r σ_η², both parts of variance
(1 − r) σ_η² (how the white part divides between the regimes the recursion's gains cannot say:
equally); ε is the likelihood's (held) and k² the generalised variance identity's at κ and r
(:mod:`symfall.mixtures.held_epsilon`), so the simulated variance is σ_η² and the simulated
autocovariance that of the recursion driven by ρ_η(h) = r κ^|h|.  The triangular parts are
symmetric (their midpoints the means).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ..errors import SymfallError

__all__ = ["memory_parts", "memory_chain", "regime_share"]


def _memory(model, where: str) -> tuple[float, float, Mapping]:
    """(κ, r, the likelihood's record) of a likelihood model whose drive has memory."""
    lik = (model.extra.get("estimators") or {}).get("likelihood")
    if not isinstance(lik, Mapping) or not isinstance(lik.get("values"), Mapping):
        raise SymfallError(f"{where} has no likelihood fit (estimators.likelihood): the drive's "
                           "regimes need symfall fit's default estimator")
    drive = lik.get("drive") or {}
    values = lik["values"]
    kappa, r = values.get("kappa"), values.get("r")
    if not drive.get("memory") or not all(isinstance(x, (int, float)) and math.isfinite(x)
                                          for x in (kappa, r)) or not 0 < r < 1:
        why = drive.get("why") or "the likelihood has no drive memory"
        raise SymfallError(f"{where}: {why}; the drive's regimes need a drive with memory "
                           "(use --drive iid, markov or semi-markov)")
    if not 0 <= kappa < 1:
        raise SymfallError(f"{where}: the drive's memory κ = {kappa:.6g} is not in [0, 1): an "
                           "alternating memory is no regime chain")
    return float(kappa), float(r), lik


def _parts(model, where: str) -> tuple[float, float, float, float, float]:
    """(w, m1, var1, m2, var2) of the model's ``parts``: the split's weight and the velocity's
    part moments."""
    parts = model.parts or {}
    try:
        w, m1, v1, m2, v2 = (float(parts[k]) for k in ("weight", "m1", "var1", "m2", "var2"))
    except (KeyError, TypeError, ValueError):
        raise SymfallError(f"{where}: parts needs weight, m1, var1, m2 and var2") from None
    if not 0 < w < 1:
        raise SymfallError(f"{where}: parts.weight must be in (0, 1), got {w!r}")
    return w, m1, v1, m2, v2


def regime_share(model, where: str = "model") -> float:
    """r = w(1 − w)Δ_u² / (w(1 − w)Δ_u² + v_e) of the model's parts read through its recursion
    (module docstring): Δ_u = (m_high − m_low)(1 − φ1 − φ2), v_e the parts' pooled variance
    over the recursion's variance gain G = (1 − φ2)/((1 + φ2)((1 − φ2)² − φ1²))."""
    _, _, lik = _memory(model, where)
    try:
        phi1, phi2 = (float(lik["values"][k]) for k in ("phi1", "phi2"))
    except (KeyError, TypeError, ValueError):
        raise SymfallError(f"{where}: the drive's regimes need the likelihood's phi1 and "
                           "phi2") from None
    w, m1, v1, m2, v2 = _parts(model, where)
    gain = (1 - phi2) / ((1 + phi2) * ((1 - phi2) ** 2 - phi1 ** 2))
    level = w * (1 - w) * ((m2 - m1) * (1 - phi1 - phi2)) ** 2
    white = (w * v1 + (1 - w) * v2) / gain
    if not (math.isfinite(gain) and gain > 0 and level > 0 and white > 0):
        raise SymfallError(f"{where}: the parts cannot be read through the recursion (gain "
                           f"{gain:.6g}, level {level:.6g}, white part {white:.6g})")
    return level / (level + white)


def memory_parts(model, where: str = "model") -> dict[str, Any]:
    """The ``parts`` (weight, m1, var1, m2, var2, range1, range2) of the drive's regimes
    (module docstring), from the model's ``parts`` (the split's weight and the velocity's part
    moments) read through its likelihood's recursion (:func:`regime_share`)."""
    r = regime_share(model, where)
    w, m1, v1, m2, v2 = _parts(model, where)
    mean = w * m1 + (1 - w) * m2
    sigma2 = w * v1 + (1 - w) * v2 + w * (1 - w) * (m2 - m1) ** 2
    if not (math.isfinite(sigma2) and sigma2 > 0):
        raise SymfallError(f"{where}: the parts' variance σ_η² = {sigma2!r} is not > 0")
    delta = math.sqrt(r * sigma2 / (w * (1 - w)))
    lo, hi = mean - (1 - w) * delta, mean + w * delta
    var = (1 - r) * sigma2
    half = math.sqrt(6 * var)  # a symmetric triangular law's half support: var = half²/6
    return {"weight": w, "m1": lo, "var1": var, "m2": hi, "var2": var,
            "range1": [lo - half, lo + half], "range2": [hi - half, hi + half]}


def memory_chain(model, where: str = "model") -> dict[str, Any]:
    """The chain of the drive's regimes: κ the likelihood's, with its standard error and
    whether the likelihood determined it, and the likelihood's own persistent share
    (``r_likelihood``, beside the r the parts give), for
    :func:`symfall.mixtures.objects.mixture_object`."""
    kappa, r, lik = _memory(model, where)
    se = (lik.get("se") or {}).get("kappa")
    undetermined = lik.get("undetermined") or []
    return {"kappa": kappa, "estimator": "likelihood drive memory",
            "se": se if isinstance(se, (int, float)) and math.isfinite(se) else None,
            "determined": "kappa" not in undetermined, "r_likelihood": r}
