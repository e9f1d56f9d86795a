"""κ̂ and its standard error as the model file keeps them (``parts.chain``): the joint model of
:mod:`symfall.learning.regimes` fitted to a series' innovations, with standard errors from the
observed information or a parametric bootstrap (:mod:`symfall.learning.regime_bootstrap`).

Units: velocities in the data's unit, p, q per step, κ dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..series.label_hmm import kappa_lower_bound
from .regime_bootstrap import bootstrap_chain
from .regimes import (ESTIMATOR, MAX_INNOVATIONS, NOISE_LIMIT, SwitchingFit, chain_standard_errors,
                      fit_switching_recursion, information_covariance, noise_autocovariance)

__all__ = ["ChainEstimate", "innovation_lengths", "estimate_chain", "estimate_chain_of",
           "MIN_LABEL_INNOVATIONS", "EDGE"]

#: The fewest innovations (on average, n·w and n·(1 − w)) each label of the chain must hold for
#: κ to count as determined: below it the "high" label is a handful of outlying innovations
#: (a 6000-sample series gave 4, each alone, κ̂ at its admissible edge with a tiny s.e.).
MIN_LABEL_INNOVATIONS = 20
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
                "q": w * (1 - self.kappa),
                "estimator": ESTIMATOR, "se": num(self.se.get("kappa")),
                "se_method": self.se_method, "kappa_estimate": f.kappa,
                "bias": num(self.bias), "replicates": self.replicates,
                "innovations": {"p": f.p, "q": f.q, "weight": f.weight,
                                "weight_se": num(self.se.get("weight")),
                                "mu": list(f.mu), "sigma2": list(f.sigma2)},
                "recursion": {"phi1": f.phi[0], "phi2": f.phi[1]},
                "noise_share": f.noise_share, "log_likelihood": f.loglik, "n": f.n,
                "iterations": f.iterations}


    def determined(self) -> dict:
        """``{"determined": bool, "why": …}``: κ counts as determined by the data when each
        label holds at least :data:`MIN_LABEL_INNOVATIONS` innovations (n·w and n·(1 − w)),
        neither p nor q sits at the edge of (0, 1) (within :data:`EDGE` of it, where the
        standard error's asymptotics fail), its standard error is finite and the tracking
        noise is at most :data:`NOISE_LIMIT` of the innovations' variance."""
        f = self.fit
        rare = f.n * min(f.weight, 1 - f.weight)
        if rare < MIN_LABEL_INNOVATIONS:
            return {"determined": False,
                    "why": f"the innovations' rarer label holds about {rare:.0f} of {f.n} "
                           f"innovations (at least {MIN_LABEL_INNOVATIONS} for its persistence "
                           "to be read)"}
        edge = [name for name, x in (("p", f.p), ("q", f.q)) if min(x, 1 - x) < EDGE]
        if edge:
            return {"determined": False,
                    "why": f"the chain's {' and '.join(edge)} is at the edge of (0, 1) "
                           f"({', '.join(f'{n} = {getattr(f, n):.9g}' for n in edge)}), where "
                           "the standard error does not hold"}
        se, share = self.se.get("kappa"), f.noise_share
        if se is None or not math.isfinite(se):
            return {"determined": False, "why": "the likelihood is not curved at the estimate "
                                                "(no finite standard error)"}
        if not 0 <= share <= NOISE_LIMIT:
            return {"determined": False,
                    "why": f"the tracking noise is {share:.0%} of the innovations' variance "
                           f"(at most {NOISE_LIMIT:.0%} for the chain to be read on them)"}
        return {"determined": True, "why": None}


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
    est = ChainEstimate(fit, se, "observed information", w)
    if replicates:
        boot = bootstrap_chain(fit, [s.size for s in segments], noise_ac, replicates, seed)
        est = replace(est, se={**se, **boot["se"]}, bias=boot["bias"], replicates=int(replicates),
                      se_method="parametric bootstrap")
    return est
