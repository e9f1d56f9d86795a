"""The memory statistics: the AR(2) correlation time, Sokal's window, the initial-value test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symfall.errors import SymfallError
from symfall.patterns.memory import (ar2_acf, ar2_integrated_time, ar2_start_response,
                                     initial_value_test, sokal_integrated_time,
                                     transient_length, two_sample_z)

#: The recursion of the shipped moment-matched models (φ1, φ2), spectral radius 0.806.
PHI1, PHI2 = 1.535720903302204, -0.6502393083143111


def _ar2(phi1, phi2, runs, steps, seed):
    """Stationary AR(2) runs (a long burn-in, normal noise)."""
    rng = np.random.default_rng(seed)
    burn = 2000
    e = rng.standard_normal((runs, steps + burn))
    x = np.zeros((runs, steps + burn))
    for n in range(2, steps + burn):
        x[:, n] = phi1 * x[:, n - 1] + phi2 * x[:, n - 2] + e[:, n]
    return x[:, burn:]


def _roots_radius(phi1, phi2):
    return max(abs(z) for z in np.roots([1.0, -phi1, -phi2]))


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.9, 1.9), st.floats(-0.95, 0.95))
def test_closed_form_tau_is_the_sum_of_the_exact_acf(phi1, phi2):
    rho = _roots_radius(phi1, phi2)
    if rho > 0.95:
        return
    lags = int(math.log(1e-14) / math.log(max(rho, 1e-3))) + 10
    acf = ar2_acf(phi1, phi2, lags)
    assert abs(acf[-1]) < 1e-10 * (1 + lags)
    assert ar2_integrated_time(phi1, phi2) == pytest.approx(1 + 2 * acf[1:].sum(), rel=1e-9,
                                                           abs=1e-9)


def test_exact_tau_of_the_shipped_recursion_and_the_lag10_cut():
    assert ar2_integrated_time(PHI1, PHI2) == pytest.approx(5.8964, abs=1e-4)
    assert 1 + 2 * ar2_acf(PHI1, PHI2, 10)[1:].sum() == pytest.approx(6.4783, abs=1e-4)


def test_sokal_estimate_finds_the_exact_tau_not_the_lag10_cut():
    x = _ar2(PHI1, PHI2, runs=4, steps=100_000, seed=3)
    est = sokal_integrated_time(x)
    exact = ar2_integrated_time(PHI1, PHI2)
    cut = 1 + 2 * ar2_acf(PHI1, PHI2, 10)[1:].sum()
    assert est["window_found"] and est["window"] >= 5 * est["tau"]
    assert abs(est["tau"] - exact) < 4 * est["se"]
    assert abs(est["tau_lag10"] - cut) < 4 * est["se"]  # the cut sum estimates the cut, not τ
    assert abs(cut - exact) > 4 * est["se"]


def test_sokal_refuses_short_or_constant_runs():
    with pytest.raises(SymfallError):
        sokal_integrated_time(np.ones(100))
    with pytest.raises(SymfallError):
        sokal_integrated_time(np.arange(10.0))


@settings(max_examples=40, deadline=None)
@given(st.floats(-5, 5), st.integers(1, 60))
def test_start_response_is_the_noise_free_recursion(offset, steps):
    d = ar2_start_response(PHI1, PHI2, offset, steps)
    x = [offset, offset]
    for _ in range(steps):
        x.append(PHI1 * x[-1] + PHI2 * x[-2])
    np.testing.assert_allclose(d, x[2:], rtol=1e-12, atol=1e-12)


def test_transient_length():
    assert transient_length(0.8063741738884691) == 26
    with pytest.raises(SymfallError):
        transient_length(1.0)


def test_two_sample_z_is_antisymmetric_and_scales():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0, 1, 50), rng.normal(0.5, 2, 80)
    assert two_sample_z(a, b) == pytest.approx(-two_sample_z(b, a))
    assert two_sample_z(3 * a, 3 * b) == pytest.approx(two_sample_z(a, b))


def test_initial_value_test_detects_a_start_and_not_its_absence():
    """Runs from far starts (offset 40 standard deviations) with a short window: dependence;
    the same runs after their transient, and stationary against stationary: none."""
    x = _ar2(PHI1, PHI2, runs=400, steps=120, seed=5)
    sd = x.std()
    started = x[:200].copy()
    far = np.where(np.arange(200) % 2 == 0, 40 * sd, -40 * sd)[:, None]
    started += far * ar2_start_response(PHI1, PHI2, 1.0, 120)[None, :]
    first, after = initial_value_test(started, x[200:], 0.0, [(0, 26), (94, 120)])
    assert first["depends"] and first["z_spread"] > first["critical_z"]
    assert abs(first["z_mean"]) < first["critical_z"]  # symmetric starts: the mean cannot see it
    assert not after["depends"]
    (same,) = initial_value_test(x[:200], x[200:], 0.0, [(0, 26)])
    assert not same["depends"]
    assert same["z_mean"] == pytest.approx(same["mean_difference"] / same["se_difference"])
