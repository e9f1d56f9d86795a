r"""The drive whose regimes the likelihood determined: the two-state chain of its drive memory.

Beyond the paper (docs/paper.md §10).  The recursion's likelihood
(:mod:`symfall.learning.likelihood`) fits, with the recursion and the tracking noise, a drive
with memory: a share r of var η that persists with κ, ρ_η(h) = r κ^|h|.  That is the second-order
law of §7's regime-switching drive η_n = c_n + e_n, c_n the chain's centred part mean
(E[c_{n+1} | c_n] = κ c_n, var c = r σ_η²), e_n white of variance (1 − r) σ_η².  The velocity's
split gives §7's chain parts the *velocity's* slow and fast parts; but the velocity is the
recursion's smoothing of the drive, whose gain at ω = 0 (1/(1 − φ1 − φ2), some 60 on the shipped
benchmark) turns a small persistent step of the drive into a burst: on the benchmark the velocity
parts make r = 0.52 of σ_η², the likelihood r = 0.036.  A chain over the velocity's parts
therefore moves the level far too much; a chain whose (κ, r) are the likelihood's has the
likelihood's autocovariance exactly.

:func:`memory_parts` builds that drive as a two-part superposition the simulator already draws
(``mixture.noise`` "markov"): the weight w of the low part the split's, the mean and the variance
σ_η² those of the velocity's parts (v̄ and σ_η² as for the paper's drive), the parts' means
m_low = v̄ − (1 − w) Δ and m_high = v̄ + w Δ with w(1 − w)Δ² = r σ_η² (so the persistent share of
the superposition is r), and both parts of variance (1 − r) σ_η² (the white part's; its split
between the parts is a choice the second-order law cannot make: equal).  The chain's persistence
is the likelihood's κ, so P(low → high) = (1 − w)(1 − κ), P(high → low) = w(1 − κ): mean dwell
times 1/q in the high part and 1/p in the low one [steps].  The triangular parts are symmetric
(their midpoints the means).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ..errors import SymfallError

__all__ = ["memory_parts", "memory_chain"]


def _memory(model, where: str) -> tuple[float, float, Mapping]:
    """(κ, r, the likelihood's record) of a likelihood model whose drive has memory."""
    lik = (model.extra.get("estimators") or {}).get("likelihood")
    if not isinstance(lik, Mapping) or not isinstance(lik.get("values"), Mapping):
        raise SymfallError(f"{where} has no likelihood fit (estimators.likelihood): the drive "
                           "memory's regimes need symfall fit's default estimator")
    drive = lik.get("drive") or {}
    values = lik["values"]
    kappa, r = values.get("kappa"), values.get("r")
    if not drive.get("memory") or not all(isinstance(x, (int, float)) and math.isfinite(x)
                                          for x in (kappa, r)) or not 0 < r < 1:
        why = drive.get("why") or "the likelihood has no drive memory"
        raise SymfallError(f"{where}: {why}; the drive memory's regimes need a drive with memory "
                           "(use --drive iid, markov or semi-markov)")
    if not 0 <= kappa < 1:
        raise SymfallError(f"{where}: the drive memory's κ = {kappa:.6g} is not in [0, 1): an "
                           "alternating memory is no regime chain")
    return float(kappa), float(r), lik


def memory_parts(model, where: str = "model") -> dict[str, Any]:
    """The ``parts`` (weight, m1, var1, m2, var2, range1, range2) of the drive memory's
    superposition (module docstring), from the model's ``parts`` (the split's weight and the
    velocity's part moments) and its likelihood's κ and r."""
    kappa, r, _ = _memory(model, where)
    parts = model.parts or {}
    try:
        w = float(parts["weight"])
        m1, v1, m2, v2 = (float(parts[k]) for k in ("m1", "var1", "m2", "var2"))
    except (KeyError, TypeError, ValueError):
        raise SymfallError(f"{where}: parts needs weight, m1, var1, m2 and var2") from None
    if not 0 < w < 1:
        raise SymfallError(f"{where}: parts.weight must be in (0, 1), got {w!r}")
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
    """The chain of the drive memory's regimes: κ the likelihood's, with its standard error and
    whether the likelihood determined it, for :func:`symfall.mixtures.objects.mixture_object`."""
    kappa, _, lik = _memory(model, where)
    se = (lik.get("se") or {}).get("kappa")
    undetermined = lik.get("undetermined") or []
    return {"kappa": kappa, "estimator": "likelihood drive memory",
            "se": se if isinstance(se, (int, float)) and math.isfinite(se) else None,
            "determined": "kappa" not in undetermined}
