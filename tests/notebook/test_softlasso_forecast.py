"""``SoftLasso.forecast`` and ``SoftLasso.predict``: the fitted model's Kalman forecast from the
estimator, the same numbers as ``symfall.forecast`` on its model."""

from __future__ import annotations

import numpy as np
import pytest

import symfall


def test_the_estimator_forecasts_its_series_and_new_arrays(fitted, bench):
    _, v = bench
    f = fitted.forecast(steps=5)
    assert f.shape == (v.size, 5)
    np.testing.assert_array_equal(f, symfall.forecast(fitted.model_, fitted.series_, 5))
    new = fitted.forecast(v[:300] + 0.1, steps=2)
    assert new.shape == (300, 2) and np.all(np.isfinite(new))
    p = fitted.predict(steps=3)
    assert np.all(np.isnan(p[:3]))
    np.testing.assert_array_equal(p[3:], f[:-3, 2])
    one = np.sqrt(np.mean((v[1:] - f[:-1, 0]) ** 2))
    last = np.sqrt(np.mean((v[1:] - v[:-1]) ** 2))
    assert one < last  # the filter beats repeating the last value one step ahead


def test_an_unfitted_estimator_refuses_to_forecast():
    with pytest.raises(symfall.NotFittedError, match="forecast"):
        symfall.SoftLasso().forecast(steps=2)
