"""The regimes' chain estimated jointly with the recursion (docs/paper.md §7): κ from what the
recursion leaves unexplained, its standard error's coverage over seeds, the tracking noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

import symfall
from symfall.errors import SymfallError
from symfall.learning.chain_estimate import estimate_chain
from symfall.learning.regimes import (NOISE_LIMIT, fit_switching_recursion, noise_autocovariance,
                                      switching_log_likelihood)
from symfall.learning.regime_bootstrap import bootstrap_chain
from symfall.mixtures.chain import chain_parameters, persistent_share
from symfall.mixtures.superposition import superposition_from_dict
from symfall.series.arrays import series_from_arrays
from symfall.series.label_hmm import forward_backward
from symfall.symbolic.epsilon import solve_epsilon
from symfall.symbolic.expressions import ar2_coefficients_function, k2_expression

#: The benchmark's fitted recursion (noise-corrected fit, docs/paper.md §8) and Example 2's
#: moment-matched uniform parts (w = 0.9683, a high part of 3 %).
OMEGA2, LAM, C, D = 0.13, 0.107, 5.4, 0.986
PARTS = [{"a": 0.5470, "b": 3.5392}, {"a": 5.4610, "b": 8.5577}]
WEIGHT = 0.9683
STEPS = 20_000


def model(kappa: float) -> dict:
    """The chain-driven recursion (the iid one at κ = 0) as a model dict for the simulator."""
    mixture = {"family": "uniform", "source": "moment-matched", "weight": WEIGHT,
               "components": [dict(c) for c in PARTS]}
    sp = superposition_from_dict(mixture)
    mean, var = float(sp.mean), float(sp.variance)
    k2 = float(k2_expression(var, mean, C, D))
    sol = solve_epsilon(OMEGA2, LAM, k2, "paper", kappa=kappa, r=persistent_share(sp))
    mixture.update(mean=mean, variance=var, k2=k2, epsilon=sol.to_dict())
    if kappa:
        mixture.update(noise="markov", chain={**chain_parameters(WEIGHT, kappa),
                                              "estimator": "given"})
    return {"params": {"omega2": OMEGA2, "lam": LAM}, "mixture": mixture,
            "discretisation": "paper", "admissible": True}


def velocity(kappa: float, seed: int, steps: int = STEPS) -> np.ndarray:
    return symfall.simulate(model(kappa), steps, seed=seed, burn_in=2000, random_init=True)


def series(v: np.ndarray):
    return series_from_arrays(np.arange(v.size) * 0.02, v, sign="keep")


class WhiteNoise:
    """The noise model's two attributes the estimate reads (white noise on the velocities)."""

    observed = "velocity"

    def __init__(self, sigma: float):
        self.variance = sigma**2


def true_phi(kappa: float) -> tuple[float, float]:
    m = model(kappa)["mixture"]
    out = ar2_coefficients_function("paper")(m["epsilon"]["selected"], OMEGA2, LAM, m["mean"],
                                             math.sqrt(m["k2"]))
    return float(out[0]), float(out[1])


def fewest_covered(n: int, level: float = 0.954, alpha: float = 0.005) -> int:
    """The smallest count of n seeds covered that a calibrated 2-s.e. band (coverage ``level``)
    reaches with probability 1 − alpha."""
    return int(binom.ppf(alpha, n, level))


SEEDS = 16


@pytest.mark.slow
@pytest.mark.parametrize("kappa", [0.0, 0.6, 0.9])
def test_kappa_is_within_two_standard_errors_over_seeds(kappa):
    """iid-driven (κ = 0) and chain-driven recursions: κ̂ ± 2 se covers κ on at least the count
    of 16 seeds a calibrated standard error reaches with probability 99.5 % (binomial), and the
    mean of κ̂ is within 3 standard errors of the mean of κ (no bias)."""
    est = [estimate_chain(series(velocity(kappa, seed)), None, WEIGHT) for seed in range(SEEDS)]
    k = np.array([e.fit.kappa for e in est])
    se = np.array([e.se["kappa"] for e in est])
    covered = int(np.sum(np.abs(k - kappa) < 2 * se))
    assert covered >= fewest_covered(SEEDS), (k, se)
    assert abs(k.mean() - kappa) < 3 * k.std(ddof=1) / math.sqrt(SEEDS)
    assert all(e.determined()["determined"] for e in est)
    phi = true_phi(kappa)  # the recursion's own memory is the recursion's
    assert np.mean([e.fit.phi[0] for e in est]) == pytest.approx(phi[0], abs=0.01)
    assert np.mean([e.fit.phi[1] for e in est]) == pytest.approx(phi[1], abs=0.01)


