"""The regime-switching noise: the reference draw, the derived moments against long simulations,
`symfall match --drive markov` and the model file's chain keys."""

import json
import shutil
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.signal import lfilter

from symfall.cli import main
from symfall.errors import SymfallError
from symfall.mixtures.chain import chain_parameters, chain_states, persistent_share, sample_chain
from symfall.mixtures.matching import rule_of_thumb
from symfall.model import load_model
from symfall.symbolic.epsilon import solve_epsilon
from symfall.symbolic.expressions import ar2_coefficients_function
from symfall.symbolic.regime_drive import derive_markov

ROOT = Path(__file__).resolve().parents[2]
MIX = rule_of_thumb("uniform", ((1.0, 4.0), (7.0, 9.0)), None, 0.6)


def _loop_states(u0, w, kappa):
    out, prev = [], None
    for x in u0:
        if prev is None:
            s = x < w
        elif prev:
            s = x < w + (1 - w) * kappa
        else:
            s = x < w - w * kappa
        out.append(bool(s))
        prev = s
    return np.array(out)


def test_kappa_zero_is_the_iid_draw_bit_for_bit():
    a = MIX.sample(5000, np.random.default_rng(7))
    b = sample_chain(MIX, 0.0, 5000, np.random.default_rng(7))
    assert np.array_equal(a, b)


@pytest.mark.parametrize("kappa", [0.7, 0.95, -0.4, -0.6])
def test_the_vectorised_parts_follow_the_convention_draw_by_draw(kappa):
    u0 = np.random.default_rng(3).random(3000)
    assert np.array_equal(chain_states(u0, 0.6, kappa), _loop_states(u0, 0.6, kappa))


@settings(max_examples=40, deadline=None)
@given(st.floats(0.02, 0.98), st.floats(0.0, 1.0), st.integers(0, 2**32 - 1))
def test_the_parts_follow_the_convention_for_any_weight_and_kappa(w, t, seed):
    lo = max(-w / (1 - w), -(1 - w) / w)
    kappa = lo + t * (0.999 - lo)
    u0 = np.random.default_rng(seed).random(300)
    assert np.array_equal(chain_states(u0, w, kappa), _loop_states(u0, w, kappa))


def test_chain_parameters_and_their_bounds():
    c = chain_parameters(0.6, 0.9)
    assert c["p"] == pytest.approx(0.4 * 0.1) and c["q"] == pytest.approx(0.6 * 0.1)
    assert chain_parameters(0.6, -2 / 3)["q"] == pytest.approx(1.0)
    for bad in (1.0, -0.7, float("nan"), "x", True):
        with pytest.raises(SymfallError):
            chain_parameters(0.6, bad)


def _theory(disc, eps, omega2, lam, k2, kappa, r, var_eta, lags):
    """γ(0), γ(1), g derived (Cramer), then γ(j) by the derived recursion's AR(2) coefficients."""
    d = derive_markov(disc)
    s = d.s
    inputs = [s.eps, s.omega2, s.lam, s.k, d.kappa, d.r, d.var_eta, s.vbar]
    f = ca.Function("theory", inputs, [d.gamma0_solved.value(), d.gamma1_solved.value(),
                                       d.g_solved.value()])
    g0, g1, g = (float(x) for x in f(eps, omega2, lam, np.sqrt(k2), kappa, r, var_eta, 0.0))
    phi1, phi2, psi, _ = (float(x) for x in ar2_coefficients_function(disc)(
        eps, omega2, lam, 0.0, np.sqrt(k2)))
    gam = [g0, g1]
    for j in range(2, lags + 1):
        gam.append(phi1 * gam[-1] + phi2 * gam[-2] + psi * kappa ** (j - 1) * g)
    return np.array(gam), g, (phi1, phi2, psi)


