"""Self-consistency: simulate a fitted model, read it as its data were, refit it with both
estimators, count the coverage (symfall.report.refit, ``symfall check --refit``)."""

from __future__ import annotations

import json

import pytest

import _sim_models
from symfall.cli import main
from symfall.model import Model
from symfall.report.refit import refit_check, refit_passes


@pytest.fixture(scope="module")
def model():
    """A paper-estimator model (ω² = 0.05, λ = 0.1) with its uniform mixture."""
    return Model.from_dict(_sim_models.make_model("uniform"))


@pytest.mark.slow
@pytest.mark.parametrize("noise, kappa", [("iid", None), ("markov", 0.9)])
def test_check_refit_counts_the_likelihoods_coverage_of_a_likelihood_model(
        noise, kappa, tmp_path):
    """A likelihood model fitted to the recursion (inside the region), simulated 12 times for
    20 000 steps (iid or the regime drive), read with its tracking noise: the likelihood's 95 %
    intervals hold ε, ω², k², λ and the noise level in at least 9 of 12 runs (the 1 % lower tail
    of Bin(12, 0.85); measured 11–12 of 12 for the iid drive, 12 of 12 for the regime drive)."""
    from _recursions import _generating_model

    gen = _generating_model("iid")
    r = refit_check(gen, steps=20_000, seed=7, noise=noise, kappa=kappa, runs=12)
    cov = r["coverage"]["likelihood"]
    print("coverage", noise, {k: v["covered"] for k, v in cov.items()})
    assert refit_passes(r), cov
    assert set(cov) == {"epsilon", "omega2", "k2", "lam", "noise_sigma"}


def test_check_refit_prints_the_coverage_of_both_estimators_and_says_json(model, tmp_path,
                                                                         capsys):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model.to_dict()))
    rc = main(["check", "--refit", str(path), "--steps", "5000", "--seed", "1", "--runs", "2"])
    out = capsys.readouterr().out
    assert rc in (0, 1)
    assert "recursion likelihood" in out and "paper estimator" in out and "not identified" in out
    assert "of 2 (" in out and "noise_sigma" in out
    assert main(["check", "--refit", str(path), "--steps", "5000", "--runs", "1",
                 "--json"]) in (0, 1)
    obj = json.loads(capsys.readouterr().out)
    assert set(obj) >= {"truth", "paper", "likelihood", "recovered", "coverage"}
    assert main(["check", "--refit", str(path), "--steps", "10"]) == 2
    assert "at least 1000 steps" in capsys.readouterr().err
    assert main(["check", "--refit", str(path), "--runs", "0"]) == 2