@pytest.mark.slow
def test_the_tracking_noise_model_keeps_the_recursion_and_kappa():
    """White velocity noise of σ = 0.05 (its share of the innovations' variance below the
    limit): with the noise model the recursion's φ and κ come back within their errors over 6
    seeds; without it least squares attenuates φ (errors in variables)."""
    sigma, kappa, seeds = 0.05, 0.9, 6
    phi = true_phi(kappa)
    with_noise, without = [], []
    for seed in range(seeds):
        v = velocity(kappa, seed)
        v = v + sigma * np.random.default_rng(100 + seed).standard_normal(v.size)
        with_noise.append(estimate_chain(series(v), WhiteNoise(sigma), WEIGHT))
        without.append(fit_switching_recursion([v]))
    k = np.array([e.fit.kappa for e in with_noise])
    se = np.array([e.se["kappa"] for e in with_noise])
    assert int(np.sum(np.abs(k - kappa) < 2 * se)) >= fewest_covered(seeds)
    assert all(0 < e.fit.noise_share <= NOISE_LIMIT and e.determined()["determined"]
               for e in with_noise)
    phi1 = np.array([e.fit.phi[0] for e in with_noise])
    assert abs(phi1.mean() - phi[0]) < 3 * phi1.std(ddof=1) / math.sqrt(seeds) + 1e-3
    plain = np.array([f.phi[0] for f in without])
    assert plain.mean() < phi[0] - 5 * phi1.std(ddof=1) / math.sqrt(seeds)  # attenuated


def test_heavy_tracking_noise_leaves_kappa_not_determined():
    v = velocity(0.6, 3, 8000)
    v = v + 0.4 * np.random.default_rng(1).standard_normal(v.size)
    est = estimate_chain(series(v), WhiteNoise(0.4), WEIGHT)
    assert est.fit.noise_share > NOISE_LIMIT
    d = est.to_dict()
    assert d["determined"] is False and d["why"]


def campaign_fit(ball_mm: float, concentration_mM: int, samples: int, **options) -> dict:
    """``parts.chain`` of ``symfall.fit`` (no replicates) on the campaign example's series."""
    import warnings

    from symfall.series.campaign_data import (FIRST_SEED, campaign_conditions,
                                              condition_parameters)
    from symfall.series.synthetic import generate_benchmark

    i = campaign_conditions().index((ball_mm, concentration_mM))
    b = generate_benchmark(samples, seed=FIRST_SEED + i,
                           params=condition_parameters(ball_mm, concentration_mM))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return symfall.fit(b.t, b.v, replicates=0, **options).parts["chain"]


def test_a_chain_that_marks_the_bursts_edges_leaves_kappa_not_determined():
    """The campaign example at 3.5 mm, 40 mM as ``symfall data campaign`` writes it (40 000
    samples), fitted without a tracking-noise model: the joint model's rarer label holds 46
    innovations (more than the 20 a count of the label's innovations asked) of mean stay
    1/q = 1.3 steps, while the data spend 1234 samples above the split in 22 bursts of
    56.1 ± 0.54 steps.  Simulated, the joint model's bursts last 21 steps: z = −33, far beyond
    the limit, so κ̂ (0.24 ± 0.10) is the persistence of the bursts' edges, not of the bursts,
    and the fit says so (the count of the label's innovations called it determined)."""
    from symfall.learning.chain_sojourns import Z_LIMIT

    chain = campaign_fit(3.5, 40, 40_000, tracking_noise="none")
    assert chain["determined"] is False and "bursts last" in chain["why"]
    inn, check = chain["innovations"], chain["sojourns"]
    rare_label = chain["n"] * min(inn["weight"], 1 - inn["weight"])
    data, model = check["data"], check["model"]
    assert 20 <= rare_label < check["high_samples"] / 10  # edges, not the burst samples
    assert 1 / inn["q"] < 2 < 50 < data["burst_mean"] and data["bursts"] >= 10
    assert model["burst_mean"] < data["burst_mean"] - 10 * data["burst_se"]
    assert check["z"]["burst"] < -Z_LIMIT and f"{data['bursts']} bursts" in chain["why"]


@pytest.mark.parametrize("ball_mm, concentration_mM, bursts", [(3.5, 40, 5), (3.5, 60, 5)])
def test_a_series_of_a_few_bursts_leaves_kappa_not_determined(ball_mm, concentration_mM,
                                                              bursts):
    """The campaign example's series shortened to 6000 samples (as the campaign tests use them):
    5 uncensored bursts above the split each, fewer than the 10 a part's persistence needs.  At
    3.5 mm, 40 mM the joint model's label is 4 innovations (q at its edge); at 60 mM it holds 27
    (a count of the label's innovations, at least 20, called κ = 0.70 ± 0.10 determined) while
    the data's 5 bursts are 190 samples: κ is not determined either way, and ``why`` says the
    data's bursts are too few."""
    from symfall.learning.dwell_laws import MIN_SOJOURNS

    chain = campaign_fit(ball_mm, concentration_mM, 6000)
    assert chain["determined"] is False and f"in {bursts} uncensored bursts" in chain["why"]
    assert chain["sojourns"]["data"]["bursts"] == bursts < MIN_SOJOURNS


