"""The fitted model's forecast, its Kalman filter (symfall/learning/kalman.py).

Truth: the likelihood's model simulated here with known parameters (the recursion by
``lfilter``, the drive white or with memory, white tracking noise on the velocities, or on
positions then differenced by symfall's own reader), independently of the state space.  The
filter is checked against references that do not use it: the innovation variances that
Durbin–Levinson (``scipy.linalg.solve_toeplitz``) gives from the autocovariance of the model's
spectrum, Kolmogorov–Szegő's limit, and the empirical mean square of the forecast errors on long
simulated series, with Monte Carlo tolerances derived from the errors' own law.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_toeplitz
from scipy.signal import lfilter

import symfall
from _recursions import _fit
from symfall.errors import SymfallError
from symfall.learning.kalman import (filter_series, forecast, forecast_scores, model_state_space,
                                     predict, state_space)
from symfall.series.arrays import series_from_arrays
from symfall.series.positions import series_from_positions

DT = 0.02
#: The benchmark's fitted recursion (models/fit.json): φ1, φ2, σ_u² [cm²/s²], the drive's
#: memory κ, r, and the tracking noise σ [cm/s] on velocities.
PHI1, PHI2, SIGMA_U2, KAPPA, R = 1.852, -0.869, 0.00456, 0.976, 0.0376
SIGMA_V = 0.086
#: The same noise level read on positions: σ_z [cm] such that the differenced noise's variance
#: σ_z²/(2 dt²) is σ_v²: the velocity noise of the benchmark, now correlated −½ at lag 2.
SIGMA_Z = SIGMA_V * DT * math.sqrt(2.0)
VBAR = 2.2
#: |z| beyond which a Monte Carlo check fails: P(|N(0,1)| > 4) = 6e-5.
Z = 4.0


def _model(measurement: str = "velocity", memory: bool = True, sigma: float | None = None):
    if sigma is None:
        sigma = SIGMA_V if measurement == "velocity" else SIGMA_Z
    return state_space(PHI1, PHI2, SIGMA_U2, sigma**2, VBAR, measurement=measurement, dt=DT,
                       kappa=KAPPA if memory else 0.0, r=R if memory else 0.0, unit="cm/s")


def _spectrum(measurement: str, memory: bool, M: int = 1 << 16) -> np.ndarray:
    """2π f(ω_j) of the observed velocity on M frequencies 2πj/M, from the likelihood's
    definitions: σ_u² drive(ω) F(ω)/A(ω) + σ² N(ω), F the two-frame average's cos²(ω/2)."""
    w = 2 * np.pi * np.arange(M) / M
    A = np.abs(1 - PHI1 * np.exp(-1j * w) - PHI2 * np.exp(-2j * w)) ** 2
    k, r = (KAPPA, R) if memory else (0.0, 0.0)
    drive = (1 - r) + r * (1 - k**2) / np.abs(1 - k * np.exp(-1j * w)) ** 2
    if measurement == "velocity":
        return SIGMA_U2 * drive / A + SIGMA_V**2
    return SIGMA_U2 * drive * np.cos(w / 2) ** 2 / A + SIGMA_Z**2 * np.sin(w) ** 2 / DT**2


