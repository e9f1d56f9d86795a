"""The ADE library and the reformulation as CasADi expressions."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from symfall import symbolic as sym


def test_term_names_are_the_papers_order():
    assert sym.TERM_NAMES == ("v", "dv", "ddv", "v*dv", "v*ddv", "dv*ddv", "v^2", "dv^2", "ddv^2")


def test_library_function_is_mapped_over_samples_and_matches_products():
    rng = np.random.default_rng(1)
    v, dv, ddv = rng.normal(size=(3, 1000))
    theta = sym.evaluate_library(v, dv, ddv)
    expected = np.column_stack([v, dv, ddv, v * dv, v * ddv, dv * ddv, v**2, dv**2, ddv**2])
    assert theta.shape == (1000, 9)
    np.testing.assert_allclose(theta, expected, rtol=1e-15, atol=0)


def test_library_rejects_mismatched_lengths():
    with pytest.raises(ValueError):
        sym.evaluate_library([1.0, 2.0], [1.0], [1.0, 2.0])


def test_paper_betas_map_the_four_terms_with_the_printed_signs():
    coeffs = {"ddv^2": 1.0, "v*ddv": 0.4, "ddv": -0.3, "v": -0.02, "dv": 5.0}
    betas = sym.paper_betas(coeffs)
    assert betas == {"beta9": 1.0, "beta6": 0.4, "beta3": 0.3, "beta1": 0.02}


@settings(max_examples=50, deadline=None)
@given(st.floats(0.1, 5), st.floats(0.1, 5), st.floats(0.1, 5), st.floats(0.1, 5),
       st.floats(-3, 3), st.floats(-3, 3))
def test_reformulation_function_reproduces_the_model_equation(b9, b6, b3, b1, v, ddv):
    omega2, c, d = (float(x) for x in sym.reformulation_function()(b9, b6, b3, b1))
    assert omega2 == pytest.approx(b6 / (2 * b9))
    model = sym.model_equation(v, ddv, b9, b6, b3, b1)
    zeta = sym.zeta(ddv / omega2, v, c, d)
    assert b9 * omega2**2 * zeta == pytest.approx(model, rel=1e-9, abs=1e-9)


def test_step_and_ar2_coefficients_agree():
    step = sym.step_function("paper")
    phi1, phi2, psi, mu = (float(x) for x in sym.ar2_coefficients_function("paper")(0.2, 0.3, 0.1, 2.0, 1.3))
    for vp, vn, eta in [(1.0, 2.0, 0.5), (-1.0, 3.0, -2.0)]:
        direct = float(step(vp, vn, eta, 0.2, 0.3, 0.1, 2.0, 1.3))
        assert direct == pytest.approx(mu + phi1 * vn + phi2 * vp + psi * eta, rel=1e-14)


def test_unknown_discretisation_is_refused():
    s = sym.recursion_symbols()
    with pytest.raises(ValueError, match="discretisation"):
        sym.soft_lasso_term(s, "leapfrog")
