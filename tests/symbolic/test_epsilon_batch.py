"""The selected ε of many (ω², λ, k²) at once equals the exact solver's, replicate by replicate."""

from __future__ import annotations

import numpy as np
import pytest

from symfall.symbolic.epsilon import solve_epsilon
from symfall.symbolic.epsilon_batch import selected_epsilons


def _exact(w, lam, k2, discretisation):
    out = []
    for x, y, z in zip(w, lam, k2):
        try:
            s = solve_epsilon(float(x), float(y), float(z), discretisation).selected
        except Exception:  # noqa: BLE001 - invalid input: NaN, as the batch gives
            s = None
        out.append(np.nan if s is None else s)
    return np.array(out)


@pytest.mark.parametrize("discretisation", ["paper", "consistent"])
def test_the_batch_selects_what_the_exact_solver_selects(discretisation):
    rng = np.random.default_rng(7)
    n = 300
    w = 10 ** rng.uniform(-3, 0.3, n)
    lam = np.where(rng.random(n) < 0.05, 0.0, 10 ** rng.uniform(-4, 0.5, n))
    k2 = 10 ** rng.uniform(-1, 2.5, n)
    w[:3], k2[3:6], lam[6] = np.nan, -1.0, np.inf  # inputs with no ε
    got, want = selected_epsilons(w, lam, k2, discretisation), _exact(w, lam, k2, discretisation)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert 0 < np.isnan(want).sum() < n
    ok = ~np.isnan(want)
    assert np.max(np.abs(got[ok] - want[ok]) / np.abs(want[ok])) < 1e-13


def test_near_ties_and_boundaries_go_to_the_exact_solver(monkeypatch):
    import symfall.symbolic.epsilon_batch as batch

    asked = []
    real = batch.solve_epsilon
    monkeypatch.setattr(batch, "solve_epsilon", lambda *a: (asked.append(a), real(*a))[1])
    monkeypatch.setattr(batch, "_CLOSE", 2.0)  # every pair of roots "close": all go exact
    w, lam, k2 = np.array([0.13]), np.array([0.11]), np.array([1.25])
    assert selected_epsilons(w, lam, k2)[0] == real(0.13, 0.11, 1.25).selected
    assert len(asked) == 1
