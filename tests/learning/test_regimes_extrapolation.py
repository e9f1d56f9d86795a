"""The regimes' EM never raises where SQUAREM's extrapolation lands: a working θ whose logits
overflow ``exp`` (the shipped example's ``ball2.5mm-80mM.csv`` reached θ₇ < −709, an
``OverflowError`` out of ``symfall fit``), a rate of 0 or 1, a variance of 0 or ∞, is a step
that fails (None), and the EM goes on with its plain step."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symfall.learning.regimes import _lags, _step
from symfall.series.campaign_data import FIRST_SEED, campaign_conditions, condition_parameters
from symfall.series.synthetic import benchmark_csv_text, generate_benchmark

#: A short switching AR(2) series: two trajectories of 400 samples.
_RNG = np.random.default_rng(5)
_SEGMENTS = [np.cumsum(_RNG.normal(size=400)) * 0.01 + _RNG.normal(size=400) for _ in range(2)]
_DATA = _lags(_SEGMENTS)
_NOISE = (0.0, 0.0, 0.0)

_ANY = st.floats(allow_nan=True, allow_infinity=True, width=64)
_LOGIT = st.one_of(st.floats(-1e6, 1e6), st.sampled_from([-710.0, -745.0, 709.8, 1e308,
                                                          -1e308, 0.0]))


@settings(max_examples=300, deadline=None)
@given(phi=st.lists(st.floats(-3, 3), min_size=2, max_size=2),
       mu=st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=2),
       log_s2=st.lists(st.one_of(st.floats(-800, 800), _ANY), min_size=2, max_size=2),
       logits=st.lists(_LOGIT, min_size=2, max_size=2))
def test_an_em_step_from_any_working_theta_returns_a_step_or_none(phi, mu, log_s2, logits):
    theta = np.array([*phi, *mu, *log_s2, *logits])
    with np.errstate(all="ignore"):
        out = _step(_DATA, _NOISE, theta)
    assert out is None or (len(out) == 2 and out[0].shape == theta.shape)


@pytest.mark.parametrize("logit", [-745.0, -1e4, 1e4])
def test_the_logit_that_overflowed_is_a_failed_step_not_an_exception(logit):
    """θ₇ = −745: ``1 / (1 + exp(745))`` is the OverflowError the example's fit raised."""
    with pytest.raises(OverflowError):
        math.exp(-logit if logit < 0 else logit)
    theta = np.array([0.5, 0.2, 0.0, 1.0, 0.0, 0.0, 2.0, logit])
    with np.errstate(all="ignore"):
        out = _step(_DATA, _NOISE, theta)
    assert out is None or out[0].shape == (8,)


_CONDITIONS = [None, *campaign_conditions()]  # None: the shipped benchmark itself


@pytest.mark.slow
@pytest.mark.parametrize("condition", _CONDITIONS,
                         ids=["benchmark" if c is None else f"{c[0]:g}mm-{c[1]}mM"
                              for c in _CONDITIONS])
def test_every_series_of_the_shipped_example_campaign_fits_without_a_traceback(tmp_path,
                                                                                condition):
    """``symfall data campaign``'s twelve series of 40 000 samples (the benchmark and eleven
    generated with the example's seeds), each ``symfall fit FILE`` (in this process: an
    exception out of the command is a traceback): exit 0 (fitted) or 3 (not admissible, the
    model written), never an exception; one test a series, so that they run side by side."""
    from symfall.cli import main
    from symfall.series.synthetic import benchmark_path

    f = tmp_path / "series.csv"
    if condition is None:
        f.write_bytes(benchmark_path().read_bytes())
    else:
        i = campaign_conditions().index(condition)
        f.write_text(benchmark_csv_text(generate_benchmark(
            40_000, seed=FIRST_SEED + i, params=condition_parameters(*condition))))
    assert main(["fit", str(f), "-o", str(tmp_path / "m.json"), "-q"]) in (0, 3), condition
