"""The drive memory's regimes (symfall.mixtures.memory_drive, docs/paper.md §10).

What is claimed, and checked here:

* construction: the superposition's persistent share w(1 − w)Δ²/σ_η² is the parts' read through
  the recursion (checked against the recursion's impulse response), its mean and variance the
  velocity parts', its chain's κ the likelihood's, for every family;
* the law that makes the model worth having: a simulation of it (the C simulator, the
  "markov" drive) has the autocorrelation of the likelihood's recursion driven by
  ρ_η(h) = r κ^h at every lag 1–60, within its Monte Carlo error (the spread over independent
  trajectories, not a tuned tolerance), while §7's chain over the velocity's parts (the
  regime-switching model of the same fit) does not;
* bad input: a model whose likelihood found no drive memory, or with supports or a weight
  given, is refused with one line (the CLI: exit status 2, the model file untouched).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import symfall
from symfall.errors import SymfallError
from symfall.learning.kalman import state_space
from symfall.mixtures.chain import persistent_share
from symfall.mixtures.matching import mixture_for_model
from symfall.mixtures.memory_drive import memory_parts, regime_share
from symfall.patterns.dwell import pooled_acf

ROOT = Path(__file__).resolve().parents[2]
FIT = ROOT / "models" / "fit.json"
LAGS = 60


def _model():
    return symfall.load_model(FIT)


def _likelihood(model) -> dict:
    return model.extra["estimators"]["likelihood"]["values"]


@pytest.mark.parametrize("family", ["uniform", "wigner", "triangular"])
def test_the_superposition_carries_the_likelihoods_persistent_share(family):
    model = _model()
    values = _likelihood(model)
    mm = mixture_for_model(model, family, noise="memory")
    mix, chain = mm.mixture, mm.mixture["chain"]
    assert mix["noise"] == "markov"
    assert chain["kappa"] == values["kappa"]
    assert chain["r"] == pytest.approx(regime_share(model), rel=1e-9)
    assert chain["r_likelihood"] == values["r"]
    p = model.parts
    w = p["weight"]
    mean = w * p["m1"] + (1 - w) * p["m2"]
    var = w * p["var1"] + (1 - w) * p["var2"] + w * (1 - w) * (p["m2"] - p["m1"]) ** 2
    assert mix["mean"] == pytest.approx(mean, rel=1e-9)
    assert mix["variance"] == pytest.approx(var, rel=1e-9)
    assert chain["p"] == pytest.approx((1 - w) * (1 - values["kappa"]), rel=1e-12)
    assert chain["q"] == pytest.approx(w * (1 - values["kappa"]), rel=1e-12)
    # ε is the likelihood's (held), and the epsilon equation has it among its roots
    assert mix["epsilon"]["selected"] == pytest.approx(values["epsilon"], rel=1e-8)


def test_the_regime_share_is_the_parts_read_through_the_recursion():
    """r = w(1 − w)Δ_u²/(w(1 − w)Δ_u² + v_e): the step whose steady response is the parts'
    step, the white variance whose response is the parts' own, against a direct simulation of
    the recursion's gains (its impulse response summed, and squared and summed)."""
    from scipy.signal import lfilter

    model = _model()
    v, p = _likelihood(model), model.parts
    h = lfilter([1.0], [1.0, -v["phi1"], -v["phi2"]], np.r_[1.0, np.zeros(20_000)])
    w = p["weight"]
    level = w * (1 - w) * ((p["m2"] - p["m1"]) / h.sum()) ** 2
    white = (w * p["var1"] + (1 - w) * p["var2"]) / np.sum(h ** 2)
    assert regime_share(model) == pytest.approx(level / (level + white), rel=1e-9)
    assert 0.05 < regime_share(model) < 0.08  # the benchmark's: 0.06–0.07, against 0.52 of §7


def test_memory_parts_place_the_means_for_r():
    model = _model()
    parts = memory_parts(model)
    r = regime_share(model)
    w = parts["weight"]
    var = w * parts["var1"] + (1 - w) * parts["var2"] + w * (1 - w) * (parts["m2"] -
                                                                     parts["m1"]) ** 2
    assert w * (1 - w) * (parts["m2"] - parts["m1"]) ** 2 / var == pytest.approx(r, rel=1e-12)
    assert parts["var1"] == parts["var2"] == pytest.approx((1 - r) * var, rel=1e-12)


