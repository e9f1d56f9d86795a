"""The white measurement-noise level σ_m and the automatic smoothing (symfall.series.noise,
``derivatives(series, "auto")``).

Monte Carlo tolerances are fixed-seed and come from the estimators' own standard errors (3 SE
unless a docstring says otherwise); exact laws are checked with hypothesis.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from symfall.errors import SymfallError
from symfall.series import noise as N
from symfall.series.differences import derivatives, parse_smooth
from symfall.series.reading import read_series, series_from_arrays
from symfall.series.synthetic import BenchmarkParameters, benchmark_path

DT = 0.02                 # s, the benchmark's 50 frames/s
OMEGA = 2.0 * math.pi     # rad/s, a 1 Hz oscillation


def _cosine(n=20_000, sigma=0.05, seed=0, vbar=3.0, amp=1.0):
    t = np.arange(n) * DT
    rng = np.random.default_rng(seed)
    return t, vbar + amp * np.cos(OMEGA * t) + sigma * rng.normal(size=n)


def _forced_oscillator(n=20_000, seed=0):
    """A damped oscillator driven by white forcing (ζ = 0.25, 1 Hz, unit std): its second
    difference has a white part at the scale of one step, like the benchmark's oscillation."""
    rng = np.random.default_rng(seed)
    k, g = (OMEGA * DT) ** 2, 2 * 0.25 * OMEGA * DT
    xi = rng.normal(size=n + 500)
    y = np.zeros(n + 500)
    for i in range(2, y.size):
        y[i] = (2 - k - g) * y[i - 1] - (1 - g) * y[i - 2] + xi[i]
    y = y[500:]
    return y / y.std()


@pytest.mark.parametrize("signal", ["cosine", "oscillator"])
@pytest.mark.parametrize("sigma", [0.02, 0.05, 0.1])
def test_sigma_m_is_recovered_within_three_standard_errors(signal, sigma):
    for seed in range(3):
        t, v = _cosine(sigma=0.0, seed=seed)
        if signal == "oscillator":
            v = 3.0 + _forced_oscillator(seed=seed)
        v = v + sigma * np.random.default_rng(100 + seed).normal(size=v.size)
        level = N.noise_level(series_from_arrays(t, v))
        assert abs(level.variance - sigma**2) <= 3 * level.variance_se, (seed, level)
        assert level.variance_se < 0.1 * sigma**2   # and the test is sharp: SE below 10 %


def test_the_standard_error_is_calibrated_over_seeds():
    """z = (σ̂² − σ²)/SE over 40 seeds: mean within 3/√40 of 0, std within 0.6–1.4 (the sample
    std of 40 standard normals has SE 1/√78 ≈ 0.11; ±0.4 is ±3.5 SE)."""
    z = []
    for seed in range(40):
        t, v = _cosine(n=8_000, sigma=0.05, seed=seed)
        level = N.noise_level(series_from_arrays(t, v))
        z.append((level.variance - 0.05**2) / level.variance_se)
    assert abs(np.mean(z)) <= 3 / math.sqrt(40)
    assert 0.6 <= np.std(z, ddof=1) <= 1.4


def test_the_variogram_would_read_a_forced_oscillation_as_noise():
    """Why the spectrum (noise module docstring): on a forced oscillation whose white
    step-scale part (std 0.05 in v'') outweighs the noise (σ_m = 0.02), the variogram fit
    σ² + c k² on k = 1, 2 is off by more than 10 standard errors, the spectral fit is not."""
    sigma = 0.02
    y = 3.0 + _forced_oscillator(seed=7)
    v = y + sigma * np.random.default_rng(8).normal(size=y.size)
    gamma = [0.5 * np.mean((v[k:] - v[:-k]) ** 2) for k in (1, 2)]
    variogram = (4 * gamma[0] - gamma[1]) / 3        # σ² of σ² + c k² through k = 1, 2
    level = N.noise_level(series_from_arrays(np.arange(v.size) * DT, v))
    assert abs(level.variance - sigma**2) <= 3 * level.variance_se
    assert variogram - sigma**2 > 10 * level.variance_se