@pytest.mark.parametrize("kappa", [0.0, 0.9])
def test_a_chain_driven_recursion_of_known_kappa_stays_determined(kappa):
    """The two-state drive of known κ (20 000 steps, the coverage tests' model): the joint
    model's bursts last as the data's (|z| ≤ 0.4 here; over 56 seeds at κ = 0 and 16 at 0.6,
    0.9 the largest |z| is 2.5 against the limit 3.29), so κ stays determined.  At κ = 0 the
    velocity's bursts last 2.5 steps although the drive's 1/q is 1.03: the recursion's
    filtering, which the simulated check carries and a bare 1/q would not."""
    from symfall.learning.chain_sojourns import Z_LIMIT

    est = estimate_chain(series(velocity(kappa, 0)), None, WEIGHT)
    check = est.sojourns
    assert check["data"]["bursts"] >= 70 and abs(check["z"]["burst"]) < Z_LIMIT
    assert est.determined() == {"determined": True, "why": None}
    assert abs(est.fit.kappa - kappa) < 3 * est.se["kappa"]
    lo, hi = est.interval()
    assert lo < kappa < hi and hi - lo == pytest.approx(2 * 1.959964 * est.se["kappa"], rel=1e-6)
    if kappa == 0:
        assert 1 / est.fit.q < 1.1 < 2 < check["data"]["burst_mean"]


def test_the_sojourn_check_names_too_few_sojourns_a_rarer_part_that_disagrees_and_no_model():
    """The verdicts on a check's record: too few sojourns of a part (9 < 10, not 10), the rarer
    part's |z| beyond the limit (3.3 > 3.29, not 3.2), the rarer part is the gaps when the
    low part is the rarer (w < ½), and a fit that is not stationary cannot be checked."""
    from symfall.learning.chain_sojourns import (Z_LIMIT, rarer_part, sojourn_mismatch,
                                                 too_few_sojourns)

    def check(bursts, z_burst, weight=0.97, z_gap=0.0):
        part = {"bursts": bursts, "burst_mean": 50.0, "burst_se": 2.0,
                "gaps": bursts, "gap_mean": 900.0, "gap_se": 80.0}
        return {"weight": weight, "high_samples": 50 * bursts, "samples": 40_000,
                "data": part, "model": {**part, "steps": 800_000}, "limit": Z_LIMIT,
                "z": {"burst": z_burst, "gap": z_gap}}

    assert "in 9 uncensored bursts" in too_few_sojourns(check(9, 0.0))
    assert too_few_sojourns(check(10, 0.0)) is None
    assert sojourn_mismatch(check(20, 3.2)) is None
    assert "z = +3.3, beyond |z| = 3.29" in sojourn_mismatch(check(20, 3.3))
    assert "z = not defined" in sojourn_mismatch(check(20, None))
    assert rarer_part(check(20, 0.0, 0.3)) == "gap"
    from symfall.learning.chain_sojourns import sojourn_check
    from symfall.learning.regimes import SwitchingFit

    explosive = SwitchingFit((1.5, -0.4), (0.0, 1.0), (1.0, 1.0), 0.01, 0.3, 0.0, 1, 1000)
    v = velocity(0.9, 1, 4000)
    unsimulable = sojourn_check(explosive, [v], WEIGHT)
    assert unsimulable["model"] is None and "not stationary" in unsimulable["model_error"]
    assert "cannot be simulated to check its sojourns" in sojourn_mismatch(unsimulable)
    assert sojourn_mismatch(check(20, 5.0, 0.3)) is None  # the bursts are the common part
    assert "gaps last" in sojourn_mismatch(check(20, 0.0, 0.3, z_gap=-4.0))


def test_the_sojourn_check_is_the_same_for_the_same_seed():
    """The check's simulation reads its own stream of the seed: the same seed, the same z."""
    from symfall.learning.chain_sojourns import sojourn_check

    v = velocity(0.9, 2, 8000)
    fit = fit_switching_recursion([v])
    one, two = (sojourn_check(fit, [v], WEIGHT, seed=5) for _ in range(2))
    other = sojourn_check(fit, [v], WEIGHT, seed=6)
    assert one == two and one["z"] != other["z"] and one["data"] == other["data"]
    assert one["model"]["steps"] == 200_000


