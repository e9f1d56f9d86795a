"""The explicit-duration (semi-Markov) chain over the parts (symfall.mixtures.semi_markov) and the
dwell laws estimated from part labels (symfall.learning.dwell_laws), on chains whose dwell laws
are known: a non-geometric law is estimated back within its sampling error, a geometric law makes
the chain the two-state Markov chain in distribution, and the stationary autocovariance the ε
equation uses is the simulated one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _sim_models import BURSTS, GAPS

from symfall.errors import SymfallError
from symfall.learning.dwell_laws import estimate_law, geometric_test, sojourns
from symfall.mixtures.chain import chain_parameters, chain_states as markov_states
from symfall.mixtures.semi_markov import (DwellLaw, chain_states, chain_tables, dwell_law,
                                          indicator_autocovariance, stationary_share)


def geometric(p: float, entries: int = 20) -> dict:
    """The geometric law of P(D = d) = p (1 − p)^{d−1} as a dwell law with ``entries`` pmf
    entries and the tail ratio 1 − p."""
    return {"pmf": [p * (1 - p) ** (d - 1) for d in range(1, entries + 1)], "tail_ratio": 1 - p}


def labels(z: np.ndarray, tables) -> np.ndarray:
    """A two-level series of the chain's parts (0 low, 1 high) for the dwell-law estimator."""
    return (z >= tables.ages).astype(float)


def test_a_non_geometric_law_is_estimated_back_within_its_sampling_error():
    """Bursts of 10–30 steps (a triangular pmf) with a 5 % geometric tail: the estimated pmf of
    each duration is within 4 binomial standard errors of the true one, the tail's mass within 4
    of its own, the estimated law's mean within 4 of the true mean; the geometric law is
    rejected."""
    tables = chain_tables(GAPS, BURSTS)
    u = np.random.default_rng(7).random(3_000_000)
    gaps, bursts = sojourns([labels(chain_states(u, tables), tables)], 0.5)
    law = estimate_law(bursts)
    n, truth = law["n"], DwellLaw(tuple(BURSTS["pmf"]), BURSTS["tail_ratio"])
    assert n > 5000
    d = np.arange(1, law["tail_start"])
    p = truth.pmf_at(d)
    se = np.sqrt(np.maximum(p * (1 - p), 1 / n ** 2) / n)
    assert np.all(np.abs(np.asarray(law["pmf"]) - p) <= 4 * se + 1e-12)
    tail = 1 - p.sum()  # the true P(D >= L) at the estimate's L
    est_tail = 1 - sum(law["pmf"])
    assert abs(est_tail - tail) <= 4 * math.sqrt(tail * (1 - tail) / n)
    estimated = DwellLaw(tuple(law["pmf"]), law["tail_ratio"])
    assert abs(estimated.mean() - truth.mean()) <= 4 * bursts.std() / math.sqrt(n)
    assert geometric_test(bursts)["p_value"] < 1e-6


def test_the_geometric_law_is_the_two_state_chain_in_distribution():
    """Geometric laws of p and q: every continuation threshold is 1 − p (1 − q) to rounding, the
    stationary share is w = q/(p + q), the indicator's autocovariance is w(1 − w)κ^h exactly to
    1e-12, and the simulated burst durations of both chains have the same law (KS two-sample
    test at the 0.1 % level, and mean durations within 4 standard errors of 1/q)."""
    from scipy.stats import ks_2samp

    w, kappa = 0.9, 0.8
    c = chain_parameters(w, kappa)
    tables = chain_tables(geometric(c["p"]), geometric(c["q"]))
    assert np.allclose(tables.cont[:tables.ages], 1 - c["p"], rtol=0, atol=1e-14)
    assert np.allclose(tables.cont[tables.ages:], 1 - c["q"], rtol=0, atol=1e-14)
    assert tables.low_share == pytest.approx(w, rel=1e-12)
    acov = indicator_autocovariance(tables, 30)
    assert np.allclose(acov, w * (1 - w) * kappa ** np.arange(31), rtol=0, atol=1e-12)
    rng = np.random.default_rng(3)
    semi = labels(chain_states(rng.random(400_000), tables), tables)
    markov = (~markov_states(rng.random(400_000), w, kappa)).astype(float)
    b_semi, b_markov = sojourns([semi], 0.5)[1], sojourns([markov], 0.5)[1]
    assert ks_2samp(b_semi, b_markov).pvalue > 1e-3
    for b in (b_semi, b_markov):
        sd = math.sqrt(1 - c["q"]) / c["q"]
        assert abs(b.mean() - 1 / c["q"]) < 4 * sd / math.sqrt(b.size)
    assert geometric_test(b_semi)["p_value"] > 1e-3


def test_the_indicator_autocovariance_is_the_simulated_one():
    """The non-geometric chain's Cov(1{high}_n, 1{high}_{n+h}) at h = 0, 10, 25, 100, 300 is the
    simulated series' within 5 batch-means standard errors (200 batches of 20 000 draws, far
    longer than the correlation time)."""
    tables = chain_tables(GAPS, BURSTS)
    x = labels(chain_states(np.random.default_rng(5).random(4_000_000), tables), tables)
    acov = indicator_autocovariance(tables, 300)
    assert tables.low_share == pytest.approx(stationary_share(GAPS, BURSTS), rel=1e-12)
    xc = x - (1 - tables.low_share)
    for h in (0, 10, 25, 100, 300):
        batch = (xc.size - 300) // 200
        prods = (xc[h:] * xc[:xc.size - h])[:200 * batch].reshape(200, -1).mean(axis=1)
        se = prods.std(ddof=1) / math.sqrt(prods.size)
        assert abs(prods.mean() - acov[h]) < 5 * se + 1e-9, h


def test_the_draw_continues_a_trajectory_across_calls_and_starts_stationary():
    """The states of one call equal those of two calls, the second given the first's last
    state; the first draws of many trajectories are high with the stationary share 1 − w."""
    tables = chain_tables(GAPS, BURSTS)
    u = np.random.default_rng(9).random(50_000)
    whole = chain_states(u, tables)
    first = chain_states(u[:17_123], tables)
    np.testing.assert_array_equal(whole, np.r_[first, chain_states(u[17_123:], tables,
                                                                   int(first[-1]))])
    starts = np.array([chain_states(np.array([x]), tables)[0]
                       for x in np.random.default_rng(1).random(20_000)])
    share = 1 - tables.low_share
    assert abs((starts >= tables.ages).mean() - share) < 4 * math.sqrt(share * (1 - share)
                                                                       / starts.size)


def test_sojourns_of_chunks_are_those_of_the_whole_trajectory():
    v = np.random.default_rng(2).normal(size=10_000).cumsum()
    thr = float(np.median(v))
    whole = sojourns([v], thr)
    chunks = sojourns([iter([v[:1], v[1:4000], v[4000:4001], v[4001:]])], thr)
    for a, b in zip(whole, chunks):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("law, words", [
    ({"pmf": [0.5, 0.7], "tail_ratio": 0.5}, "sums to"),
    ({"pmf": [0.5, -0.1], "tail_ratio": 0.5}, "probabilities"),
    ({"pmf": [0.5], "tail_ratio": 1.0}, "tail_ratio"),
    ({"pmf": [1.0, 0.0], "tail_ratio": 0.5}, "last entry"),
    ({"pmf": []}, "probabilities"),
])
def test_a_bad_law_is_one_line(law, words):
    with pytest.raises(SymfallError, match=words):
        dwell_law(law)