def _simulate(n: int, seed: int, measurement: str = "velocity", memory: bool = True):
    """n observed velocities of the model [cm/s]: a Series (positions: read by
    series_from_positions, symfall's central difference of z_n = Σ x dt + white noise)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    burn = 5000
    k, r = (KAPPA, R) if memory else (0.0, 0.0)
    slow = lfilter([1.0], [1.0, -k], math.sqrt(SIGMA_U2 * r * (1 - k**2))
                   * rng.standard_normal(n + burn + 2))
    u = math.sqrt(SIGMA_U2 * (1 - r)) * rng.standard_normal(n + burn + 2) + slow
    x = lfilter([1.0], [1.0, -PHI1, -PHI2], u)[burn:]
    t = np.arange(n + 2) * DT
    if measurement == "velocity":
        v = VBAR + x[:n] + SIGMA_V * rng.standard_normal(n)
        return series_from_arrays(t[:n], v, velocity_unit="cm/s", sign="keep")
    z = np.cumsum(VBAR + x) * DT + SIGMA_Z * rng.standard_normal(n + 2)
    return series_from_positions(t, z, unit="cm", sign="keep")


# --------------------------------------------------------------------------------------------
# (a) the filter's innovation variances are the model's, computed without the filter
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("measurement", ["velocity", "position"])
@pytest.mark.parametrize("memory", [False, True])
def test_the_innovation_variances_are_durbin_levinsons(measurement, memory):
    """F_m, the filter's 1-step error variance after m observations, equals Durbin–Levinson's
    v_m = γ(0) − γ_{1:m}ᵀ Γ_m⁻¹ γ_{1:m} from the autocovariance γ(h) = (1/M) Σ_j 2πf(ω_j) e^{iω_j h}
    of the model's spectrum.  Tolerance 1e-8 relative: the M = 2¹⁶-point sum's aliasing is
    Σ_{j≠0} γ(h + jM) ~ 0.976^M (nothing), its rounding ~ log₂M·ε = 4e-15 of max f, and the
    Toeplitz solve multiplies that by its condition number, max f / min f ≤ 1e6 here: ≤ 1e-8
    (measured: 1.5e-11 at worst).  Ignoring the noise, or white noise in place of the position
    reading's lag-2 correlation, is off by 10 % to a factor 4."""
    ss = _model(measurement, memory)
    gamma = np.fft.ifft(_spectrum(measurement, memory)).real[:302]
    _, F, _ = ss.gains(400)
    for m in (1, 2, 5, 20, 100, 300):
        a = solve_toeplitz(gamma[:m], gamma[1:m + 1])
        v = gamma[0] - a @ gamma[1:m + 1]
        assert F[min(m, F.size - 1)] == pytest.approx(v, rel=1e-8), m
    assert F[0] == pytest.approx(gamma[0], rel=1e-8)  # nothing observed yet: the variance


@pytest.mark.parametrize("memory", [False, True])
def test_the_settled_innovation_variance_is_kolmogorovs(memory):
    """The settled F is the innovation variance of the observed series, exp((1/M) Σ log 2πf)
    (Kolmogorov–Szegő; the M-point mean of an analytic periodic function converges
    geometrically: 1e-10 relative, measured 1e-15)."""
    F = _model("velocity", memory).error_variance(1)[0]
    assert F == pytest.approx(math.exp(np.mean(np.log(_spectrum("velocity", memory)))),
                              rel=1e-10)


# --------------------------------------------------------------------------------------------
# (b), (c) the forecast's errors on long simulated series have the variances the filter states
# --------------------------------------------------------------------------------------------
def _z_one_step(ss, series) -> float:
    """z of the mean square of the 1-step errors against the filter's own variances: the
    innovations ν_t of the true Gaussian model are independent N(0, F_t), so
    z = (Σν² − ΣF)/√(2 ΣF²) is N(0, 1)."""
    a, F = filter_series(ss, series.v)
    nu = series.v - ss.vbar - a[:-1] @ ss.H
    return float((np.sum(nu**2) - np.sum(F)) / math.sqrt(2 * np.sum(F**2)))


def _z_h_step(ss, series, h: int) -> float:
    """z of the mean square of the settled h-step errors (origins past the first 20 000).
    e_{t+h|t} = Σ_{j<h} ψ_j ν_{t+h−j} (ψ_0 = 1, ψ_j = H T^{j−1} K) is an MA(h − 1) of the
    innovations: var e = F Σψ_j², γ_e(k) = F Σ_j ψ_j ψ_{j+k}, and the mean of n squared
    errors has variance (2/n) Σ_{|k|<h} γ_e(k)² (Gaussian), so z is N(0, 1)."""
    K, F, _ = ss.gains(1 << 20)
    K, F = K[-1], F[-1]
    psi = np.array([1.0] + [ss.H @ np.linalg.matrix_power(ss.T, j - 1) @ K
                            for j in range(1, h)])
    gam = np.array([F * psi[:h - k] @ psi[k:] for k in range(h)])
    assert gam[0] == pytest.approx(ss.error_variance(h)[-1], rel=1e-9)
    y = series.v
    err = (y[h:] - forecast(ss, y, h)[:-h, -1])[20_000:]
    var_ms = 2.0 / err.size * (gam[0] ** 2 + 2 * np.sum(gam[1:] ** 2))
    return float((np.mean(err**2) - gam[0]) / math.sqrt(var_ms))