@pytest.mark.parametrize("disc, kappa", [("paper", 0.9), ("consistent", -0.5)])
def test_derived_variance_and_autocovariances_match_a_long_simulation(disc, kappa):
    omega2, lam, k2 = 0.1, 0.05, 2.0
    r = persistent_share(MIX)
    eps = solve_epsilon(omega2, lam, k2, disc, kappa=kappa, r=r).require_admissible()
    var_eta = float(MIX.variance)
    lags = 8
    gam, g, (phi1, phi2, psi) = _theory(disc, eps, omega2, lam, k2, kappa, r, var_eta, lags)
    assert gam[0] == pytest.approx(var_eta, rel=1e-9)  # ε solves γ(0) = σ_η²
    eta = sample_chain(MIX, kappa, 1_000_000, np.random.default_rng(2026)) - float(MIX.mean)
    y = lfilter([psi], [1.0, -phi1, -phi2], eta)  # y_n = x_{n+1}: the recursion, linear in η
    x = np.zeros(201)
    for n in range(1, 200):  # the recursion as a loop, for the first steps
        x[n + 1] = phi1 * x[n] + phi2 * x[n - 1] + psi * eta[n]
    assert np.allclose(lfilter([psi], [1.0, -phi1, -phi2], eta[1:200]), x[2:201], rtol=1e-12,
                       atol=1e-12)
    burn = 20_000
    xs, drive = y[burn - 1:-1], eta[burn:]  # x_n and η_n
    batches = 100
    m = (xs.size - lags) // batches * batches
    est = np.array([xs[j:m + j] * xs[:m] for j in range(lags + 1)] + [xs[:m] * drive[:m]])
    per_batch = est.reshape(lags + 2, batches, -1).mean(axis=2)
    mean, se = per_batch.mean(axis=1), per_batch.std(axis=1, ddof=1) / np.sqrt(batches)
    target = np.append(gam, g)
    assert np.all(np.abs(mean - target) < 4 * se), (mean, target, se)
    assert gam[0] > 0 and abs(g) > 6 * se[-1]  # the chain's share is resolved


def _model(tmp_path, chain=True):
    path = tmp_path / "m.json"
    shutil.copy(ROOT / "models" / "fit.json", path)
    obj = json.loads(path.read_text())
    obj["parts"].pop("chain", None)  # a model fitted before the chain's estimator existed
    if chain:
        w = obj["parts"]["weight"]
        obj["parts"]["chain"] = {"kappa": 0.95, "p": (1 - w) * 0.05, "q": w * 0.05,
                                 "estimator": "test", "se": 0.01}
    path.write_text(json.dumps(obj))
    return path


def test_match_noise_markov_writes_the_chain_and_the_generalised_epsilon(tmp_path, capsys):
    path = _model(tmp_path)
    assert main(["match", "--model", str(path), "--family", "uniform", "--drive", "markov",
                 "--json"]) == 0
    mixture = json.loads(capsys.readouterr().out)
    assert mixture["noise"] == "markov" and mixture["chain"]["kappa"] == 0.95
    assert mixture["chain"]["estimator"] == "test"
    model = load_model(path)
    chain = model.mixture["chain"]
    eps = model.mixture["epsilon"]["selected"]
    params = model.params
    again = solve_epsilon(params["omega2"], params["lam"], model.mixture["k2"], "paper",
                          kappa=chain["kappa"], r=chain["r"])
    assert eps == again.selected
    assert eps != solve_epsilon(params["omega2"], params["lam"], model.mixture["k2"]).selected
    assert main(["match", "--model", str(path), "--family", "uniform"]) == 0
    assert "noise" not in load_model(path).mixture  # the default is the paper's iid noise


def test_the_old_option_name_noise_still_works_and_warns(tmp_path, capsys):
    (tmp_path / "new").mkdir(), (tmp_path / "old").mkdir()
    new, old = _model(tmp_path / "new"), _model(tmp_path / "old")
    assert main(["match", "--model", str(new), "--family", "uniform", "--drive", "markov"]) == 0
    assert "warning" not in capsys.readouterr().err
    assert main(["match", "--model", str(old), "--family", "uniform", "--noise", "markov"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert err == ["symfall: warning: --noise is deprecated and will be removed in the next "
                   "release; use --drive"]
    assert new.read_bytes() == old.read_bytes()


def test_match_noise_markov_needs_a_chain(tmp_path, capsys):
    path = _model(tmp_path, chain=False)
    assert main(["match", "--model", str(path), "--family", "uniform", "--drive", "markov"]) == 2
    assert "parts.chain" in capsys.readouterr().err
    assert main(["match", "--model", str(path), "--family", "wigner", "--drive", "markov",
                 "--kappa", "0.5"]) == 0
    assert load_model(path).mixture["chain"]["estimator"] == "given"


@pytest.mark.parametrize("edit, words", [
    (lambda o: o["parts"]["chain"].update(kappa=1.5), "parts.chain.kappa"),
    (lambda o: o["parts"]["chain"].update(p=0.3), "parts.chain.p"),
    (lambda o: o["mixture"].update(noise="levy"), "mixture.noise"),
    (lambda o: o["mixture"].pop("chain"), "mixture.chain"),
    (lambda o: o["mixture"]["chain"].update(kappa="high"), "mixture.chain.kappa"),
])
def test_the_loader_validates_the_chain_keys(tmp_path, edit, words):
    path = _model(tmp_path)
    assert main(["match", "--model", str(path), "--family", "uniform", "--drive", "markov"]) == 0
    obj = json.loads(path.read_text())
    edit(obj)
    path.write_text(json.dumps(obj))
    with pytest.raises(SymfallError, match=words.replace(".", r"\.")):
        load_model(path)
