"""κ̂ and its standard error as the model file keeps them (``parts.chain``): the joint model of
:mod:`symfall.learning.regimes` fitted to a series' innovations, with standard errors from the
observed information or a parametric bootstrap (:mod:`symfall.learning.regime_bootstrap`), and
whether the data determine it (:meth:`ChainEstimate.determined`): the data's parts hold enough
sojourns, and the chain read on the innovations is their persistence (the joint model's bursts
and gaps last as long as the data's, :mod:`symfall.learning.chain_sojourns`), not that of the
few innovations that mark the bursts' edges.

Units: velocities in the data's unit, p, q per step, κ dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..series.label_hmm import kappa_lower_bound
from .chain_sojourns import sojourn_check, sojourn_mismatch, too_few_sojourns
from .regime_bootstrap import bootstrap_chain
from .regimes import (ESTIMATOR, MAX_INNOVATIONS, NOISE_LIMIT, SwitchingFit, chain_standard_errors,
                      fit_switching_recursion, information_covariance, noise_autocovariance)

__all__ = ["ChainEstimate", "innovation_lengths", "estimate_chain", "estimate_chain_of", "EDGE",
           "Z95"]

#: The standard normal's 97.5 % quantile (κ's 95 % interval).
Z95 = 1.959963984540054
#: How close to 0 or 1 a transition probability may come before κ stops counting as
#: determined (the EM holds p, q within 1e-9 of the edges).
EDGE = 1e-6


@dataclass(frozen=True)
class ChainEstimate:
    """The joint fit and what the model file keeps of it (``parts.chain``): κ̂ with its
    standard error (``se_method`` says how it was made) and, for the regime-switching model of
    docs/paper.md §7, κ for the parts' weight w (``kappa``, κ̂ held to the range admissible for w;
    ``p``, ``q`` per step follow from it and w)."""

    fit: SwitchingFit
    se: dict
    se_method: str
    parts_weight: float
    bias: float | None = None
    replicates: int = 0
    sojourns: dict | None = None

    @property
    def kappa(self) -> float:
        """κ for the parts' weight: κ̂ within [max(−w/(1−w), −(1−w)/w), 1 − 1e-9]."""
        return float(min(max(self.fit.kappa, kappa_lower_bound(self.parts_weight)), 1 - 1e-9))

    def to_dict(self) -> dict:
        """``parts.chain`` (docs/model-file.md)."""
        def num(x):
            return float(x) if x is not None and math.isfinite(x) else None

        w, f = self.parts_weight, self.fit
        return {**self.determined(), "kappa": self.kappa, "p": (1 - w) * (1 - self.kappa),
                "q": w * (1 - self.kappa), "interval": self.interval(),
                "estimator": ESTIMATOR, "se": num(self.se.get("kappa")),
                "se_method": self.se_method, "kappa_estimate": f.kappa,
                "bias": num(self.bias), "replicates": self.replicates,
                "innovations": {"p": f.p, "q": f.q, "weight": f.weight,
                                "weight_se": num(self.se.get("weight")),
                                "mu": list(f.mu), "sigma2": list(f.sigma2)},
                "recursion": {"phi1": f.phi[0], "phi2": f.phi[1]},
                "noise_share": f.noise_share, "log_likelihood": f.loglik, "n": f.n,
                "iterations": f.iterations, "sojourns": self.sojourns}


    def interval(self) -> list[float] | None:
        """κ's 95 % interval: κ̂ ± 1.96 se (the standard error of ``se_method``) held to κ's
        range for the parts' weight (and widened to hold :attr:`kappa` where κ̂ was held to
        it); None without a finite standard error."""
        se = self.se.get("kappa")
        if se is None or not math.isfinite(se):
            return None
        bound, top, k = kappa_lower_bound(self.parts_weight), 1 - 1e-9, self.kappa
        lo = max(self.fit.kappa - Z95 * se, bound)
        hi = min(self.fit.kappa + Z95 * se, top)
        return [float(min(lo, k)), float(max(hi, k))]

    def determined(self) -> dict:
        """``{"determined": bool, "why": …}``: κ counts as determined by the data when the data's
        parts (the split at the parts' weight w) hold at least
        :data:`~symfall.learning.dwell_laws.MIN_SOJOURNS` uncensored sojourns each (their time,
        n·w and n·(1 − w) samples, not the innovations a label of the chain holds), neither p
        nor q sits at the edge of (0, 1) (within :data:`EDGE` of it, where the standard error's
        asymptotics fail), its standard error is finite, the tracking noise is at most
        :data:`NOISE_LIMIT` of the innovations' variance, and the joint model simulated has the
        data's mean burst and gap durations within their standard errors (``sojourns``,
        :mod:`symfall.learning.chain_sojourns`): otherwise κ̂ is the persistence of the
        innovations' label, not of the data's bursts.  ``why`` gives every reason that holds
        (only the first when the parts have too few sojourns to read the rest on)."""
        f = self.fit
        few = too_few_sojourns(self.sojourns) if self.sojourns is not None else None
        if few is not None:  # the rest cannot be read on so few sojourns
            return {"determined": False, "why": few}
        why = []
        edge = [name for name, x in (("p", f.p), ("q", f.q)) if min(x, 1 - x) < EDGE]
        if edge:
            why.append(f"the chain's {' and '.join(edge)} is at the edge of (0, 1) "
                       f"({', '.join(f'{n} = {getattr(f, n):.9g}' for n in edge)}), where the "
                       "standard error does not hold")
        se, share = self.se.get("kappa"), f.noise_share
        if not edge and (se is None or not math.isfinite(se)):
            why.append("the likelihood is not curved at the estimate (no finite standard error)")
        if not 0 <= share <= NOISE_LIMIT:
            why.append(f"the tracking noise is {share:.0%} of the innovations' variance (at most "
                       f"{NOISE_LIMIT:.0%} for the chain to be read on them)")
        apart = sojourn_mismatch(self.sojourns) if self.sojourns is not None else None
        if apart is not None and self.sojourns.get("model") is None:
            why.append(apart)
        elif apart is not None:
            stay = 1 / (f.q if f.weight >= 0.5 else f.p)
            why.append(f"κ̂ is the persistence of the innovations' rarer label (about "
                       f"{f.n * min(f.weight, 1 - f.weight):.0f} of {f.n} innovations, a mean "
                       f"stay of {stay:.3g} steps), not of the data's parts: {apart}")
        return {"determined": not why, "why": "; ".join(why) or None}


