"""W1 to a mixture on a grid fixed on its support: the samples beyond it counted exactly, so a
sweep task's statistics take one pass over the simulation."""

from __future__ import annotations

import numpy as np
import pytest

import symfall.patterns.fused as fused
from symfall.mixtures.families import Uniform
from symfall.mixtures.superposition import Superposition
from symfall.patterns.fused import simulate
from symfall.patterns.statistics import pattern_statistics
from symfall.patterns.wasserstein import fixed_edges, grid_tails, w1_from_counts

TARGET = Superposition(0.9, Uniform(1.0, 4.0), Uniform(6.0, 9.0))


def _exact_w1(x: np.ndarray, target) -> float:
    """∫|F_x − F| dv: F_x exact, F's integral on a grid 2⁻¹⁸ of the support fine (its error
    is below 1e-5 of the support here), beyond the support the samples' distances."""
    lo, hi = 1.0, 9.0
    grid = np.linspace(lo, hi, (1 << 18) + 1)
    xs = np.sort(x)
    fx = np.searchsorted(xs, grid, side="right") / x.size
    h = np.abs(fx - target.cdf(grid))
    inside = float(np.sum(0.5 * (h[1:] + h[:-1])) * (grid[1] - grid[0]))
    return inside + (np.sum(lo - x[x < lo]) + np.sum(x[x > hi] - hi)) / x.size


@pytest.mark.parametrize("engine", ["c", "python"])
def test_w1_beyond_the_support_is_counted_exactly(engine):
    rng = np.random.default_rng(4)
    x = TARGET.sample(200_000, rng) + rng.normal(0.0, 0.7, 200_000)  # well beyond [1, 9]
    assert (x < 1).mean() > 0.01 and (x > 9).mean() > 0.001
    stats = pattern_statistics(x, threshold=5.0, target=TARGET, engine=engine)
    assert stats.w1_bin_width == pytest.approx(8.0 / 4096)
    assert abs(stats.w1 - _exact_w1(x, TARGET)) <= 2 * stats.w1_bin_width
    other = pattern_statistics(x, threshold=5.0, target=TARGET,
                               engine="python" if engine == "c" else "c")
    assert stats.w1 == pytest.approx(other.w1, rel=1e-12)


def test_the_tails_are_the_samples_beyond_the_grid_and_their_distances():
    edges = fixed_edges(TARGET, 8)
    assert (edges[0], edges[-1]) == (1.0, 9.0)
    x = np.array([0.0, 0.5, 1.0, 5.0, 9.0, 9.25, 12.0])
    assert grid_tails([x[:3], x[3:]], edges) == (2, 1.5, 2, 3.25)
    counts = np.histogram(x, bins=edges)[0]
    w1, width = w1_from_counts(counts, edges, TARGET, None, x.size, grid_tails([x], edges))
    assert w1 == pytest.approx(_exact_w1(x, TARGET), abs=2 * width)
    assert fixed_edges(np.array([1.0, 2.0]), 8) is None  # a sample target has no fixed grid


def test_a_sweep_tasks_statistics_simulate_once_and_keep_nothing(monkeypatch, sim_model):
    fed, kept = [], []
    feed = fused._Run.feed

    def counting(self, acc):
        fed.append(1)
        kept.append(self.kept is not None)
        return feed(self, acc)

    monkeypatch.setattr(fused._Run, "feed", counting)
    stats = simulate(sim_model, steps=50_000, seed=3, trajectories=2, stats=True)
    assert len(fed) == 2 and not any(kept) and stats.w1 is not None
    x = simulate(sim_model, steps=50_000, seed=3, trajectories=2)
    again = pattern_statistics(x, threshold=sim_model["parts"]["threshold"],
                               target=TARGET.__class__(**_mixture(sim_model)))
    assert stats.w1 == pytest.approx(again.w1, rel=1e-12)


def _mixture(model: dict) -> dict:
    from symfall.mixtures.superposition import superposition_from_dict

    s = superposition_from_dict(model["mixture"])
    return {"weight": s.weight, "first": s.first, "second": s.second}
