"""The chain's persistence κ from a velocity series: the two-state HMM (beyond the paper)."""

import numpy as np
import pytest

from symfall.errors import SymfallError
from symfall.mixtures.chain import sample_chain
from symfall.mixtures.matching import rule_of_thumb
from symfall.series.parts import two_parts
from symfall.series.regimes import ESTIMATOR, estimate_chain, hmm_log_likelihood, kappa_lower_bound

MIX = rule_of_thumb("wigner", ((1.0, 4.0), (7.0, 9.0)), None, 0.7)


@pytest.mark.parametrize("kappa, seed", [(0.95, 1), (0.6, 2), (0.0, 3), (-0.3, 4)])
def test_known_kappa_is_recovered_within_its_standard_error(kappa, seed):
    v = sample_chain(MIX, kappa, 15_000, np.random.default_rng(seed))
    parts = two_parts(v)
    est = estimate_chain(v, parts)
    assert est.weight == parts["weight"]
    assert abs(est.kappa - kappa) < 3 * est.se  # a 3-standard-error band
    assert 0 < est.se < 0.05
    d = est.to_dict()
    assert d["estimator"] == ESTIMATOR and d["p"] == pytest.approx((1 - est.weight) * (1 - est.kappa))
    assert d["q"] == pytest.approx(est.weight * (1 - est.kappa))


def test_the_estimate_maximises_the_likelihood():
    v = sample_chain(MIX, 0.8, 5000, np.random.default_rng(9))
    parts = two_parts(v)
    est = estimate_chain(v, parts)
    grid = np.linspace(kappa_lower_bound(parts["weight"]) + 1e-3, 0.999, 200)
    assert est.log_likelihood >= hmm_log_likelihood(v, parts, grid).max() - 1e-6


def test_the_standard_error_shrinks_like_one_over_root_n():
    parts = None
    ses = []
    for n in (4000, 16_000):
        v = sample_chain(MIX, 0.9, n, np.random.default_rng(5))
        parts = two_parts(v)
        ses.append(estimate_chain(v, parts).se)
    assert 1.4 < ses[0] / ses[1] < 2.8  # 2 expected


def test_bad_input_is_refused():
    v = sample_chain(MIX, 0.5, 100, np.random.default_rng(0))
    with pytest.raises(SymfallError):
        estimate_chain(v[:1], two_parts(v))
    with pytest.raises(SymfallError):
        estimate_chain(v, {"weight": 1.0, "m1": 0, "var1": 1, "m2": 1, "var2": 1})
    with pytest.raises(SymfallError):
        estimate_chain(v, {"weight": 0.5})


def test_kappa_is_recovered_through_the_recursions_smoothing():
    """A velocity of the chain-driven recursion (newmain) at the shipped benchmark's fitted ω², λ,
    k² and its markov ε, 40 000 steps like the benchmark: the regimes seen through the smoothing."""
    from scipy.signal import lfilter

    from symfall.mixtures.matching import superposition_for_parts
    from symfall.symbolic.expressions import ar2_coefficients_function

    parts = {"weight": 0.9662, "m1": 2.0296, "var1": 0.7206, "m2": 6.9745, "var2": 0.8173}
    mix = superposition_for_parts("uniform", parts)
    kappa, eps, omega2, lam, k2 = 0.98, 0.6661, 0.03839, 0.1045, 14.19
    phi1, phi2, psi, _ = (float(x) for x in ar2_coefficients_function("paper")(
        eps, omega2, lam, 0.0, np.sqrt(k2)))
    eta = sample_chain(mix, kappa, 50_000, np.random.default_rng(11)) - float(mix.mean)
    v = lfilter([psi], [1.0, -phi1, -phi2], eta)[10_000:] + float(mix.mean)
    est = estimate_chain(v, two_parts(v))
    assert abs(est.kappa - kappa) < 3 * est.se