def innovation_lengths(sizes) -> list[int]:
    """How many samples of each trajectory (sizes ``sizes``) the joint model is fitted on: all,
    or when they hold more than :data:`MAX_INNOVATIONS` innovations the first part of each in
    proportion (at least 4 samples)."""
    sizes = [int(n) for n in sizes]
    total = sum(max(n - 2, 0) for n in sizes)
    if total <= MAX_INNOVATIONS:
        return sizes
    f = MAX_INNOVATIONS / total
    return [min(n, max(int(n * f), 4)) for n in sizes]


def estimate_chain(series, noise=None, parts_weight: float | None = None, replicates: int = 0,
                   seed: int = 0) -> ChainEstimate:
    """The joint model's fit to ``series`` (its trajectories; at most :data:`MAX_INNOVATIONS`,
    the first part of each trajectory in proportion, :func:`innovation_lengths`) with the
    tracking-noise model ``noise`` (None: none), the standard errors by the observed
    information, or by ``replicates`` parametric-bootstrap replicates seeded by ``seed``
    (:mod:`symfall.learning.regime_bootstrap`); ``parts_weight`` the parts' w the model file's κ
    goes with (default: the chain's own)."""
    segments = [np.asarray(series.v[s], dtype=float) for s in series.segments()]
    keep = innovation_lengths([v.size for v in segments])
    segments = [v[:m] for v, m in zip(segments, keep)]
    return estimate_chain_of(segments, float(series.dt), noise, parts_weight, replicates, seed)


def estimate_chain_of(segments, dt: float, noise=None, parts_weight: float | None = None,
                      replicates: int = 0, seed: int = 0) -> ChainEstimate:
    """:func:`estimate_chain` on the velocity ``segments`` as given (time step ``dt`` [s])."""
    noise_ac = noise_autocovariance(noise, float(dt))
    fit = fit_switching_recursion(segments, noise_ac)
    se = chain_standard_errors(fit, information_covariance(segments, fit))
    w = fit.weight if parts_weight is None else float(parts_weight)
    check = sojourn_check(fit, segments, w, noise_ac, seed)
    est = ChainEstimate(fit, se, "observed information", w, sojourns=check)
    if replicates:
        boot = bootstrap_chain(fit, [s.size for s in segments], noise_ac, replicates, seed)
        est = replace(est, se={**se, **boot["se"]}, bias=boot["bias"], replicates=int(replicates),
                      se_method="parametric bootstrap")
    return est
