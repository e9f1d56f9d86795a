"""The two-state HMM of part labels: κ of draws V of the chain (docs/paper.md §7)."""

import numpy as np
import pytest

from symfall.errors import SymfallError
from symfall.mixtures.chain import sample_chain
from symfall.mixtures.matching import rule_of_thumb
from symfall.series.parts import two_parts
from symfall.series.label_hmm import ESTIMATOR, hmm_kappa, hmm_log_likelihood, kappa_lower_bound

MIX = rule_of_thumb("wigner", ((1.0, 4.0), (7.0, 9.0)), None, 0.7)


@pytest.mark.parametrize("kappa, seed", [(0.95, 1), (0.6, 2), (0.0, 3), (-0.3, 4)])
def test_known_kappa_is_recovered_within_its_standard_error(kappa, seed):
    v = sample_chain(MIX, kappa, 15_000, np.random.default_rng(seed))
    parts = two_parts(v)
    est = hmm_kappa(v, parts)
    assert est.weight == parts["weight"]
    assert abs(est.kappa - kappa) < 3 * est.se  # a 3-standard-error band
    assert 0 < est.se < 0.05
    d = est.to_dict()
    assert d["estimator"] == ESTIMATOR and d["p"] == pytest.approx((1 - est.weight) * (1 - est.kappa))
    assert d["q"] == pytest.approx(est.weight * (1 - est.kappa))


def test_the_estimate_maximises_the_likelihood():
    v = sample_chain(MIX, 0.8, 5000, np.random.default_rng(9))
    parts = two_parts(v)
    est = hmm_kappa(v, parts)
    grid = np.linspace(kappa_lower_bound(parts["weight"]) + 1e-3, 0.999, 200)
    assert est.log_likelihood >= hmm_log_likelihood(v, parts, grid).max() - 1e-6


def test_the_standard_error_shrinks_like_one_over_root_n():
    parts = None
    ses = []
    for n in (4000, 16_000):
        v = sample_chain(MIX, 0.9, n, np.random.default_rng(5))
        parts = two_parts(v)
        ses.append(hmm_kappa(v, parts).se)
    assert 1.4 < ses[0] / ses[1] < 2.8  # 2 expected


def test_bad_input_is_refused():
    v = sample_chain(MIX, 0.5, 100, np.random.default_rng(0))
    with pytest.raises(SymfallError):
        hmm_kappa(v[:1], two_parts(v))
    with pytest.raises(SymfallError):
        hmm_kappa(v, {"weight": 1.0, "m1": 0, "var1": 1, "m2": 1, "var2": 1})
    with pytest.raises(SymfallError):
        hmm_kappa(v, {"weight": 0.5})


def test_a_velocity_read_as_draws_counts_the_recursions_memory():
    """A velocity of the recursion driven by iid draws (κ = 0) at the benchmark's fitted
    recursion: read as draws it shows a persistence κ̂ far above 0 (the recursion's own memory);
    the joint model of recursion and chain (symfall.learning.regimes) reads κ̂ within 3 of its
    standard errors of 0 on the same series."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parents[1] / "learning"))
    import test_regimes as T

    v = T.velocity(0.0, 11)
    on_v = hmm_kappa(v, two_parts(v))
    joint = T.estimate_chain(T.series(v), None, T.WEIGHT)
    assert on_v.kappa > 0.5
    assert abs(joint.fit.kappa) < 3 * joint.se["kappa"]
