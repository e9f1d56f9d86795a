"""The symbolic derivation engine and `symfall check`."""

import json

import casadi as ca
import numpy as np
import pytest

from symfall.symbolic.algebra import Frac, NotRationalError, degree_bound, expectation, taylor_coefficients
from symfall.cli import main
from symfall.symbolic.identities import check, check_identities, identities

REQUIRED = {"completed square of ζ", "soft-Lasso decomposition", "unbiasedness",
            "lag-1 covariance", "variance identity", "ε equation", "stationarity region"}


@pytest.fixture(scope="module")
def results():
    return check_identities()


@pytest.fixture(scope="module")
def negatives():
    return check_identities(negative=True)


def test_every_identity_holds_for_both_discretisations(results):
    failing = [(r.name, r.discretisation, r.method) for r in results if not r.holds]
    assert not failing
    names = {(r.name, r.discretisation) for r in results}
    for disc in ("paper", "consistent"):
        for name in REQUIRED - {"completed square of ζ", "soft-Lasso decomposition"}:
            assert (name, disc) in names
    assert REQUIRED <= {r.name for r in results}


def test_every_negative_control_is_reported_as_not_holding(negatives):
    holding = [(r.name, r.discretisation) for r in negatives if r.holds]
    assert not holding
    # the exact check alone must catch each wrong variant, not only the witness
    assert all(not r.exact for r in negatives)


def test_exact_check_detects_a_tiny_coefficient_error():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    from symfall.symbolic.claims import Identity
    good = Identity("t", "t", None, (x + y) ** 3, x**3 + 3 * x**2 * y + 3 * x * y**2 + y**3, x)
    bad = Identity("t", "t", None, (x + y) ** 3, x**3 + 3 * x**2 * y + 3.0001 * x * y**2 + y**3, x)
    assert check(good).holds and not check(bad).holds and not check(bad).exact


def test_rational_identity_needs_clearing_denominators():
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    from symfall.symbolic.claims import Identity
    # 1/a + 1/b = (a + b)/(ab): the denominators vanish at the origin, the cleared form does not
    ident = Identity("t", "t", None, Frac(1, a) + Frac(1, b), Frac(a + b, a * b), Frac(a, b))
    assert check(ident).holds
    assert not check(ident.negative()).holds


def test_degree_bound_and_taylor_coefficients():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    assert degree_bound(x**3 * y + y, [x, y]) == (4, 0)
    assert degree_bound(x / (1 + y), [x, y]) == (1, 1)
    coeffs = taylor_coefficients(3 * x**2 * y - 2 * y + 5, [x, y], 3)[0].coefficients
    assert coeffs[()] == 5 and coeffs[(1,)] == -2 and coeffs[(0, 0, 1)] == pytest.approx(3)
    assert coeffs[(0, 1)] == 0
    with pytest.raises(NotRationalError):
        degree_bound(ca.sin(x), [x])


def test_expectation_operator_is_linear_on_monomials():
    x, m1, m2 = ca.SX.sym("x"), ca.SX.sym("m1"), ca.SX.sym("m2")
    e = expectation(3 * x**2 - 2 * x + 7, [x], {(1,): m1, (2,): m2})
    f = ca.Function("f", [m1, m2], [e])
    assert float(f(0.5, 2.0)) == pytest.approx(3 * 2.0 - 2 * 0.5 + 7)


def test_epsilon_polynomial_is_eight_times_the_printed_cubic():
    from symfall.symbolic.derivations import epsilon_polynomial_function
    rng = np.random.default_rng(0)
    for _ in range(20):
        w, lam, k2 = rng.uniform(0.01, 1.9), rng.uniform(0, 1), rng.uniform(0.1, 3)
        derived = np.asarray(epsilon_polynomial_function("paper")(w, lam, k2)).ravel()
        printed = np.array([-w * w * k2, w * (2 - w), 2 * lam * (1 - w), -lam * lam])
        np.testing.assert_allclose(derived, 8 * printed, rtol=1e-12, atol=1e-14)


def test_epsilon_polynomial_does_not_depend_on_vbar():
    from symfall.symbolic.derivations import derive
    d = derive("paper")
    dp = ca.jacobian(d.variance_equation, d.s.vbar)
    f = ca.Function("f", [d.s.eps, d.s.omega2, d.s.lam, d.s.k, d.s.vbar, d.gamma0, d.var_eta], [dp])
    rng = np.random.default_rng(2)
    for _ in range(10):
        assert abs(float(f(*rng.uniform(0.1, 2, size=7)))) < 1e-10


def test_check_cli_text_and_json(capsys):
    assert main(["check", "--discretisation", "paper"]) == 0
    out = capsys.readouterr().out
    assert "epsilonequation" in out and "DOES NOT HOLD" not in out
    assert main(["check", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {"name", "label", "holds", "method"} <= set(rows[0])
    assert all(isinstance(r["holds"], bool) and r["holds"] for r in rows)
    labels = {r["label"].split()[0] for r in rows}
    assert {"new-model1", "newmain1", "relation0and1", "epsilonequation", "newmainresult"} <= labels


def test_check_cli_negative_controls_all_fail(capsys):
    assert main(["check", "--negative", "--discretisation", "consistent", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows and not any(r["holds"] for r in rows)


def test_catalogue_has_a_negative_for_every_identity():
    for ident in identities():
        assert ident.wrong is not None
