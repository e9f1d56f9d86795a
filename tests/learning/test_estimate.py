"""estimate(): the one core of every fit, its options, and the values it passes forward."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.signal import lfilter

from symfall.errors import SymfallError
from symfall.learning.estimator import FitResult, estimate
from symfall.learning.intervals import block_length, constrained_fit
from symfall.learning.library import gram_matrix, library_matrix
from symfall.learning.options import FitOptions
from symfall.series.differences import derivatives
from symfall.series.arrays import series_from_arrays
from _fits import fit_series


def _series(n=3000, seed=1):
    rng = np.random.default_rng(seed)
    x = lfilter([1.0], [1.0, -1.6, 0.8], rng.normal(size=n + 500))[500:]
    return series_from_arrays(np.arange(n) * 0.01, 25.0 + x)


@pytest.mark.parametrize("options", [{"alpha": 0.0, "terms": "paper"}, {}, {"alpha": "path"}])
def test_without_noise_the_fit_solves_the_data_gram_and_returns_its_inputs(options):
    s = _series()
    r = estimate(s, **{**{"tracking_noise": "none", "constraint": "none", "terms": "all",
                          "replicates": 0, "debias": False}, **options})
    assert isinstance(r, FitResult)
    assert r.paper_model.to_dict() == fit_series(s, **options).to_dict()
    assert r.model.extra["estimators"]["paper"]["params"] == r.paper_model.params
    d = derivatives(s)
    names = r.model.fit["terms"]
    np.testing.assert_array_equal(r.derivatives.v, d.v)
    np.testing.assert_array_equal(r.theta, library_matrix(d, names))
    np.testing.assert_allclose(r.gram, gram_matrix(d, names), rtol=1e-12)


def test_the_defaults_are_the_papers_method_with_the_noise_estimated():
    o = FitOptions().checked()
    assert (o.terms, o.alpha, o.constraint, o.tracking_noise.mode, o.smooth) == (
        "paper", 0.0, "soft-lasso", "auto", None)
    m = estimate(_series()).model
    assert m.fit["terms"] == ["v", "ddv", "v*ddv", "ddv^2"] and m.fit["constraint"] == "soft-lasso"
    assert m.extra["tracking_noise"]["method"] == "estimated"
    assert set(m.extra["intervals"]) >= {"omega2", "c", "d", "k2", "lam", "epsilon"}


def test_the_same_seed_gives_the_same_intervals_and_another_seed_others():
    s = _series()
    a, b = (estimate(s, seed=5).paper_model.extra["intervals"] for _ in range(2))
    c = estimate(s, seed=6).paper_model.extra["intervals"]
    assert a == b and a["omega2"] != c["omega2"]  # the paper's: a bootstrap
    assert estimate(s, seed=6).model.extra["intervals"] == estimate(s, seed=5).model.extra[
        "intervals"]  # the likelihood's: no random draw


def test_options_are_given_once_and_checked_at_the_door():
    s = _series()
    with pytest.raises(SymfallError, match="unknown option 'smoothing'"):
        estimate(s, smoothing=3)
    with pytest.raises(SymfallError, match="not both"):
        estimate(s, FitOptions(), terms="all")
    with pytest.raises(SymfallError, match="do not combine"):
        estimate(s, smooth=(7, 2))
    with pytest.raises(SymfallError, match="smooth auto is gone"):
        estimate(s, smooth="auto", tracking_noise="none")
    with pytest.raises(SymfallError, match="replicates"):
        estimate(s, replicates=5)
    assert estimate(s, smooth="7,2", tracking_noise="none", replicates=0).model.data["smooth"] == [7, 2]


def test_the_sensitivity_rows_are_the_fit_at_those_noise_levels():
    r = estimate(_series(), tracking_noise="none", replicates=0)
    sens = r.model.extra["tracking_noise"]["sensitivity"]  # the paper's estimator's
    assert sens["uncorrected"]["omega2"] == pytest.approx(r.paper_model.params["omega2"],
                                                          rel=1e-9)
    other = r.at(0.01)
    assert other["omega2"] != pytest.approx(r.paper_model.params["omega2"], rel=1e-3)


def test_the_batched_constrained_fit_is_each_replicates_kkt_solution():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 40, 4))
    grams = np.einsum("bni,bnj->bij", a, a) / 40
    means = a.mean(axis=1)
    b = constrained_fit(grams, means, 3)
    for i in range(5):
        assert b[i, 3] == 1.0
        assert means[i] @ b[i] == pytest.approx(0.0, abs=1e-10)
        # the gradient of ½bᵀGb on the free coefficients lies along the constraint's normal
        g = grams[i][:3] @ b[i]
        mu = np.linalg.lstsq(means[i][:3, None], -g, rcond=None)[0]
        np.testing.assert_allclose(g + means[i][:3] * mu, 0.0, atol=1e-9)


def test_the_block_spans_the_series_memory():
    s = _series(20_000)
    assert 20 <= block_length(s.v, s.n) <= 2000


def test_the_parts_live_in_the_series_stage():
    import symfall.series as series
    from symfall.series.parts import otsu_threshold, two_parts

    assert series.otsu_threshold is otsu_threshold and series.two_parts is two_parts


def test_a_fit_result_can_be_refitted_at_another_noise_level_without_the_data():
    r = estimate(_series(), replicates=0)
    same = r.at(r.noise.variance)  # the paper's estimator at another noise level
    assert same["omega2"] == pytest.approx(r.paper_model.params["omega2"], rel=1e-9)
    assert dataclasses.is_dataclass(r.options)