@pytest.mark.parametrize("memory", [False, True])
def test_the_errors_have_the_stated_variance_on_velocities(memory):
    """200 000 velocities with white noise: the 1-step errors' mean square matches ΣF_t/n
    within |z| < 4 (sd √(2ΣF²)/n, 0.3 % of F), the 10-step errors' within |z| < 4 of the MA
    law's (measured |z| ≤ 0.71); a filter that ignores the noise (σ = 0) or doubles it is
    beyond |z| = 20 (measured 2180 and 180)."""
    series = _simulate(200_000, 1 + memory, memory=memory)
    ss = _model("velocity", memory)
    assert abs(_z_one_step(ss, series)) < Z
    assert abs(_z_h_step(ss, series, 10)) < Z
    for wrong in (0.0, 2 * SIGMA_V):
        assert abs(_z_one_step(_model("velocity", memory, sigma=wrong), series)) > 20


def test_the_errors_have_the_stated_variance_on_positions():
    """(c) 200 000 positions with white noise σ_z, differenced by symfall's reader: the
    position model's 1-step and 10-step errors match its variances (|z| < 4); the velocity
    model with the same noise variance σ_z²/(2dt²) taken as white (the lag-2 correlation
    ignored) is beyond |z| = 10 (measured 14.2), and its 1-step RMSE is worse (0.161 against
    0.134 cm/s)."""
    series = _simulate(200_000, 3, "position")
    ss = _model("position")
    assert abs(_z_one_step(ss, series)) < Z
    assert abs(_z_h_step(ss, series, 10)) < Z
    white = _model("velocity", sigma=SIGMA_Z / (DT * math.sqrt(2.0)))
    assert abs(_z_one_step(white, series)) > 10
    good, bad = (forecast_scores(m, series, 1)["rmse"]["model"][0] for m in (ss, white))
    assert good < bad


# --------------------------------------------------------------------------------------------
# (d) fitted, then forecast
# --------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_a_fitted_model_forecasts_as_well_as_the_truth():
    """Fit 40 000 velocities of the model (drive memory, white noise), forecast 20 000 fresh
    ones: the fitted model's 1-step and 10-step RMSE within 3 % of the true parameters'
    (measured: 3e-7 and 1e-4 relative), below the mean's and the last value's."""
    model = _fit(_simulate(40_000, 7)).model
    test = _simulate(20_000, 8)
    fitted = forecast_scores(model, test, 10)["rmse"]
    true = forecast_scores(_model(), test, 10)["rmse"]
    for h in (1, 10):
        assert fitted["model"][h - 1] <= 1.03 * true["model"][h - 1], h
        assert fitted["model"][h - 1] < min(fitted["mean"][h - 1], fitted["last"][h - 1]), h


# --------------------------------------------------------------------------------------------
# The API's shapes and refusals
# --------------------------------------------------------------------------------------------
def test_forecast_shapes_trajectories_and_alignment():
    """(n, H): each trajectory filtered from its own start (the same rows as filtering it
    alone); ``predict`` aligns column h − 1 with the target; 1 step ahead of sample i is the
    filter's prediction of sample i + 1."""
    y = _simulate(3000, 5).v
    ss = _model()
    both = forecast(ss, [y[:1000], y[1000:]], 4)
    assert both.shape == (3000, 4)
    np.testing.assert_allclose(both[1000:], forecast(ss, y[1000:], 4), rtol=0, atol=1e-12)
    a, _ = filter_series(ss, y)
    np.testing.assert_allclose(both[:999, 0], VBAR + a[1:1000] @ ss.H, atol=1e-12)
    aligned = predict(ss, y, 3)
    assert np.all(np.isnan(aligned[:3]))
    np.testing.assert_allclose(aligned[3:], forecast(ss, y, 3)[:-3, 2], atol=1e-12)


