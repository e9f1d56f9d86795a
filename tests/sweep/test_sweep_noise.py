"""The sweep's ``noise`` key: the regime-switching noise in a spec, its key, its
mixture and its row; κ = 0 is the iid task's numbers."""

from __future__ import annotations

import json

import pytest

from _sim_models import WEIGHT, make_model  # noqa: E402

from symfall.errors import SymfallError
from symfall.mixtures.chain import chain_parameters
import symfall.sweep as sw
from symfall.sweep.rows import COLUMN_NAMES, clean_row

#: The statistics columns of a row (what a task computed).
STATS = ("mean", "variance", "share_above", "excursions", "excursion_rate_per_1000_steps",
         "excursion_mean_duration_steps", "w1", *(f"acf_{k}" for k in range(1, 11)))
KAPPA = 0.9


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """model.json (no chain) and chain.json (the fit's parts.chain with κ = 0.9)."""
    d = tmp_path_factory.mktemp("noise-models")
    (d / "model.json").write_text(json.dumps(make_model("uniform")))
    m = make_model("uniform")
    m["parts"]["chain"] = {**chain_parameters(WEIGHT, KAPPA), "estimator": "given"}
    (d / "chain.json").write_text(json.dumps(m))
    return d


def _tasks(models, **keys):
    doc = {"task": [{"model": "chain.json", "family": "uniform", "seed": 3, "steps": 3000,
                     **keys}]}
    return sw.parse_spec(doc, models).tasks


def test_markov_noise_takes_the_fits_chain_and_enters_the_key(models):
    (iid,) = _tasks(models)
    (same,) = _tasks(models, noise="iid", kappa=0.5)  # κ applies to markov only: left out
    (markov,) = _tasks(models, noise="markov")
    (given,) = _tasks(models, noise="markov", kappa=0.5)
    assert iid.key == same.key and iid.noise == "iid" and iid.kappa is None
    assert "noise" not in iid.inputs()  # an iid task keeps the key it had before the key
    assert markov.noise == "markov" and markov.kappa == KAPPA
    assert len({iid.key, markov.key, given.key}) == 3
    chain = markov.mixture["chain"]
    assert markov.mixture["noise"] == "markov"
    assert chain["kappa"] == KAPPA and chain["p"] == pytest.approx((1 - WEIGHT) * (1 - KAPPA))
    assert chain["q"] == pytest.approx(WEIGHT * (1 - KAPPA)) and 0 < chain["r"] < 1
    assert given.mixture["chain"]["kappa"] == 0.5


@pytest.mark.parametrize("keys, words", [
    ({"model": "model.json", "noise": "markov"}, "no parts.chain"),
    ({"noise": "markov", "kappa": -0.5}, "κ"),        # p, q not probabilities for this w
    ({"noise": "markov", "kappa": 1.0}, "kappa"),
    ({"noise": "pink"}, "noise must be one of iid, markov"),
])
def test_a_bad_noise_is_a_spec_error(models, keys, words):
    with pytest.raises(SymfallError, match=words):
        _tasks(models, **keys)


def test_a_markov_task_records_its_noise(models):
    """Its row (ok, or failed with its reason) carries the noise and κ it was asked for."""
    (task,) = _tasks(models, noise="markov")
    row = sw.run_task(task)
    assert row["noise"] == "markov" and row["kappa"] == KAPPA and row["key"] == task.key
    assert set(row) == set(COLUMN_NAMES)
    clean = clean_row(row)
    assert clean["noise"] == "markov" and clean["kappa"] == KAPPA
    (iid,) = _tasks(models)
    plain = sw.run_task(iid)
    assert plain["status"] == "ok" and plain["noise"] == "iid" and plain["kappa"] is None


def test_markov_noise_with_kappa_zero_is_the_iid_task(models):
    (iid,) = _tasks(models)
    (zero,) = _tasks(models, noise="markov", kappa=0.0)
    assert zero.key != iid.key
    a, b = sw.run_task(iid), sw.run_task(zero)
    assert a["status"] == b["status"] == "ok"
    for name in (*STATS, "epsilon", "spectral_radius"):
        assert a[name] == b[name], name


def test_a_markov_task_runs_with_the_generalised_epsilon(models):
    from symfall.symbolic.epsilon import solve_epsilon

    (task,) = _tasks(models, noise="markov")
    row = sw.run_task(task)
    assert row["status"] == "ok", row["error"]
    chain = task.mixture["chain"]
    want = solve_epsilon(row["omega2"], row["lam"], row["k2"], task.discretisation,
                         kappa=chain["kappa"], r=chain["r"]).selected
    assert row["epsilon"] == pytest.approx(want, rel=1e-12)