def test_the_em_survives_squarem_extrapolating_far_out():
    """The campaign example at 2.5 mm, 80 mM (40 000 samples, the default fit): an EM step's
    SQUAREM extrapolation put logit q at −800, where ``math.exp`` overflowed and ``symfall fit``
    ended in a traceback; the logistic is now evaluated without overflow (and held within the
    M-step's bounds), and the fit has its chain."""
    chain = campaign_fit(2.5, 80, 40_000)
    assert chain["estimator"] == "markov-switching-recursion" and 0 < chain["q"] < 1


def test_position_noise_has_the_central_differences_autocovariance():
    class Positions:
        observed, variance = "position", 0.09

    c0, c1, c2 = noise_autocovariance(Positions(), 0.02)
    assert (c0, c1, c2) == pytest.approx((0.09 / (2 * 0.02**2), 0.0, -0.09 / (4 * 0.02**2)))
    assert noise_autocovariance(None, 0.02) == (0.0, 0.0, 0.0)


def test_the_parts_chain_of_the_fit_is_the_joint_models():
    """``parts.chain`` of a fit: κ for the parts' weight (p, q consistent with it, as the
    loader checks), the joint model's own estimate and standard error beside it."""
    from symfall.learning.estimator import estimate
    from symfall.model import Model

    v = velocity(0.9, 5, 12_000)
    fit = estimate(series(v), replicates=0, tracking_noise="none")
    chain = fit.model.parts["chain"]
    w = fit.model.parts["weight"]
    assert chain["estimator"] == "markov-switching-recursion"
    assert chain["p"] == pytest.approx((1 - w) * (1 - chain["kappa"]))
    assert abs(chain["kappa_estimate"] - 0.9) < 3 * chain["se"]
    Model.from_dict(fit.model.to_dict())  # the loader's checks pass


@pytest.mark.parametrize("compiled", [True, False], ids=["c", "numpy"])
def test_forward_backward_matches_a_plain_loop(compiled):
    rng = np.random.default_rng(4)
    log_e = rng.normal(size=(2, 257))
    p, q = 0.07, 0.3
    gamma, trans, ll = forward_backward(log_e, p, q, compiled=compiled)
    e, P, w = np.exp(log_e), np.array([[1 - p, p], [q, 1 - q]]), q / (p + q)
    alpha = np.zeros_like(e)
    alpha[:, 0] = np.array([w, 1 - w]) * e[:, 0]
    scale = [alpha[:, 0].sum()]
    alpha[:, 0] /= scale[0]
    for n in range(1, e.shape[1]):
        alpha[:, n] = (P.T @ alpha[:, n - 1]) * e[:, n]
        scale.append(alpha[:, n].sum())
        alpha[:, n] /= scale[-1]
    beta = np.ones_like(e)
    for n in range(e.shape[1] - 2, -1, -1):
        beta[:, n] = P @ (e[:, n + 1] * beta[:, n + 1])
        beta[:, n] /= beta[:, n].sum()
    g = alpha * beta / (alpha * beta).sum(axis=0)
    np.testing.assert_allclose(gamma, g, rtol=1e-12, atol=1e-14)
    assert ll == pytest.approx(float(np.sum(np.log(scale))), rel=1e-12)
    assert trans.sum() == pytest.approx(e.shape[1] - 1)


def test_em_reaches_a_maximum_of_the_likelihood():
    v = velocity(0.6, 8, 6000)
    fit = fit_switching_recursion([v])
    theta = fit.theta()
    ll = switching_log_likelihood([v], theta)
    assert ll == pytest.approx(fit.loglik, rel=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(8):  # no nearby point is better, beyond EM's tolerance
        step = rng.normal(size=theta.size) * 1e-3
        assert switching_log_likelihood([v], theta + step) < ll + 1e-6 * abs(ll)


@pytest.mark.slow
def test_the_bootstrap_standard_error_agrees_with_the_information():
    """On the exact model the observed information is the asymptotic standard error; the
    parametric bootstrap's, from B = 24 replicates, has a relative error 1/√(2(B − 1)): three of
    them is the tolerance.  The same seed gives the same replicates."""
    v = velocity(0.6, 2, 12_000)
    est = estimate_chain(series(v), None, WEIGHT)
    boot = bootstrap_chain(est.fit, [v.size], (0.0, 0.0, 0.0), 24, seed=7)
    tol = 3 / math.sqrt(2 * 23)
    assert boot["se"]["kappa"] / est.se["kappa"] == pytest.approx(1.0, abs=tol)
    assert abs(boot["bias"]) < 3 * boot["se"]["kappa"] / math.sqrt(24)
    again = bootstrap_chain(est.fit, [v.size], (0.0, 0.0, 0.0), 3, seed=7)
    assert again["values"] == boot["values"][:3]


def test_too_short_a_series_is_refused():
    with pytest.raises(SymfallError, match="at least 50 innovations"):
        fit_switching_recursion([np.arange(20.0)])