def test_the_shipped_model_forecasts_its_data_and_refuses_a_mismatch():
    """models/fit.json on the shipped benchmark: 1-step RMSE below the last value's, 10-step
    below the mean's; a series of another time step or unit is refused, one line."""
    model = symfall.load_model("models/fit.json")
    series = symfall.read_series(symfall.benchmark_path())
    scores = forecast_scores(model, series, 10)["rmse"]
    assert scores["model"][0] < scores["last"][0]
    assert scores["model"][9] < scores["mean"][9]
    other = series_from_arrays(np.arange(500) * 0.01, series.v[:500], velocity_unit="cm/s")
    with pytest.raises(SymfallError, match="time step"):
        symfall.forecast(model, other, 2)
    mm = series_from_arrays(series.t[:500], series.v[:500] * 10, velocity_unit="mm/s")
    with pytest.raises(SymfallError, match="mm/s"):
        symfall.forecast(model, mm, 2)
    with pytest.raises(SymfallError, match="steps"):
        symfall.forecast(model, series, 0)


def test_a_model_without_the_likelihood_or_stationarity_is_refused():
    model = symfall.load_model("models/fit.json")
    model.extra["estimators"] = {"paper": model.extra["estimators"]["paper"]}
    with pytest.raises(SymfallError, match="no likelihood fit"):
        symfall.forecast(model, np.ones(50), 1)
    with pytest.raises(SymfallError, match="not stationary"):
        state_space(1.0, 0.0, 1.0, 0.0)


def test_predict_aligns_each_trajectory_even_a_short_one():
    """Trajectories of 2, 5 and 300 samples, 3 steps ahead: NaN where no origin lies 3 samples
    before, else the forecast made 3 samples earlier in the same trajectory."""
    y = _simulate(307, 6).v
    pieces = [y[:2], y[2:7], y[7:]]
    ss = _model()
    p = predict(ss, pieces, 3)
    assert p.shape == (307,)
    assert np.all(np.isnan(p[:5])) and np.all(np.isnan(p[7:10]))
    np.testing.assert_allclose(p[5:7], forecast(ss, pieces[1], 3)[:2, 2], atol=1e-12)
    np.testing.assert_allclose(p[10:], forecast(ss, pieces[2], 3)[:-3, 2], atol=1e-12)


@pytest.mark.parametrize("bad", [np.ones((3, 3)), "abc", [], [np.ones(3), np.ones((2, 2))],
                                 np.array([1.0, np.nan])])
def test_data_that_are_not_velocity_arrays_are_refused(bad):
    with pytest.raises(SymfallError, match="forecast: the"):
        forecast(_model(), bad, 1)


def test_a_pandas_series_or_a_list_of_numbers_is_one_trajectory():
    import pandas as pd
    y = _simulate(200, 9).v
    expected = forecast(_model(), y, 2)
    np.testing.assert_array_equal(forecast(_model(), pd.Series(y), 2), expected)
    np.testing.assert_array_equal(forecast(_model(), list(y), 2), expected)