def test_omega2_is_recovered_with_auto_and_missed_without():
    """v = v̄ + A cos(Ωt) + σ_m e (dt = 0.02 s, Ω = 2π rad/s, A = 1, σ_m = 0.05, 20 000 samples):
    v'' = −Ω²(v − v̄), so Ω² [1/s²] is the least-squares slope of −v''/dt² on v − v̄.

    Raw differences: v''_n holds −2e_n, which correlates with the e_n in v_n, so the slope's
    expectation is (Ω̃²A²/2 + 2σ_m²)/(A²/2 + σ_m²) with Ω̃² = 2 − 2cos(Ω dt) per step², +62 %
    here; its spread over seeds is below 1 % (the fluctuation of Σ e_n Δ²e_n over N samples,
    √(6N)σ_m², against N A² Ω̃²/2), so the error is checked within 0.05 of the prediction and is
    > 30 %.  Auto: the filter keeps the cosine (the Savitzky–Golay gain at Ω cancels between v and
    v'') and leaves σ_m²‖h''‖² of noise, three orders of magnitude less, so the slope is within
    5 % (the bound asked of it; its bias Ω̃²/Ω² dt² − 1 = −0.13 %)."""
    tilde = 2 - 2 * math.cos(OMEGA * DT)
    sigma = 0.05
    predicted = (tilde * 0.5 + 2 * sigma**2) / (0.5 + sigma**2) / (OMEGA * DT) ** 2 - 1
    for seed in range(3):
        s = series_from_arrays(*_cosine(sigma=sigma, seed=seed))
        errors = {}
        for smooth in (None, "auto"):
            d = derivatives(s, smooth)
            y = d.v - d.v.mean()
            slope = -np.dot(d.ddv_per_s2, y) / np.dot(y, y)
            errors[smooth] = slope / OMEGA**2 - 1
        assert abs(errors[None] - predicted) < 0.05 and errors[None] > 0.30, errors
        assert abs(errors["auto"]) < 0.05, errors
        assert d.smooth is not None and d.noise["chosen"] == f"{d.smooth[0]},{d.smooth[1]}"


def test_auto_reproduces_the_chosen_smoothing_and_reports_the_noise():
    s = series_from_arrays(*_cosine(n=4_000, seed=3))
    d = derivatives(s, parse_smooth("auto"))
    again = derivatives(s, d.smooth)
    for name in ("v", "dv", "ddv", "group_index"):
        np.testing.assert_array_equal(getattr(d, name), getattr(again, name))
    assert again.noise is None and derivatives(s).noise is None
    keys = {"sigma_m", "sigma_m_se", "method", "share_ddv2", "share_dv2", "share_ddv2_after",
            "share_dv2_after", "chosen", "rel_mse_dv", "rel_mse_ddv", "rel_mse_dv_raw",
            "rel_mse_ddv_raw"}
    assert set(d.noise) == keys and d.noise["method"] == N.METHOD
    raw = derivatives(s)
    sigma2 = d.noise["sigma_m"] ** 2
    assert d.noise["share_ddv2"] == pytest.approx(6 * sigma2 / np.mean(raw.ddv**2))
    assert d.noise["share_dv2"] == pytest.approx(0.5 * sigma2 / np.mean(raw.dv**2))
    assert d.noise["share_ddv2_after"] < d.noise["share_ddv2"]
    assert d.noise["rel_mse_ddv"] < d.noise["rel_mse_ddv_raw"]


def test_a_noise_free_series_is_not_smoothed():
    """No noise: σ̂_m² within 3 SE of 0, and no smoothing is the least error."""
    y = 3.0 + _forced_oscillator(n=8_000, seed=2)
    d = derivatives(series_from_arrays(np.arange(y.size) * DT, y), "auto")
    assert d.smooth is None and d.noise["chosen"] == "none"
    sigma, se = d.noise["sigma_m"], d.noise["sigma_m_se"]
    assert sigma**2 <= 3 * (2 * sigma * se)  # se(σ̂²) = 2σ̂ se(σ̂)


def test_estimated_error_is_unbiased_for_a_known_signal():
    """The estimate E((H − D)x)² − σ²‖h − δ‖² + σ²‖h‖² against the error measured with the
    signal known, per seed, σ_m given: the mean difference over 20 seeds is within 3 SE."""
    sigma, diffs = 0.05, {1: [], 2: []}
    for seed in range(20):
        t, clean = _cosine(n=4_000, sigma=0.0)
        clean = clean + 0.3 * _forced_oscillator(n=4_000, seed=seed)
        v = clean + sigma * np.random.default_rng(seed).normal(size=t.size)
        s, truth = series_from_arrays(t, v), derivatives(series_from_arrays(t, clean))
        raw = derivatives(s)
        mse1, mse2, _ = N.smoothing_errors(s, sigma**2, (15, 4), raw)
        d = derivatives(s, (15, 4))
        diffs[1].append(mse1 - np.mean((d.dv - truth.dv) ** 2))
        diffs[2].append(mse2 - np.mean((d.ddv - truth.ddv) ** 2))
    for x in diffs.values():
        assert abs(np.mean(x)) <= 3 * np.std(x, ddof=1) / math.sqrt(len(x))


