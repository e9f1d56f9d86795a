r"""The regime-switching noise: a two-state Markov chain over the superposition's parts (beyond the paper).

Beyond the paper.  The part of draw n is s_n ∈ {low (the first part, index 0), high (index 1)};
the chain keeps the superposition's weight w as its stationary share of the low part, and its one
new parameter is the persistence κ = 1 − p − q, p = P(low → high) = (1 − w)(1 − κ),
q = P(high → low) = w(1 − κ), admissible for max(−w/(1−w), −(1−w)/w) ≤ κ < 1.  κ = 0 is the
paper's iid mixture.

The draw (the stream contract of :mod:`symfall.mixtures.sampling`, unchanged: three doubles
u0, u1, u2 per draw, no extra uniform; the chain reuses u0):

* the first draw of a trajectory: low iff ``u0 < w`` (the stationary start);
* every later draw, given the previous draw's part:
  previous low: low iff ``u0 < w + (1 - w) * kappa`` (= 1 − p);
  previous high: low iff ``u0 < w - w * kappa`` (= q);

each threshold evaluated as written (IEEE double).  Then V from the chosen part with (u1, u2)
exactly as today, and η = V − E V.  At κ = 0 both thresholds are exactly w, so the draw is the
iid draw bit for bit.

:func:`chain_states` is the reference (numpy) implementation of the part sequence, vectorised:
for κ ≥ 0 a draw with u0 < min threshold is low and one with u0 ≥ max threshold is high whatever
the previous part, and between the two thresholds the part is the previous one (κ ≥ 0) or the
other one (κ < 0); so the parts are a forward fill (with a parity flip for κ < 0) from the last
forced draw.  :func:`sample_chain` draws V for one trajectory.
"""

from __future__ import annotations

import math

import numpy as np

from .sampling import parts_transform, sample_count
from ..checks import generator
from ..errors import SymfallError

__all__ = ["chain_parameters", "chain_states", "chain_transform", "sample_chain",
           "persistent_share"]


def chain_parameters(weight: float, kappa: float) -> dict:
    """{"kappa": κ, "p": p, "q": q} for stationary share w; SymfallError if κ is not admissible."""
    w = float(weight)
    if not (math.isfinite(w) and 0 < w < 1):
        raise SymfallError(f"the chain's weight w must be in (0, 1), got {weight!r}")
    if isinstance(kappa, bool):
        raise SymfallError(f"the chain's persistence κ must be a number, got {kappa!r}")
    try:
        k = float(kappa)
    except (TypeError, ValueError):
        raise SymfallError(f"the chain's persistence κ must be a number, got {kappa!r}") from None
    lo = max(-w / (1 - w), -(1 - w) / w)
    if not (math.isfinite(k) and lo <= k < 1):
        raise SymfallError(f"the chain's persistence κ must be in [{lo:.6g}, 1) for w = {w:.6g} "
                           f"(so that p, q are probabilities), got {kappa!r}")
    return {"kappa": k, "p": (1 - w) * (1 - k), "q": w * (1 - k)}


def chain_states(u0, weight: float, kappa: float, previous: bool | None = None) -> np.ndarray:
    """The part of each draw of one trajectory (True: low, the first part) from its u0's.

    ``previous`` is the part of the draw before ``u0[0]`` (True: low) when these draws continue a
    trajectory (a later chunk of its stream); None (the default) starts the trajectory, from the
    stationary law (low iff u0 < w)."""
    u0 = np.asarray(u0, dtype=float).ravel()
    w, k = float(weight), chain_parameters(weight, kappa)["kappa"]
    n = u0.size
    if n == 0:
        return np.zeros(0, dtype=bool)
    t_low = w + (1 - w) * k   # previous low: low iff u0 < t_low
    t_high = w - w * k        # previous high: low iff u0 < t_high
    lo, hi = min(t_low, t_high), max(t_low, t_high)
    forced = (u0 < lo) | (u0 >= hi)
    forced[0] = True
    value = u0 < lo
    if previous is None:
        value[0] = u0[0] < w  # the stationary start
    else:
        value[0] = u0[0] < (t_low if previous else t_high)
    idx = np.maximum.accumulate(np.where(forced, np.arange(n), 0))
    states = value[idx]
    if k < 0:  # between the thresholds the part alternates
        states = states ^ ((np.arange(n) - idx) % 2 == 1)
    return states


def chain_transform(u, weight: float, kappa: float, family: str, params,
                    previous: bool | None = None) -> np.ndarray:
    """V for uniforms ``u`` (n × 3) of one trajectory: the chain's parts from u0, then each part's
    map of (u1, u2) (``params`` the two parts' parameter tuples, as for
    :func:`symfall.mixtures.sampling.part_transform`; ``previous`` as for :func:`chain_states`)."""
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != 3:
        raise SymfallError(f"chain_transform needs u of shape (n, 3), got {u.shape}")
    return parts_transform(u, chain_states(u[:, 0], weight, kappa, previous), family, params)


def sample_chain(mix, kappa: float, n, rng=None) -> np.ndarray:
    """n draws V of one trajectory [velocity] of the superposition ``mix`` with the chain's parts
    (``rng.random((n, 3))``, as :meth:`Superposition.sample`; κ = 0 gives its numbers exactly)."""
    n = sample_count(n)
    u = generator(rng).random((n, 3))
    return chain_transform(u, mix.weight, kappa, mix.family, (mix.first.params, mix.second.params))


def persistent_share(mix) -> float:
    """r = var c / var η = w(1 − w)(m_high − m_low)² / σ_η², the part means' share of var η."""
    w = mix.weight
    m1, m2 = float(mix.first.mean), float(mix.second.mean)
    return float(w * (1 - w) * (m2 - m1) ** 2 / float(mix.variance))
