"""SoftLasso.simulate with the regime-switching noise: the chain of the fit's
``parts_["chain"]``, reproducible per seed, different from the paper's iid noise, and κ = 0 the
iid model bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import symfall
from symfall.errors import SymfallError


def test_the_fit_records_a_chain(fitted):
    chain = fitted.parts_["chain"]
    assert -1 < chain["kappa"] < 1 and 0 <= chain["p"] <= 1 and 0 <= chain["q"] <= 1


def test_markov_simulation_is_reproducible_per_seed_and_differs_from_iid(fitted):
    a = fitted.simulate(400, seed=5, drive="markov", backend="python")
    np.testing.assert_array_equal(a, fitted.simulate(400, seed=5, drive="markov",
                                                     backend="python"))
    assert not np.array_equal(a, fitted.simulate(400, seed=6, drive="markov", backend="python"))
    assert not np.array_equal(a, fitted.simulate(400, seed=5, backend="python"))
    # the model is what mixture_for_model(noise="markov") builds with the fit's own chain
    model = fitted.matched(drive="markov")
    assert model.mixture["noise"] == "markov"
    assert model.mixture["chain"]["kappa"] == fitted.parts_["chain"]["kappa"]
    np.testing.assert_array_equal(a, symfall.simulate(model, steps=400, seed=5,
                                                      backend="python"))


@pytest.mark.parametrize("family", ["uniform", "wigner"])
def test_markov_noise_with_kappa_zero_is_the_iid_model(fitted, family):
    iid = fitted.simulate(300, seed=2, family=family, trajectories=2, backend="python")
    zero = fitted.simulate(300, seed=2, family=family, trajectories=2, drive="markov",
                           kappa=0.0, backend="python")
    np.testing.assert_array_equal(iid, zero)


def test_a_given_kappa_replaces_the_fits(fitted):
    model = fitted.matched(drive="markov", kappa=0.5)
    assert model.mixture["chain"]["kappa"] == 0.5
    assert not np.array_equal(fitted.simulate(300, seed=1, drive="markov", kappa=0.5,
                                              backend="python"),
                              fitted.simulate(300, seed=1, drive="markov", backend="python"))


@pytest.mark.parametrize("kwargs, words", [
    ({"drive": "pink"}, "unknown drive"),
    ({"kappa": 0.5}, "drive=\"markov\""),
    ({"drive": "markov", "kappa": 1.0}, "κ"),
])
def test_bad_drive_is_one_error(fitted, kwargs, words):
    with pytest.raises(SymfallError, match=words):
        fitted.simulate(10, seed=1, backend="python", **kwargs)


def test_save_writes_the_regime_switching_mixture(fitted, tmp_path):
    path = fitted.save(tmp_path / "m.json", family="uniform", drive="markov")
    model = symfall.load_model(path)
    assert model.mixture["noise"] == "markov"
    assert model.mixture["chain"]["kappa"] == fitted.parts_["chain"]["kappa"]
    np.testing.assert_array_equal(symfall.simulate(model, 300, seed=1),
                                  fitted.simulate(300, seed=1, drive="markov"))
    with pytest.raises(SymfallError, match="give family="):
        fitted.save(tmp_path / "n.json", drive="markov")


def test_the_old_keyword_noise_still_works_and_warns(fitted, tmp_path):
    with pytest.warns(FutureWarning, match="noise= is deprecated.*use drive="):
        old = fitted.simulate(200, seed=3, noise="markov", backend="python")
    np.testing.assert_array_equal(old, fitted.simulate(200, seed=3, drive="markov",
                                                       backend="python"))
    with pytest.warns(FutureWarning, match="use drive="):
        assert fitted.matched(noise="markov").mixture["noise"] == "markov"
