"""estimate(): the fit with the values it was computed from, passed forward to the bootstrap."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from symfall.learning.bootstrap import coefficient_intervals
from symfall.learning.estimator import FitResult, estimate, fit_series
from symfall.learning.library import gram_matrix, library_matrix
from symfall.series.differences import derivatives
from symfall.series.reading import series_from_arrays


def _series(n=3000, seed=1):
    rng = np.random.default_rng(seed)
    x = lfilter([1.0], [1.0, -1.6, 0.8], rng.normal(size=n + 500))[500:]
    return series_from_arrays(np.arange(n) * 0.01, 25.0 + x)


@pytest.mark.parametrize("options", [{"alpha": 0.0, "terms": "paper"}, {}, {"alpha": "path"}])
def test_estimate_returns_the_model_of_fit_series_and_its_inputs(options):
    s = _series()
    r = estimate(s, **options)
    assert isinstance(r, FitResult)
    assert r.model.to_dict() == fit_series(s, **options).to_dict()
    d = derivatives(s)
    names = r.model.fit["terms"]
    np.testing.assert_array_equal(r.derivatives.v, d.v)
    np.testing.assert_array_equal(r.theta, library_matrix(d, names))
    np.testing.assert_array_equal(r.gram, gram_matrix(d, names))


def test_the_bootstrap_reuses_the_fit_with_identical_intervals():
    s = _series()
    r = estimate(s, alpha=0.0, terms="paper")
    a = coefficient_intervals(s, r.model, 99, np.random.default_rng(4))
    b = coefficient_intervals(s, r.model, 99, np.random.default_rng(4), fit_result=r)
    assert a == b


def test_the_parts_are_importable_from_the_series_and_the_estimator():
    import symfall.learning.estimator as est
    import symfall.series as series
    from symfall.series.parts import otsu_threshold, two_parts

    assert series.otsu_threshold is est.otsu_threshold is otsu_threshold
    assert series.two_parts is est.two_parts is two_parts
