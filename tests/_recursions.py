"""Series of the soft-Lasso recursion with known truth, and a fitted model inside the paper's
region (test helper): the recursion simulated from (ε, s) with a Gaussian drive and white
observation noise, its quantities (φ, its own λ, ω², k²), the default fit of a series."""

from __future__ import annotations

import copy
import functools
import math
import warnings

import numpy as np
from scipy.signal import lfilter

from symfall.learning.estimator import estimate
from symfall.series.arrays import series_from_arrays

#: Time step [s] of the series (50 frames/s).
DT = 0.02
#: (ε, s) inside the paper's region (ω² = 0.0102 > 0) and outside it (the benchmark's: ω² < 0).
INTERIOR = (0.1, 0.04)
OUTSIDE = (0.09, 0.006)


def _truth(eps: float, s: float) -> dict:
    """The recursion's quantities of (ε, s) (paper discretisation): φ, its own λ, ω², k²."""
    from symfall.symbolic.epsilon import k2_for_epsilon

    phi1, phi2 = 2 * (1 - s) / (1 + eps), -(1 - eps) / (1 + eps)
    rho1 = phi1 / (1 - phi2)
    lam = math.sqrt((1 - (phi1 * rho1 + phi2)) / 2)
    omega2 = s - eps * lam
    out = {"epsilon": eps, "s": s, "phi1": phi1, "phi2": phi2, "lam": lam, "omega2": omega2}
    if omega2 > 0:
        out["k2"] = k2_for_epsilon(eps, omega2, lam)
    return out


def _recursion(eps: float, s: float, n: int, noise_sd: float, seed: int,
               sigma_u: float = 0.1, vbar: float = 2.0):
    """A series of the recursion (Gaussian drive of sd ``sigma_u``) observed with white noise
    of sd ``noise_sd`` [cm/s], and its truth."""
    t = _truth(eps, s)
    rng = np.random.Generator(np.random.PCG64(seed))
    x = lfilter([1.0], [1.0, -t["phi1"], -t["phi2"]], sigma_u * rng.standard_normal(n + 2000))
    v = vbar + x[2000:] + noise_sd * rng.standard_normal(n)
    series = series_from_arrays(np.arange(n) * DT, v, velocity_unit="cm/s", sign="keep")
    return series, {**t, "sigma_u2": sigma_u**2, "noise_sigma": noise_sd}


def _fit(series, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return estimate(series, replicates=0, chain="none", **options)


def _lik(model) -> dict:
    return model.extra["estimators"]["likelihood"]


@functools.lru_cache(maxsize=None)
def _interior_fit():
    """The interior recursion's fit (40 000 samples), made once a process."""
    series, _ = _recursion(*INTERIOR, 40_000, 0.02, 11, sigma_u=0.3)
    return _fit(series).model


@functools.lru_cache(maxsize=None)
def _generating_model(noise: str):
    """A fitted model inside the region (the interior recursion's fit) with its mixture: the
    paper's iid drive, or the two-state chain over the parts (κ = 0.6); made once a process
    (read it, do not change it)."""
    from symfall.mixtures.matching import mixture_for_model

    return mixture_for_model(copy.deepcopy(_interior_fit()), "uniform", noise=noise,
                             kappa=0.6 if noise == "markov" else None)
