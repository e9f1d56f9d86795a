"""The ε equation of a drive with any stationary autocovariance (symfall.symbolic.
semi_markov_epsilon): it is the paper's cubic for a white drive and the two-state chain's
quartic for a geometric autocorrelation r κ^h, and its truncation bound bounds what the lags
beyond H add."""

from __future__ import annotations

import numpy as np
import pytest

from symfall.symbolic.epsilon import solve_epsilon
from symfall.symbolic.semi_markov_epsilon import (solve_drive_epsilon, truncation_bound,
                                                  variance_ratio)

OMEGA2, LAM, K2 = 0.05, 0.1, 1.29


@pytest.mark.parametrize("disc", ["paper", "consistent"])
def test_a_white_drive_gives_the_papers_roots(disc):
    sol, record = solve_drive_epsilon(OMEGA2, LAM, K2, disc, lambda h: np.zeros(h), 0.0)
    ref = solve_epsilon(OMEGA2, LAM, K2, disc)
    admissible = [x for x, ok in zip(ref.roots, ref.admissible) if ok]
    np.testing.assert_allclose(sol.roots, admissible, rtol=1e-12)
    assert sol.selected == pytest.approx(ref.selected, rel=1e-12)
    assert record["truncation_bound"] == 0.0


@pytest.mark.parametrize("kappa, r", [(0.9, 0.6), (0.99, 0.5), (-0.3, 0.4)])
def test_a_geometric_autocorrelation_gives_the_chains_quartic_roots(kappa, r):
    sol, record = solve_drive_epsilon(OMEGA2, LAM, K2, "paper",
                                      lambda h: r * kappa ** np.arange(1, h + 1), r)
    ref = solve_epsilon(OMEGA2, LAM, K2, "paper", kappa=kappa, r=r)
    admissible = [x for x, ok in zip(ref.roots, ref.admissible) if ok]
    np.testing.assert_allclose(sol.roots, admissible, rtol=1e-11)
    assert sol.selected == pytest.approx(ref.selected, rel=1e-11)
    assert record["truncation_bound"] <= 1e-10


def test_the_truncation_bound_bounds_the_lags_left_out():
    """The bound B_H at H = 50 is at least what lags 51 … 4000 of the slowest admissible drive
    (ρ_η(h) = r, as persistent as a drive can be) add to γ(0)/σ_η², and it shrinks with H."""
    r, eps = 0.5, 0.0641
    short = variance_ratio(eps, OMEGA2, LAM, K2, "paper", np.full(50, r))[0]
    long = variance_ratio(eps, OMEGA2, LAM, K2, "paper", np.full(4000, r))[0]
    bound = truncation_bound(eps, OMEGA2, LAM, K2, "paper", r, 50)
    assert abs(long - short) <= bound
    assert truncation_bound(eps, OMEGA2, LAM, K2, "paper", r, 100) < bound
