"""Self-consistency: simulate a fitted model, refit the simulation, see what comes back
(symfall.report.refit, ``symfall check --refit``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import _sim_models
from symfall.cli import main
from symfall.learning.recursion import fit_recursion, soft_lasso_from_ar2
from symfall.model import Model
from symfall.report.refit import refit_check
from symfall.series.noise import noise_model
from symfall.series.arrays import series_from_arrays
from symfall.symbolic.expressions import ar2_coefficients_function


@pytest.fixture(scope="module")
def model():
    return Model.from_dict(_sim_models.make_model("uniform"))


def test_the_ar2_inversion_is_the_derived_step_inverted():
    for disc in ("paper", "consistent"):
        phi = ar2_coefficients_function(disc)(0.09, 0.14, 0.107, 2.0, 1.1)
        eps, omega2 = soft_lasso_from_ar2(float(phi[0]), float(phi[1]), 0.107, disc)
        assert (eps, omega2) == pytest.approx((0.09, 0.14), rel=1e-10)


@pytest.mark.slow
@pytest.mark.parametrize("noise, kappa", [("iid", None), ("markov", 0.9)])
def test_the_recursion_likelihood_recovers_the_recursion_and_the_paper_estimator_does_not(
        model, noise, kappa):
    """8 seeds × 20 000 simulated steps of a model (ω² = 0.05, λ = 0.1): the recursion's
    likelihood (λ held) puts each of ε, ω², k², φ1, φ2 inside its 95 % interval in at least 6
    of 8 (P(at most 5 of 8) = 0.006 for a calibrated interval; measured 7–8 of 8); the paper's
    estimator never recovers λ (its refit measures the recursion's own, docs/paper.md §8) and
    recovers fewer than a third of its parameters over the seeds (measured 1–4 of 8 a seed)."""
    counts, paper = {}, 0
    for seed in range(8):
        r = refit_check(model, steps=20_000, seed=seed, noise=noise, kappa=kappa)
        assert set(r["recovered"]["recursion"]) == {"omega2", "k2", "epsilon", "phi1", "phi2"}
        for key, ok in r["recovered"]["recursion"].items():
            counts[key] = counts.get(key, 0) + bool(ok)
        assert r["recovered"]["paper"]["lam"] is False
        paper += sum(bool(x) for x in r["recovered"]["paper"].values())
    assert min(counts.values()) >= 6, counts
    assert paper < 8 * 8 / 3, paper


def test_the_recursion_likelihood_sees_through_white_noise():
    eps, om, lam = 0.0896, 0.1452, 0.1071
    phi1, phi2, psi, _ = (float(x) for x in ar2_coefficients_function("paper")(
        eps, om, lam, 2.2, 1.1))
    from scipy.signal import lfilter

    rng = np.random.default_rng(1)
    x = lfilter([psi], [1, -phi1, -phi2], rng.uniform(-2, 2, 42_000))[2000:]
    s = series_from_arrays(np.arange(x.size) * 0.02, 2.2 + x + 0.08 * rng.standard_normal(x.size))
    fit = fit_recursion(s, noise_model(s, "auto"), lam=lam)
    for key, true in (("epsilon", eps), ("omega2", om), ("phi1", phi1), ("phi2", phi2)):
        lo, hi = fit.intervals[key]
        assert lo <= true <= hi, (key, true, fit.intervals[key])
    assert fit.noise_variance == pytest.approx(0.0064, rel=0.25)


def test_check_refit_prints_the_table_and_says_json(model, tmp_path, capsys):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model.to_dict()))
    rc = main(["check", "--refit", str(path), "--steps", "5000", "--seed", "1"])
    out = capsys.readouterr().out
    assert rc == 1  # the paper's estimator does not recover its own recursion
    assert "recursion likelihood" in out and "not identified" in out and "omega2" in out
    assert main(["check", "--refit", str(path), "--steps", "5000", "--json"]) == 1
    obj = json.loads(capsys.readouterr().out)
    assert set(obj) >= {"truth", "paper", "recursion", "recovered"}
    assert main(["check", "--refit", str(path), "--steps", "10"]) == 2
    assert "at least 1000 steps" in capsys.readouterr().err
