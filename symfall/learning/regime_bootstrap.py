r"""The parametric bootstrap of the regimes' joint model (:mod:`symfall.learning.regimes`).

From the fitted model: trajectories of the data's lengths simulated from the fitted switching
recursion v_{n+1} = φ1 v_n + φ2 v_{n−1} + μ_{s_n} + σ_{s_n} z_n (z standard normal, the labels
the fitted chain (p, q) from its stationary law, geometric dwell times), each after a burn-in of
20 correlation times (20/(1 − ρ) + 100 steps, ρ the larger of the AR(2)'s spectral radius and
|κ|), plus the fit's tracking noise (white, or differenced from white positions when its
autocovariance has a lag-2 term).  The model is refitted on each replicate by the same EM,
started from the fitted parameters.  Returns the replicates' standard deviations (ddof 1) of κ,
p, q and the chain's weight, and κ's bias, the replicates' mean less κ̂.  Replicate i reads
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))``: the same seed, the same
standard errors.

Long series: a replicate of more than :data:`MAX_STEPS` innovations in all is simulated at that
total length (each trajectory shortened in proportion) and its standard deviations scaled by
√(its length / the data's): an estimator of a stationary, mixing series has a variance ∝ 1/n.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError
from .regimes import refit_switching_recursion

__all__ = ["MAX_STEPS", "chain_path", "simulate_switching", "bootstrap_chain"]

#: The longest replicate [innovations in all] simulated.
MAX_STEPS = 200_000


def chain_path(n: int, p: float, q: float, rng: np.random.Generator) -> np.ndarray:
    """n labels (True: high) of the chain P(low → high) = p, P(high → low) = q from its
    stationary law: alternating geometric dwell times of means 1/p (low) and 1/q (high).

    A dwell time is cut at n before the labels are spelled out: the path ends at n anyway, so
    the labels are the same, but a rate near 0 (p = 1e-9: dwell times of 10⁹ steps) no longer
    spells out gigabytes of labels to keep n of them (a campaign run of 2000 samples peaked at
    11 GB and killed its Dask workers)."""
    if not (0 < p <= 1 and 0 < q <= 1):
        raise SymfallError(f"the chain needs 0 < p, q <= 1, got p = {p:g}, q = {q:g}")
    high = bool(rng.random() >= q / (p + q))
    pieces, done = [], 0
    while done < n:
        cycles = int(n / (1 / p + 1 / q)) + 8
        low_d, high_d = rng.geometric(p, cycles), rng.geometric(q, cycles)
        pairs = np.minimum(np.column_stack([high_d, low_d] if high else [low_d, high_d]).ravel(),
                           n)
        pieces.append(np.repeat(np.tile([high, not high], cycles), pairs))
        done += int(pairs.sum())
    return np.concatenate(pieces)[:n]


def _noise(n: int, noise_ac, rng: np.random.Generator) -> np.ndarray:
    """n values of the tracking noise with autocovariance (c₀, 0, c₂)."""
    c0, _, c2 = noise_ac
    if c0 <= 0:
        return np.zeros(n)
    if c2 < 0:  # differenced positions: ν_n = s (m_{n+1} − m_{n−1}), c₀ = 2s², c₂ = −s²
        m = rng.standard_normal(n + 2)
        return math.sqrt(c0 / 2) * (m[2:] - m[:-2])
    return math.sqrt(c0) * rng.standard_normal(n)


def simulate_switching(fit, lengths, noise_ac, rng: np.random.Generator) -> list[np.ndarray]:
    """One replicate (module docstring): a trajectory of each length in ``lengths``."""
    from scipy.signal import lfilter

    from ..symbolic.epsilon import ar2_spectral_radius

    phi1, phi2 = fit.phi
    rho = max(ar2_spectral_radius(phi1, phi2), abs(fit.kappa))
    if not rho < 1:
        raise SymfallError("the fitted switching recursion is not stationary")
    burn = int(20 / (1 - rho)) + 100
    mu, sd = np.asarray(fit.mu), np.sqrt(fit.sigma2)
    out = []
    for m in lengths:
        n = int(m) + burn
        high = chain_path(n, fit.p, fit.q, rng).astype(int)
        drive = mu[high] + sd[high] * rng.standard_normal(n)
        v = lfilter([1.0], [1.0, -phi1, -phi2], drive)[burn:]  # the start decays as ρ^burn
        out.append(v + _noise(v.size, noise_ac, rng))
    return out


def _lengths(lengths) -> tuple[list[int], float]:
    """(the replicate's trajectory lengths, √(their innovations / the data's))."""
    total = sum(max(int(m) - 2, 0) for m in lengths)
    if total <= MAX_STEPS:
        return [int(m) for m in lengths], 1.0
    f = MAX_STEPS / total
    short = [max(int(round(m * f)), 4) for m in lengths]
    return short, math.sqrt(sum(max(m - 2, 0) for m in short) / total)


def bootstrap_chain(fit, lengths, noise_ac, replicates: int, seed: int) -> dict:
    """{"se": {kappa, p, q, weight}, "bias": κ's, "values": the replicates' κ} over
    ``replicates`` replicates (module docstring)."""
    if int(replicates) < 2:
        raise SymfallError("the regimes' bootstrap needs at least 2 replicates")
    sim_lengths, scale = _lengths(lengths)
    rows = []
    for i in range(int(replicates)):
        rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(i,)))
        f = refit_switching_recursion(simulate_switching(fit, sim_lengths, noise_ac, rng),
                                      noise_ac, fit)
        if f is None:
            continue
        rows.append((f.kappa, f.p, f.q, f.weight))
    if len(rows) < 2:
        raise SymfallError("the regimes' bootstrap refits failed")
    arr = np.asarray(rows)
    sd = arr.std(axis=0, ddof=1) * scale
    return {"se": dict(zip(("kappa", "p", "q", "weight"), map(float, sd))),
            "bias": float(arr[:, 0].mean() - fit.kappa), "values": arr[:, 0].tolist()}
