"""The regime-switching model's derivation and its ε solver (beyond the paper)."""

import math

import numpy as np
import pytest

from symfall.errors import SymfallError
from symfall.symbolic.epsilon import solve_epsilon
from symfall.symbolic.identities import check, identities
from symfall.symbolic.regime_drive import markov_epsilon_polynomial_function

ROWS = {"markov: unbiasedness", "markov: drive–state covariance", "markov: lag-1 relation",
        "markov: variance", "markov: lag-j relation", "markov: ε equation",
        "markov: κ = 0 is the paper's model"}


def _reference(eps, w, lam, k2, kappa, r):
    """8[ε(1 − a²)D − ω⁴k²(D + 2κr(a(1+ε) − (1−ε)κ))], the hand derivation."""
    a = 1 - w - eps * lam
    big_d = (1 + eps) - 2 * kappa * a + (1 - eps) * kappa**2
    burst = 2 * kappa * r * (a * (1 + eps) - (1 - eps) * kappa)
    return 8 * (eps * (1 - a * a) * big_d - w * w * k2 * (big_d + burst))


def test_the_catalogue_lists_every_markov_row_for_both_discretisations():
    names = {(i.name, i.discretisation) for i in identities()}
    for disc in ("paper", "consistent"):
        assert {(n, disc) for n in ROWS} <= names


def test_the_epsilon_row_holds_exactly_and_its_twin_fails():
    row = next(i for i in identities(("paper",)) if i.name == "markov: ε equation")
    assert check(row).holds
    twin = check(row.negative())
    assert not twin.holds and not twin.exact


@pytest.mark.parametrize("disc", ["paper", "consistent"])
def test_polynomial_coefficients_are_the_hand_derived_quartic(disc):
    rng = np.random.default_rng(1)
    f = markov_epsilon_polynomial_function(disc)
    for _ in range(10):
        omega2, lam, k2 = rng.uniform(0.01, 1.5), rng.uniform(0, 1), rng.uniform(0.1, 3)
        kappa, r = rng.uniform(-0.9, 0.99), rng.uniform(0, 1)
        coeffs = np.asarray(f(omega2, lam, k2, kappa, r)).ravel()
        w = omega2 if disc == "paper" else omega2 / 2
        for eps in (-0.7, 0.1, 0.9, 2.5):
            assert np.polyval(coeffs[::-1], eps) == pytest.approx(
                _reference(eps, w, lam, k2, kappa, r), rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("disc", ["paper", "consistent"])
def test_white_drive_gives_todays_roots_bit_for_bit(disc):
    for args in ((0.01, 0.05, 1.3), (0.4, 0.0, 2.0), (1e-4, 3.0, 16.0)):
        iid = solve_epsilon(*args, disc)
        for kappa, r in ((0.0, 0.7), (0.8, 0.0)):
            sol = solve_epsilon(*args, disc, kappa=kappa, r=r)
            assert sol.roots == iid.roots and sol.selected == iid.selected
            assert sol.admissible == iid.admissible


@pytest.mark.parametrize("disc", ["paper", "consistent"])
def test_markov_roots_solve_the_generalised_equation_and_tend_to_the_paper(disc):
    omega2, lam, k2 = 0.05, 0.1, 1.8
    w = omega2 if disc == "paper" else omega2 / 2
    iid = solve_epsilon(omega2, lam, k2, disc)
    for kappa, r in ((0.5, 0.5), (0.98, 0.52), (-0.4, 0.3)):
        sol = solve_epsilon(omega2, lam, k2, disc, kappa=kappa, r=r)
        eps = sol.require_admissible()
        assert eps > 0 and sol.spectral_radius[sol.selected_index] < 1
        scale = 8 * (abs(eps) + 1) ** 4 * (1 + w * w * k2)
        for root in sol.roots:
            assert abs(_reference(root, w, lam, k2, kappa, r)) < 1e-10 * scale
    near = solve_epsilon(omega2, lam, k2, disc, kappa=1e-8, r=0.5)
    assert near.selected == pytest.approx(iid.selected, rel=1e-6)
    assert min(near.roots) == pytest.approx(-1.0, abs=1e-6) and not near.admissible[0]


def test_bad_chain_parameters_are_refused():
    for kappa, r in ((1.0, 0.5), (-1.0, 0.5), (math.nan, 0.5), (0.5, 1.5), (0.5, -0.1)):
        with pytest.raises(SymfallError):
            solve_epsilon(0.05, 0.1, 1.8, kappa=kappa, r=r)