# --------------------------------------------------------------------------------------------
# (e) noise-free smooth motions: the floor at the Nyquist frequency
# --------------------------------------------------------------------------------------------
def _noise_free_smooth(tmp_path, frames: int = 8000, cut_share: float = 0.7):
    """The two-state motion (tests/_motions.py, seed 1, ``frames`` frames) read exactly (0 px) as
    its velocity column, fitted on its first ``cut_share``: (model, velocities, cut)."""
    import warnings

    from _motions import observe, two_state_motion

    readings = observe(two_state_motion(seed=1, frames=frames), 0.0, seed=2)
    frame = readings.frame("velocities")
    cut = int(round(cut_share * len(frame)))
    frame.iloc[:cut].to_csv(tmp_path / "part.csv", index=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        part = symfall.read_series(tmp_path / "part.csv", **readings.options("velocities"))
        model = symfall.estimate(part, replicates=0, chain="none").model
    return model, np.asarray(frame["v_cm_s"], dtype=float), part.n


def _judged(y, cut, pred, h):
    """RMSE of the h-step forecasts ``pred`` (forecast's rows) made at the origins from ``cut``
    to 10 steps before the end (the same origins for every horizon)."""
    origins = np.arange(cut, y.size - 10)
    return float(np.sqrt(np.mean((y[origins + h] - pred[origins, h - 1]) ** 2)))


def test_a_noise_free_smooth_motion_is_forecast_below_the_last_value(tmp_path):
    """A smooth motion read without tracking noise (8000 frames, fitted on the first 70 %): the
    fit takes the "position" reading (the velocity column as central differences of positions)
    with σ² ≈ 0, whose observed spectrum vanishes at ω = π where the data's does not.  Without
    the floor the filter amplified the data's power at π and its 1-step RMSE out of sample was
    6 times the last value's (0.63 against 0.108 cm/s; 10-step 3.7 against 0.86).  With the
    floor (the data's own level near π, stored in the model file) the 1-step RMSE is under half
    the last value's (measured 0.028), the 10-step under the last value's (0.62), and the
    filter's own 1-step sd within a factor 1.5 of the 1-step RMSE (0.026)."""
    model, y, cut = _noise_free_smooth(tmp_path)
    pred = forecast(model, y, 10)
    last = {h: float(np.sqrt(np.mean((y[cut + h:] - y[cut:-h]) ** 2))) for h in (1, 10)}
    ours = {h: _judged(y, cut, pred, h) for h in (1, 10)}
    assert ours[1] < 0.5 * last[1], (ours, last)
    assert ours[10] < last[10], (ours, last)
    lik = model.extra["estimators"]["likelihood"]
    assert lik["measurement"] == "position" and lik["values"]["noise_variance"] < 1e-6
    level = lik["noise_band"]["nyquist_level"]  # the data's 2πf near π, Hann-tapered
    ss = model_state_space(model)
    assert 0 < ss.floor <= level and ss.R == ss.floor
    sd = float(np.sqrt(ss.error_variance(1)[0]))
    assert sd / 1.5 < ours[1] < 1.5 * sd, (ours[1], sd)


def test_differenced_noise_free_positions_get_no_floor():
    """The other side: a noise-free motion's positions differenced by symfall vanish at ω = π,
    as the "position" model does, so the data's level there (Hann-tapered) is far below the
    untapered periodogram's leakage and the filter adds no floor (measured on 20 000 frames:
    4e-10 cm²/s², 3e-5 of the velocity column's; a floor at the noise band's fit extrapolated
    to π, 4e-6, cost 20 % of the 1-step RMSE)."""
    import warnings

    from _motions import observe, two_state_motion

    readings = observe(two_state_motion(seed=1, frames=4000), 0.0, seed=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = readings.fit("positions", replicates=0, chain="none")
    lik = model.extra["estimators"]["likelihood"]
    assert lik["measurement"] == "position"
    assert model_state_space(model).floor == 0.0, lik["noise_band"]


def test_a_noise_free_smooth_motion_is_forecast_as_well_as_autoreg(tmp_path):
    """The same out of sample against statsmodels' AutoReg (p by AIC up to 60, fitted on the
    same first 70 %; statsmodels is the test extra's, not symfall's): 1-step and 10-step
    RMSE within 25 % and 10 % of its (measured 1.01 and 1.016; without the floor 23 and 6 times
    AutoReg's)."""
    from statsmodels.tsa.ar_model import AutoReg, ar_select_order

    model, y, cut = _noise_free_smooth(tmp_path)
    pred = forecast(model, y, 10)
    lags = list(ar_select_order(y[:cut], maxlag=60, ic="aic", trend="c").ar_lags or [])
    res = AutoReg(y[:cut], lags=lags, trend="c").fit()
    const, coef = float(res.params[0]), np.asarray(res.params[1:], dtype=float)
    origins = np.arange(cut, y.size - 10)
    window = np.stack([y[origins - j] for j in range(max(lags))], axis=1)
    theirs = np.full((y.size, 10), np.nan)
    for h in range(10):
        nxt = const + sum(c * window[:, lag - 1] for c, lag in zip(coef, lags))
        theirs[origins, h] = nxt
        window = np.column_stack([nxt, window[:, :-1]])
    for h, factor in ((1, 1.25), (10, 1.10)):
        assert _judged(y, cut, pred, h) < factor * _judged(y, cut, theirs, h), h
