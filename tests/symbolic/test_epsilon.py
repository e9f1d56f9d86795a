"""The ε solver."""

import json
import math

import numpy as np
import pytest
import scipy.signal
from hypothesis import assume, given, settings, strategies as st

from symfall.cli import main
from symfall.symbolic.epsilon import solve_epsilon
from symfall.errors import InadmissibleError, SymfallError


def printed_cubic(eps, w, lam, k2):
    """The paper's (epsilonequation), typed in here as the independent oracle."""
    return (2 - w - eps * lam) * (w + eps * lam) * eps - w * w * k2


def independent_real_roots(w, lam, k2):
    coeffs = [-lam * lam, 2 * lam * (1 - w), w * (2 - w), -w * w * k2]
    while coeffs and coeffs[0] == 0:
        coeffs = coeffs[1:]
    roots = np.roots(coeffs)
    return sorted(float(r.real) for r in roots if abs(r.imag) <= 1e-7 * max(1, abs(r)))


omega2s = st.floats(0.001, 1.99)
lams = st.one_of(st.just(0.0), st.floats(1e-6, 2.0))
k2s = st.floats(0.05, 5.0)


@settings(max_examples=150, deadline=None)
@given(omega2s, lams, k2s)
def test_selected_root_solves_the_equation_and_is_stationary(w, lam, k2):
    sol = solve_epsilon(w, lam, k2)
    for r in sol.roots:
        # relative to the size of the cubic's terms at r (rounding in evaluating it)
        scale = lam * lam * abs(r) ** 3 + 2 * lam * abs(1 - w) * r * r + w * (2 - w) * abs(r) + w * w * k2
        assert abs(printed_cubic(r, w, lam, k2)) <= 1e-9 * scale
    if sol.selected is not None:
        eps = sol.selected
        assert eps > 0 and 0 < w + eps * lam < 2
        assert sol.spectral_radius[sol.selected_index] < 1
        assert sol.spectral_radius[sol.selected_index] == min(
            rho for rho, ok in zip(sol.spectral_radius, sol.admissible) if ok)


@settings(max_examples=150, deadline=None)
@given(omega2s, lams, k2s)
def test_solver_agrees_with_an_independent_cubic_solve(w, lam, k2):
    expected = independent_real_roots(w, lam, k2)
    got = solve_epsilon(w, lam, k2).roots
    assume(all(abs(a - b) > 1e-5 * max(1, abs(a)) for a, b in zip(expected, expected[1:])))
    assert len(got) == len(expected)
    for a, b in zip(got, expected):
        assert a == pytest.approx(b, rel=1e-7, abs=1e-10)


def test_lambda_zero_degenerates_to_one_root():
    w, k2 = 0.3, 1.5
    sol = solve_epsilon(w, 0.0, k2)
    assert sol.roots == pytest.approx((w * k2 / (2 - w),))
    assert sol.selected == pytest.approx(w * k2 / (2 - w))


def test_admissibility_follows_the_printed_region():
    sol = solve_epsilon(0.05, 0.1, 1.2)
    assert sol.admissible == (False, True, True)
    assert sol.selected == sol.roots[1]  # the faster-mixing admissible root
    assert sol.spectral_radius[1] < sol.spectral_radius[2]


def test_no_admissible_root_raises_with_the_failing_condition():
    sol = solve_epsilon(2.5, 0.1, 1.0)
    assert sol.selected is None
    with pytest.raises(InadmissibleError, match="ε > 0"):
        sol.require_admissible()


@pytest.mark.parametrize("args", [(0, 0.1, 1), (-1, 0.1, 1), (0.1, -0.1, 1), (0.1, 0.1, 0),
                                  (float("nan"), 0.1, 1), (0.1, float("inf"), 1)])
def test_invalid_inputs_are_refused(args):
    with pytest.raises(SymfallError):
        solve_epsilon(*args)


def test_cli_json_and_exit_statuses(capsys):
    assert main(["epsilon", "--omega2", "0.05", "--lam", "0.1", "--k2", "1.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"roots", "admissible", "selected", "spectral_radius"} <= set(out)
    assert out["selected"] == pytest.approx(0.0291193716065, rel=1e-9)
    assert main(["epsilon", "--omega2", "2.5", "--lam", "0.1", "--k2", "1"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error: no admissible ε")
    for bad in (["--omega2", "-1", "--lam", "0.1", "--k2", "1"],
                ["--omega2", "nan", "--lam", "0.1", "--k2", "1"],
                ["--omega2", "zero", "--lam", "0.1", "--k2", "1"],
                ["--omega2", "0.1", "--lam", "0.1"]):
        assert main(["epsilon", *bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("symfall: error: ")


def _ar2_acf(phi1, phi2, nlags):
    rho = np.empty(nlags + 1)
    rho[0], rho[1] = 1.0, phi1 / (1 - phi2)
    for k in range(2, nlags + 1):
        rho[k] = phi1 * rho[k - 1] + phi2 * rho[k - 2]
    return rho


@pytest.mark.parametrize("disc", ["paper", "consistent"])
def test_monte_carlo_recursion_reproduces_variance_and_lag1_correlation(disc):
    """A long run of the printed recursion with Gaussian η: γ(0) ≈ var(η), γ(1)/γ(0) ≈ a.

    The recursion is typed in from (newmain1) (ω² → ω²/2 for the consistent variant) and run with
    scipy's IIR filter, independently of the symbolic code.  Tolerances: 4 standard errors from
    Bartlett's formulas with the AR(2)'s exact autocorrelation ρ(k):
    var(γ̂(0)) ≈ (2 γ(0)²/n) Σ_k ρ(k)², var(r̂(1)) ≈ (1/n) Σ_k (ρ(k+1) + ρ(k−1) − 2ρ(1)ρ(k))².
    """
    w, lam, k2, var_eta = 0.3, 0.2, 1.5, 0.8
    sol = solve_epsilon(w, lam, k2, disc)
    eps = sol.require_admissible()
    we = w if disc == "paper" else w / 2
    a = 1 - we - eps * lam
    phi1, phi2 = 2 * a / (1 + eps), -(1 - eps) / (1 + eps)
    psi = 2 * we * math.sqrt(k2) / (1 + eps)
    n, burn = 200_000, 2_000
    rng = np.random.default_rng(12345)
    eta = rng.normal(0.0, math.sqrt(var_eta), n + burn)
    x = scipy.signal.lfilter([psi], [1.0, -phi1, -phi2], eta)[burn:]
    g0 = np.mean(x * x)
    r1 = np.mean(x[1:] * x[:-1]) / g0
    rho = _ar2_acf(phi1, phi2, 2000)
    se_g0 = math.sqrt(2 * var_eta**2 / n * (2 * np.sum(rho**2) - 1))
    kk = np.arange(1, 1999)
    terms = rho[kk + 1] + rho[kk - 1] - 2 * rho[1] * rho[kk]
    se_r1 = math.sqrt((np.sum(terms**2) * 2 + (2 * rho[1] - 2 * rho[1]) ** 2) / n)
    assert abs(g0 - var_eta) < 4 * se_g0
    assert abs(r1 - a) < 4 * se_r1
