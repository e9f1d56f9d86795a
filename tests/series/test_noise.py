"""The tracking-noise model (symfall.series.noise): its shape, its units, its estimate.

Monte Carlo tolerances come from the estimator's own standard error; the signals are those of
tests/_generators.py, whose noise-free truth is known.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import _generators as G
from symfall.errors import SymfallError
from symfall.series import noise as N
from symfall.series.arrays import series_from_arrays
from symfall.series.reading import read_series


def test_the_shapes_are_the_difference_maps_applied_to_white_noise():
    np.testing.assert_allclose(N.noise_shape("velocity", 0.02),
                               [[1, 0, -2], [0, 0.5, 0], [-2, 0, 6]], atol=1e-15)
    dt = 0.37
    np.testing.assert_allclose(N.noise_shape("position", dt),
                               np.array([[2, 0, -4], [0, 1.5, 0], [-4, 0, 10]]) / (2 * dt) ** 2,
                               rtol=1e-14, atol=1e-15)


def test_the_shape_is_the_covariance_a_simulation_measures():
    """(v, v', v'') of white position noise: the sample covariance over 2·10⁵ rows within
    4 standard errors (an entry's s.e. is about sqrt((S_aa S_bb + S_ab²)/n))."""
    rng = np.random.default_rng(1)
    m = rng.standard_normal(200_004)
    v = (m[2:] - m[:-2]) / (2 * 0.5)
    u = np.vstack([v[1:-1], 0.5 * (v[2:] - v[:-2]), v[2:] - 2 * v[1:-1] + v[:-2]])
    s = N.noise_shape("position", 0.5)
    got = u @ u.T / u.shape[1]
    se = np.sqrt((np.outer(np.diag(s), np.diag(s)) + s**2) / u.shape[1])
    assert np.all(np.abs(got - s) < 4 * se + 1e-12)


@pytest.mark.parametrize("text, mode, value, unit", [
    ("auto", "auto", None, None), ("none", "none", None, None), (None, "auto", None, None),
    ("0.3px", "given", 0.3, "px"), ("0.004 cm", "given", 0.004, "cm"),
    ("0.08cm/s", "given", 0.08, "cm/s"), ((2, "um"), "given", 2.0, "um"), ("0mm", "none", None, None),
    (0.05, "given", 0.05, None)])
def test_the_option_reads_auto_none_and_a_level_with_its_unit(text, mode, value, unit):
    spec = N.parse_tracking_noise(text)
    assert (spec.mode, spec.value, spec.unit) == (mode, value, unit)


@pytest.mark.parametrize("text, words", [
    ("-1px", "finite number >= 0"), ("-0.3", "finite number >= 0"), ("1 parsec", "unknown unit"),
    ("0.1cm/min", "unknown unit"), ([1], "takes auto"), ("inf px", "with its unit")])
def test_a_bad_level_is_one_line(text, words):
    with pytest.raises(SymfallError, match=words):
        N.parse_tracking_noise(text)


def test_a_given_level_is_converted_to_the_datas_unit(tmp_path):
    f = tmp_path / "track.csv"
    y = np.cumsum(np.full(300, 4.0)) + np.random.default_rng(0).normal(0, 0.3, 300)
    f.write_text("frame,y_px\n" + "\n".join(f"{i},{v}" for i, v in enumerate(y)))
    s = read_series(f, position_col="y_px", fps=50, scale="0.0125cm")
    m = N.noise_model(s, "0.3px")
    assert (m.observed, m.unit) == ("position", "cm") and m.sigma == pytest.approx(0.00375)
    assert N.noise_model(s, "37.5um").sigma == pytest.approx(0.00375)
    with pytest.raises(SymfallError, match="noise is a length"):
        N.noise_model(s, "0.1cm/s")
    v = series_from_arrays(np.arange(300) * 0.02, 2 + np.sin(np.arange(300) / 5), velocity_unit="mm/s")
    assert N.noise_model(v, "0.08cm/s").sigma == pytest.approx(0.8)
    with pytest.raises(SymfallError, match="the noise is a velocity"):
        N.noise_model(v, "0.3px")
    with pytest.raises(SymfallError, match="needs the pixel's length"):
        N.noise_model(v, "3px/s")


@pytest.mark.parametrize("name", sorted(G.SIGNALS))
@pytest.mark.parametrize("where", ["velocity", "position"])
def test_the_level_is_recovered_within_its_standard_error(name, where):
    """On every signal, noise on the velocities (6σ² = E s''², so as large as the signal's v'')
    or on the positions (the same velocity-noise variance): over 4 seeds the z-scores
    (σ̂² − σ²)/se have |mean| < 1.5 + 3/√4 and every |z| < 4."""
    zs = []
    for seed in range(4):
        v = G.SIGNALS[name](seed, 20_000)
        s2_signal = float(np.mean((v[2:] - 2 * v[1:-1] + v[:-2]) ** 2))
        sigma_v = math.sqrt(s2_signal / 6)
        if where == "velocity":
            s, sigma = G.velocity_series(v, sigma_v, seed), sigma_v
        else:
            sigma = sigma_v * math.sqrt(2) * G.DT
            s = G.position_series(v, sigma, seed)
        est = N.estimate_level(s)
        assert est["observed"] == where
        zs.append((est["variance"] - sigma**2) / est["variance_se"])
    assert abs(np.mean(zs)) < 1.5 + 3 / 2 and max(abs(z) for z in zs) < 4, zs


def test_positions_pin_the_level_better_than_velocities():
    """The same motion and velocity-noise variance: σ̂'s relative s.e. on positions is at most
    half that on velocities (position noise rises two powers of u above the signal model)."""
    v = G.benchmark(3, 20_000)
    sigma_v = 0.08
    a = N.estimate_level(G.velocity_series(v, sigma_v, 0))
    b = N.estimate_level(G.position_series(v, sigma_v * math.sqrt(2) * G.DT, 0))
    assert b["variance_se"] / b["variance"] < 0.5 * a["variance_se"] / a["variance"]


def test_groups_are_segmented_within_each_trajectory():
    v = G.ar1(0, 8000)
    s1 = series_from_arrays(np.arange(8000) * 0.02, v)
    g = np.repeat(["a", "b"], 4000)
    s2 = series_from_arrays(np.r_[np.arange(4000), np.arange(4000)] * 0.02, v, group=g)
    assert N.estimate_level(s2)["segments"] <= N.estimate_level(s1)["segments"]


def test_a_series_too_short_for_the_estimate_says_what_to_do():
    s = series_from_arrays(np.arange(60) * 0.02, np.sin(np.arange(60.0)))
    with pytest.raises(SymfallError, match="--tracking-noise 0.3px"):
        N.noise_model(s, "auto")
    assert N.noise_model(s, "none").sigma == 0.0


def test_a_level_beyond_the_doubles_is_one_line_not_an_overflow():
    """An integer level too large for a float (10**400) is refused as not finite, from the
    API as from a campaign spec, not an OverflowError."""
    with pytest.raises(SymfallError, match="finite number >= 0"):
        N.parse_tracking_noise(10 ** 400)