def _acf_z(mm, trajectories: int = 12, steps: int = 60_000, seed: int = 7):
    """(z of the trajectories' mean acf against the likelihood's at lags 1…LAGS, the theory):
    z = (mean − theory)/(sd over trajectories/√M)."""
    v = symfall.simulate(mm, steps=steps, trajectories=trajectories, seed=seed,
                         random_init=True, burn_in=2000)
    acfs = np.array([pooled_acf([row], LAGS) for row in v])
    values, chain = _likelihood(mm), mm.mixture["chain"]
    ss = state_space(values["phi1"], values["phi2"], values["sigma_u2"], 0.0,
                     kappa=chain["kappa"], r=chain["r"])
    P, T, H = ss.P0, ss.T, ss.H
    gamma, Tk = [], np.eye(T.shape[0])
    for _ in range(LAGS + 1):
        gamma.append(H @ Tk @ P @ H)
        Tk = T @ Tk
    theory = np.array(gamma) / gamma[0]
    se = acfs.std(axis=0, ddof=1)[1:] / math.sqrt(trajectories)
    return (acfs.mean(axis=0)[1:] - theory[1:]) / se, theory


def test_a_simulation_has_the_autocorrelation_of_its_recursion_and_chain():
    """The simulated acf (12 trajectories of 60 000 steps, the C simulator) against the linear
    model's (the likelihood's recursion driven by ρ_η(h) = r κ^h, the chain's κ and r) at every
    lag 1–60.  The sample acf's bias is O(1/n) (here under 1e-3, below a tenth
    of the standard error), so the z's are standard normal at each lag, correlated across
    lags: |z| ≤ 4 at all 60 lags fails by chance with probability below 60 · 6.3e-5 < 0.4 %."""
    z, _ = _acf_z(mixture_for_model(_model(), "uniform", noise="memory"))
    assert np.max(np.abs(z)) <= 4.0, f"largest |z| {np.max(np.abs(z)):.2f} at lag " \
                                     f"{int(np.argmax(np.abs(z))) + 1}"


def test_the_chain_over_the_velocitys_parts_misses_that_autocorrelation():
    """The same check, against the drive's regimes' linear model, fails for §7's chain over the
    velocity's parts at the same κ (its persistent share 0.52 of σ_η² against 0.067): the test
    can fail."""
    model = _model()
    memory = mixture_for_model(model, "uniform", noise="memory")
    mm = mixture_for_model(model, "uniform", noise="markov", kappa=_likelihood(model)["kappa"])
    assert mm.mixture["chain"]["r"] > 0.3
    mm = dataclasses.replace(mm, extra={**mm.extra, "mixture": {
        **mm.mixture, "chain": {**mm.mixture["chain"], "r": memory.mixture["chain"]["r"]}}})
    z, _ = _acf_z(mm)
    assert np.max(np.abs(z)) > 10


def _without_memory(model):
    lik = dict(model.extra["estimators"]["likelihood"])
    lik["drive"] = {**lik["drive"], "memory": False,
                    "why": "the drive has no memory: its likelihood ratio to the paper's iid "
                           "drive is 1.2 (at most 4)"}
    lik["values"] = {**lik["values"], "kappa": 0.0, "r": 0.0}
    estimators = {**model.extra["estimators"], "likelihood": lik}
    return dataclasses.replace(model, extra={**model.extra, "estimators": estimators})


def test_a_drive_without_memory_is_refused_with_the_likelihoods_reason():
    with pytest.raises(SymfallError, match="has no memory.*need a drive with memory"):
        mixture_for_model(_without_memory(_model()), "uniform", noise="memory")


@pytest.mark.parametrize("kw, match", [({"weight": 0.9}, "no weight"),
                                       ({"supports": ((1, 4), (7, 9))}, "no supports")])
def test_options_that_would_move_r_are_refused(kw, match):
    with pytest.raises(SymfallError, match=match):
        mixture_for_model(_model(), "uniform", noise="memory", **kw)


def test_cli_match_drive_memory(tmp_path, capsys):
    from symfall.cli import main

    path = tmp_path / "m.json"
    shutil.copy(FIT, path)
    assert main(["match", "--model", str(path), "--family", "wigner", "--drive", "memory"]) == 0
    out = capsys.readouterr().out
    assert "the drive's regimes (the likelihood's κ): κ = 0.976" in out
    written = json.loads(path.read_text())
    assert written["mixture"]["noise"] == "markov"
    assert written["mixture"]["chain"]["estimator"] == "likelihood drive memory"


def test_cli_match_drive_memory_without_memory_is_one_line(tmp_path, capsys):
    from symfall.cli import main
    from symfall.model import save_model

    path = tmp_path / "m.json"
    save_model(_without_memory(_model()), path)
    before = path.read_bytes()
    assert main(["match", "--model", str(path), "--family", "uniform", "--drive", "memory"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error: ")
    assert path.read_bytes() == before