@settings(max_examples=25, deadline=None)
@given(window=st.sampled_from(N.WINDOWS[:8]), order=st.sampled_from(N.ORDERS),
       m=st.integers(min_value=17, max_value=160))
def test_filter_gains_match_the_full_matrix(window, order, m):
    """The summed row gains (matrix on at most 4W + 8 samples, interior rows extrapolated) equal
    those of the chain applied to every unit impulse of a trajectory of m samples."""
    from scipy.signal import savgol_filter

    if order >= window - 1 or window > m:
        return
    v = 5.0 + np.random.default_rng(m).normal(size=m)
    s = series_from_arrays(np.arange(m) * DT, v)
    _, _, gains = N.smoothing_errors(s, 1.0, (window, order), derivatives(s))
    eye = np.eye(m)
    smooth = savgol_filter(eye, window, order, axis=0, mode="interp")
    h1, h2 = 0.5 * (smooth[2:] - smooth[:-2]), smooth[2:] - 2 * smooth[1:-1] + smooth[:-2]
    d1, d2 = 0.5 * (eye[2:] - eye[:-2]), eye[2:] - 2 * eye[1:-1] + eye[:-2]
    brute = [(h1**2).sum(), ((h1 - d1) ** 2).sum(), (h2**2).sum(), ((h2 - d2) ** 2).sum()]
    np.testing.assert_allclose(gains, brute, rtol=1e-9, atol=1e-12)


def test_groups_are_handled_within_each_trajectory():
    t, v = _cosine(n=3_000, seed=4)
    w = 5.0 + _cosine(n=800, seed=5)[1]
    tt, vv = np.concatenate([t, t[:800]]), np.concatenate([v, w])
    group = ["a"] * 3_000 + ["b"] * 800
    s = series_from_arrays(tt, vv, group=group)
    d = derivatives(s, "auto")
    assert d.n == 3_000 - 2 + 800 - 2
    assert abs(d.noise["sigma_m"] - 0.05) <= 3 * d.noise["sigma_m_se"]
    assert all(c is None or c[0] <= 800 for c in N.candidates(800))


def test_many_short_trajectories_use_shorter_segments():
    """60 drops of 120 samples (t restarting at 0): segments of 32 samples, σ_m within 3 SE."""
    t, v = _cosine(n=120 * 60, seed=6)
    tt = np.tile(np.arange(120) * DT, 60)
    group = np.repeat(np.arange(60), 120).astype(str)
    s = series_from_arrays(tt, v, group=group)
    level = N.noise_level(s)
    assert level.segment == 32 and level.segments == 60 * 3
    assert abs(level.variance - 0.05**2) <= 3 * level.variance_se
    d = derivatives(s, "auto")
    assert d.n == 60 * 118 and d.smooth is not None and d.smooth[0] <= 120


def test_bad_requests_are_one_line_errors():
    t, v = _cosine(n=12)
    with pytest.raises(SymfallError, match="noise level needs a trajectory"):
        derivatives(series_from_arrays(t, v), "auto")
    with pytest.raises(SymfallError, match="'auto'"):
        derivatives(series_from_arrays(*_cosine(n=100)), "smooth")
    assert parse_smooth("auto") == "auto" and parse_smooth(" AUTO ") == "auto"
    assert parse_smooth("none") is None and parse_smooth("7,2") == (7, 2)


def test_shipped_benchmark_noise_is_found_and_smoothed():
    """σ_m of the shipped series is recovered within 10 %: the estimator's SE there is 1.8 %, and
    the signal's own step-scale content (the breaks, relaxing within τ_v = 2 frames) adds about
    +2 % on average over noise realisations (measured by generating the series without noise);
    10 % > 2 % + 3 · 1.8 %.  White noise is 3/4 of the raw E v''² (6σ_m²/E v''²), and the chosen
    filter must at least halve that share."""
    d = derivatives(read_series(benchmark_path()), "auto")
    true = BenchmarkParameters().sigma_m
    assert abs(d.noise["sigma_m"] / true - 1) < 0.10
    assert d.smooth is not None
    assert d.noise["share_ddv2"] > 0.6
    assert d.noise["share_ddv2_after"] < d.noise["share_ddv2"] / 2
    assert d.noise["share_dv2_after"] < d.noise["share_dv2"] / 2
