"""Synthetic truth for the drive's regimes (docs/paper.md §10): the likelihood recovers κ and r
of a recursion driven by a two-state chain, and a simulation of the model it makes
(``mixture_for_model(..., noise="memory")``: κ the likelihood's, r the split's parts read
through the recursion; the C simulator, the fitted tracking noise added) refits to that κ and r.

The generator is written here in numpy, independently of symfall's simulator: the benchmark's
recursion φ = (1.8521, −0.8692), var u = 0.00456 cm²/s², a chain of low share w = 0.967 and
persistence κ = 0.976 (mean stays 42 steps high, 1260 low) whose level carries r = 0.04 of
var u, white velocity noise of 0.08 cm/s, 40 000 samples at dt = 0.02 s.  Measured (seeds 1–3):
κ̂ 0.9815, 0.9774, 0.9728 and r̂ 0.057, 0.027, 0.069, each within 1.96 of its standard error
of the truth (the likelihood's, the larger of the Hessian's and the batch spread's); the
parts read through the recursion give r = 0.067, 0.041, 0.053 (the split's weight 0.92–0.96
against the chain's 0.967: the parts overlap), and the refits of the models made so give κ̂
0.9815, 0.9755, 0.9727 and r̂ 0.084, 0.061, 0.068, within 1.3 standard errors of what they were
made with.  The checks are at 3 standard errors (0.27 % two-sided each under normality, 8
checks).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from symfall.learning.estimator import estimate
from symfall.learning.options import FitOptions
from symfall.mixtures.matching import mixture_for_model
from symfall.patterns.bursts import observe, reading_noise
from symfall.patterns.fused import simulate
from symfall.series.arrays import series_from_arrays

pytestmark = pytest.mark.slow

PHI = (1.8521, -0.8692)
SIGMA_U2 = 0.00456  # cm²/s²
KAPPA, R, W = 0.976, 0.04, 0.967
NOISE = 0.08  # cm/s
VBAR, DT, N, BURN = 2.2, 0.02, 40_000, 2000


def _generate(seed: int) -> np.ndarray:
    """The velocities [cm/s] of the generator (module docstring)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    n = N + BURN
    p, q = (1 - W) * (1 - KAPPA), W * (1 - KAPPA)
    u = rng.random(n)
    low = np.empty(n, dtype=bool)
    state = rng.random() < W
    for i in range(n):
        state = (u[i] >= p) if state else (u[i] < q)
        low[i] = state
    delta = math.sqrt(R * SIGMA_U2 / (W * (1 - W)))
    level = np.where(low, -(1 - W) * delta, W * delta)
    drive = level + math.sqrt((1 - R) * SIGMA_U2) * rng.standard_normal(n)
    x = lfilter([1.0], [1.0, -PHI[0], -PHI[1]], drive)[BURN:]
    return VBAR + x + NOISE * rng.standard_normal(N)


def _fit(v: np.ndarray):
    series = series_from_arrays(np.arange(v.size) * DT, v)
    return estimate(series, FitOptions(replicates=0, chain="none")).model


def _memory(model) -> tuple[dict, dict]:
    lik = model.extra["estimators"]["likelihood"]
    assert lik["drive"]["memory"], lik["drive"]["why"]
    return lik["values"], lik["se"]


@pytest.mark.parametrize("seed", [1, 3])
def test_kappa_and_r_are_recovered_and_a_simulation_refits_to_them(seed):
    fit = _fit(_generate(seed))
    values, se = _memory(fit)
    for key, truth in (("kappa", KAPPA), ("r", R)):
        assert abs(values[key] - truth) <= 3 * se[key], (key, values[key], se[key])

    model = mixture_for_model(fit, "uniform", noise="memory")
    made = model.mixture["chain"]  # κ the likelihood's, r the parts' read through the recursion
    v = simulate(model, steps=N, trajectories=1, seed=seed, random_init=True, burn_in=BURN)
    y = observe(v, reading_noise(fit, DT), seed)[0]
    again, se2 = _memory(_fit(y))
    for key in ("kappa", "r"):
        assert abs(again[key] - made[key]) <= 3 * se2[key], (key, again[key], made[key],
                                                             se2[key])
