"""Series whose noise-free truth is known, for the tracking-noise tests (test helper).

Four signals (velocities, 50 frames/s): the shipped benchmark's generator with its noise off
(bursts, a damped oscillation with a wandering amplitude), the soft-Lasso recursion's own AR(2),
a smooth one (white noise under a Gaussian filter of 6 frames), and a rough AR(1) (φ = 0.9).  A
measured version adds white noise on the velocities, or on the positions made from the same
motion (p_n = Σ v dt, whose central difference is the velocity a tracker would report).
Motions whose positions are the exact integral of their velocity (simulated on a sub-grid), and
their three readings (positions, a velocity column, differenced positions), are ``_motions``'.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from symfall.series.positions import series_from_positions
from symfall.series.arrays import series_from_arrays
from symfall.series.synthetic import BenchmarkParameters, generate_benchmark

DT = 0.02


def benchmark(seed: int, n: int = 40_000) -> np.ndarray:
    return generate_benchmark(samples=n, seed=seed, params=BenchmarkParameters(sigma_m=0)).v


def ar2(seed: int, n: int = 40_000) -> np.ndarray:
    e = np.random.default_rng(seed).standard_normal(n + 1000) * 0.1
    return 2.2 + lfilter([1.0], [1.0, -1.856, 0.934], e)[1000:]


def smooth(seed: int, n: int = 40_000) -> np.ndarray:
    e = np.random.default_rng(seed).standard_normal(n + 200)
    k = np.arange(-40, 41)
    g = np.exp(-0.5 * (k / 6.0) ** 2)
    return 3.0 + np.convolve(e, g / np.sqrt((g**2).sum()), mode="same")[100:-100]


def ar1(seed: int, n: int = 40_000) -> np.ndarray:
    e = np.random.default_rng(seed).standard_normal(n + 500) * 0.2
    return 2.0 + lfilter([1.0], [1.0, -0.9], e)[500:]


SIGNALS = {"benchmark": benchmark, "ar2": ar2, "smooth": smooth, "ar1": ar1}


def velocity_series(v: np.ndarray, sigma: float, seed: int):
    """The velocity ``v`` [cm/s] read with white noise of std ``sigma`` [cm/s]."""
    noisy = v + sigma * np.random.default_rng(10_000 + seed).standard_normal(v.size)
    return series_from_arrays(np.arange(v.size) * DT, noisy, velocity_unit="cm/s")


def position_series(v: np.ndarray, sigma: float, seed: int):
    """Positions p_n = Σ v dt [cm] of the same motion read with white noise of std ``sigma`` [cm]."""
    p = np.cumsum(v) * DT
    noisy = p + sigma * np.random.default_rng(20_000 + seed).standard_normal(p.size)
    return series_from_positions(np.arange(p.size) * DT, noisy, unit="cm")


def ddv2(series) -> float:
    """E v''² of the series' velocity (step units)."""
    v = np.asarray(series.v)
    return float(np.mean((v[2:] - 2 * v[1:-1] + v[:-2]) ** 2))
