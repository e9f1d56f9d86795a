"""The report's prediction of the held-out part (symfall/report/forecast_check.py): the training
fit's recursion forecast by its Kalman filter against statsmodels' AutoReg, out of sample.

Truth here is the yardstick itself: the AR(p) by AIC the record makes (numpy least squares:
statsmodels is a test dependency, not symfall's) is statsmodels' AutoReg, p and forecasts as
statsmodels makes them (``AutoRegResults.predict`` on the whole series with the coefficients fitted
on the training part), and the shipped benchmark's recursion must predict its held-out half
within issue-31's target, 1.1 times AutoReg's RMSE at 1 and 10 steps (measured 1.005 and 1.016).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from symfall.errors import SymfallError
from symfall.report.forecast_check import autoreg_forecasts, forecast_numbers


@pytest.mark.parametrize("order, max_order", [(2, 8), (5, 20)])
def test_the_ar_yardstick_is_statsmodels_autoreg(order, max_order):
    """The record's AR(p): p is the one ``ar_select_order(..., ic="aic", trend="c")`` picks, and
    the forecasts are statsmodels' own to 1e-9: one step ahead ``predict`` of the parameters
    fitted on the training part applied to the whole series, h steps ahead
    ``apply(y[:t + 1]).forecast(h)``.  Series: an AR(``order``) of 3000 samples."""
    from scipy.signal import lfilter
    from statsmodels.tsa.ar_model import AutoReg, ar_select_order

    rng = np.random.default_rng(order)
    poles = np.linspace(0.55, 0.85, order) * np.exp(1j * np.linspace(0.2, 1.2, order))
    a = np.real(np.poly(np.r_[poles[: (order + 1) // 2], np.conj(poles[: order // 2])]))
    y = 3.0 + lfilter([1.0], a, rng.standard_normal(3000))
    train, origins = y[:2000], np.arange(2000, 2990)
    p, (pred,) = autoreg_forecasts(train, [y], [origins], 5, max_order=max_order)
    lags = ar_select_order(train, maxlag=max_order, ic="aic", trend="c").ar_lags
    assert p == (max(lags) if lags else 0)
    res = AutoReg(train, lags=p, trend="c").fit()
    one = res.apply(y).predict(start=2001, end=2990)
    assert np.allclose(pred[:, 0], one, rtol=0, atol=1e-9)
    for t in (2000, 2500, 2989):
        assert np.allclose(pred[t - 2000], res.apply(y[:t + 1]).forecast(5), rtol=0, atol=1e-9)


def test_the_ar_yardstick_picks_statsmodels_order_on_the_benchmark():
    """On the shipped benchmark's first half, up to p = 60: the same p as ar_select_order."""
    import symfall
    from statsmodels.tsa.ar_model import ar_select_order

    from symfall.report.forecast_check import autoreg_order
    from symfall.series.reading import read_series

    v = np.asarray(read_series(symfall.benchmark_path()).v[:20_000])
    assert autoreg_order(v, 60) == max(ar_select_order(v, maxlag=60, ic="aic", trend="c").ar_lags)


def test_the_benchmarks_recursion_predicts_its_held_out_half_as_well_as_autoreg():
    """Fitted on the first half of the shipped benchmark, the recursion's forecast of the
    second half is within 1.1 times AutoReg's (p by AIC) RMSE at 1 and 10 steps, and beats the
    mean and the last value; a recursion that ignores the tracking noise (and the filter's floor
    near the Nyquist frequency, which would otherwise take its place: 1.007) does not (1-step
    ratio measured 1.32)."""
    import dataclasses

    import symfall
    from symfall.learning.estimator import estimate
    from symfall.report.validation import split_series
    from symfall.series.reading import read_series

    series = read_series(symfall.benchmark_path())
    train, _ = split_series(series)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = estimate(train, replicates=0, chain="none").model
    pr = forecast_numbers(series, fit, 0.5)
    assert pr["origins"] == 20_000 - 10 and pr["trajectories"] == 1
    for h in ("1", "10"):
        assert pr["ratio_to_autoreg"][h] <= 1.1, pr
        assert pr["rmse"]["model"][h] < min(pr["rmse"]["mean"][h], pr["rmse"]["last"][h]), pr
    lik = fit.extra["estimators"]["likelihood"]
    deaf = {k: v for k, v in lik.items() if k != "noise_band"}  # nor the floor near π
    deaf["values"] = {**lik["values"], "noise_variance": 0.0}
    broken = dataclasses.replace(fit, extra={**fit.extra, "estimators": {
        **fit.extra["estimators"], "likelihood": deaf}})
    assert forecast_numbers(series, broken, 0.5)["ratio_to_autoreg"]["1"] > 1.1


def test_a_series_too_short_to_hold_out_ten_steps_is_one_error():
    """30 samples: a held-out half of 15 leaves no 10-step target after a training part of more
    than 20 samples; the record says so (the report then prints it as not computed)."""
    from symfall.series.arrays import series_from_arrays

    short = series_from_arrays(np.arange(30) * 0.02, 2 + np.sin(np.arange(30)), sign="keep")
    with pytest.raises(SymfallError, match="held-out part longer than 10 steps"):
        forecast_numbers(short, None, 0.5)


@pytest.mark.parametrize("seed", [1, 2])
def test_the_records_rmse_is_the_true_models_error_on_synthetic_truth(seed):
    """An AR(2) (φ = 1.5, −0.6, σ_u = 0.1 cm/s, no tracking noise) of 20 000 samples, forecast
    by its own true filter: the record's RMSE at 1 and 10 steps is the model's h-step error sd
    (``error_variance``) and the AR(p)'s (p by AIC, at least 2) is the same within Monte Carlo
    error.
    The tolerance: m ≈ 10⁴ squared errors of an MA(h − 1) have var(MSE)/MSE² ≈ (2/m) Σ_k ρ_e(k)²
    over |k| < h, ρ_e the errors' acf (ψ weights of the AR(2)); 4 of its sd on the MSE (measured
    |z| ≤ 1.03 over both seeds, horizons and predictors)."""
    from scipy.signal import lfilter

    from symfall.learning.kalman import state_space
    from symfall.series.arrays import series_from_arrays

    phi1, phi2, sigma = 1.5, -0.6, 0.1
    rng = np.random.default_rng(seed)
    v = 2.0 + lfilter([1.0], [1.0, -phi1, -phi2], sigma * rng.standard_normal(22_000))[2000:]
    series = series_from_arrays(np.arange(v.size) * 0.02, v, velocity_unit="cm/s", sign="keep")
    ss = state_space(phi1, phi2, sigma**2, 0.0, 2.0)
    pr = forecast_numbers(series, ss, 0.5)
    psi = lfilter([1.0], [1.0, -phi1, -phi2], np.r_[1.0, np.zeros(9)])  # the MA(∞) weights
    for h in (1, 10):
        true = float(ss.error_variance(h)[-1])
        assert true == pytest.approx(sigma**2 * np.sum(psi[:h] ** 2), rel=1e-9)
        gam = [np.sum(psi[:h - k] * psi[k:h]) for k in range(h)]  # the errors' autocovariance
        rel_sd = math.sqrt(2 / pr["origins"] * (1 + 2 * sum((g / gam[0]) ** 2 for g in gam[1:])))
        for who in ("model", "autoreg"):
            mse = pr["rmse"][who][str(h)] ** 2
            assert abs(mse / true - 1) < 4 * rel_sd, (who, h, mse, true, rel_sd)
    assert pr["autoreg_order"] >= 2 and pr["rmse"]["model"]["1"] < pr["rmse"]["last"]["1"]
