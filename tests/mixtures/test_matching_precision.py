"""Moment matching at |m| ≫ σ: the final check is relative to what double precision can attain.

Rounding the parameters θ = m + σξ to doubles moves them by up to half an ulp of |m|, i.e. the
variance by ~ σ · ulp(m); below σ/|m| ≈ 1e-14 that is more than 1 % of σ² and the request cannot be
represented (exit 3), above it the result is accepted and, where worse than 1e-9, comes with a
warning naming the precision reached.
"""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from symfall.cli import main
from symfall.errors import InadmissibleError
from symfall.mixtures import matching
from symfall.mixtures.matching import match_moments

EPS = np.finfo(float).eps


def test_mean_1e12_var_1e_4_succeeds_with_a_precision_warning(capsys):
    """mean 1e12, var 1e-4: support 284 ulps wide; each ulp moves σ² by 0.7 %, the nearest
    doubles give σ² to 0.16 % and the mean exactly."""
    assert main(["match", "uniform", "--mean", "1e12", "--var", "1e-4"]) == 0
    captured = capsys.readouterr()
    assert "symfall: warning:" in captured.err and "variance only to a relative 0.0016" in captured.err
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = match_moments("uniform", 1e12, 1e-4)
    assert d.mean == 1e12
    assert abs(d.variance - 1e-4) <= 4e-3 * 1e-4
    assert (d.b - d.a) / np.spacing(1e12) == 284


@pytest.mark.parametrize("var", [1e-6, 1e-10])
def test_unrepresentable_requests_exit_3(var, capsys):
    """σ/|m| = 1e-15 (28 ulps of support, 7 % per ulp) and 1e-17 (a = b): exit 3, not 2."""
    assert main(["match", "uniform", "--mean", "1e12", "--var", str(var)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot be represented in double precision" in err[0]


def test_a_miss_beyond_the_attainable_precision_is_exit_3(monkeypatch, capsys):
    """A rootfinder answer off by 1e-6 σ in the mean (well above 64 ulps) is refused with exit 3."""
    solve = matching._solve_parameters

    def off(*args):
        values, xi = solve(*args)
        return values + 1e-6, xi

    monkeypatch.setattr(matching, "_solve_parameters", off)
    with pytest.raises(InadmissibleError, match="cannot reproduce mean 2 and variance 1"):
        match_moments("uniform", 2.0, 1.0)
    assert main(["match", "wigner", "--mean", "2", "--var", "1"]) == 3
    assert "cannot reproduce" in capsys.readouterr().err


def _request(family, m, s):
    midpoint = m + 0.3 * s if family == "triangular" else None  # |m − h| = 0.3σ < σ/√2
    return family, m, s * s, midpoint


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(["uniform", "wigner", "triangular"]),
       st.floats(-1e15, 1e15), st.floats(-17, 3))
def test_accepted_results_carry_the_moments_and_refusals_are_unrepresentable(family, m, log_ratio):
    s = max(abs(m), 1.0) * 10.0 ** log_ratio
    family, m, s2, h = _request(family, m, s)
    s = math.sqrt(s2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            d = match_moments(family, m, s2, h)
        except InadmissibleError as exc:
            assert "cannot be represented in double precision" in str(exc)
            # refused only where an ulp of |m| is not small against σ (σ/|m| below ~1e-13)
            assert np.spacing(abs(m)) > 1e-3 * s
            return
    # accepted: the moments within the attainable precision (≤ 4 % of σ² by the 1 % rule)
    assert abs(d.mean - m) <= 64 * EPS * max(abs(m), s) + 0.05 * s
    assert abs(d.variance - s2) <= 0.05 * s2
    if np.spacing(abs(m)) < 1e-9 * s:  # comfortably representable: the old 1e-9 check, silent
        assert abs(d.mean - m) <= 1e-9 * max(1.0, abs(m)) + 1e-9 * s
        assert abs(d.variance - s2) <= 1e-9 * s2
        assert not caught
