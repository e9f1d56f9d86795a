"""Tests of the paper's baseline models (symfall.simulation.baselines, symfall simulate --model)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from _sim_models import make_model  # noqa: E402

from symfall.simulation import baselines as bl  # noqa: E402
from symfall import symbolic as sym  # noqa: E402
from symfall.cli import main  # noqa: E402
from symfall.errors import SymfallError  # noqa: E402


@pytest.fixture(scope="module")
def model():
    return make_model("uniform")


def test_newton_free_fall_is_linear(model):
    v = bl.simulate_baseline("newton", model, steps=100, v0=1.0, params={"g": 0.25})
    np.testing.assert_allclose(v, 1.0 + 0.25 * np.arange(2, 102), rtol=1e-13)
    p = bl.baseline_parameters("free-fall", model)
    assert p["g"] == pytest.approx(model["params"]["lam"] * model["params"]["vbar"])


def test_stokes_satisfies_discrete_newton_stokes(model):
    v = bl.simulate_baseline("stokes", model, steps=300, v0=1.9, v1=2.0)
    full = np.concatenate([[1.9, 2.0], v])
    lam, vbar = model["params"]["lam"], model["params"]["vbar"]
    s = sym.recursion_symbols()
    import casadi as ca
    f = ca.Function("r", [s.v_prev, s.v_n, s.v_next, s.lam, s.vbar], [sym.stokes_term(s)])
    for i in range(1, len(full) - 1):
        r = float(f(full[i - 1], full[i], full[i + 1], lam, vbar))
        assert abs(r) < 1e-13 * max(1.0, *np.abs(full[i - 1:i + 2]))
    assert np.abs(full).max() > 1e6  # the parasitic root has grown: a real check of the scheme


def test_stokes_at_the_terminal_velocity_stays_there(model):
    vbar = model["params"]["vbar"]
    v = bl.simulate_baseline("discrete-newton-stokes", model, steps=1000, v0=vbar, v1=vbar)
    np.testing.assert_allclose(v, vbar, rtol=1e-14)


def test_stokes_divergence_stops_with_a_message_not_nan(model):
    with pytest.raises(SymfallError, match=r"stokes stops at step \d+: .*overflowed"):
        bl.simulate_baseline("stokes", model, steps=20000)


def test_lee_approaches_the_periodic_solution(model):
    p = bl.baseline_parameters("lee", model)
    v = bl.simulate_baseline("lee", model, steps=100)
    n = np.arange(2, 102)
    periodic = p["vT"] * (1 + p["d"] * np.cos(p["omega"] * n))
    dev = np.abs(v - periodic)
    # the deviation decays exactly as e^{−λ} per step
    np.testing.assert_allclose(dev[1:] / dev[:-1], math.exp(-p["lam"]), rtol=1e-9)
    assert p["omega"] == pytest.approx(math.sqrt(model["params"]["omega2"]))


def test_hard_lasso_satisfies_model_equation1(model):
    # parameters whose iteration stays bounded for a while: check each step solves the equation
    prm = {"beta9": 1.0, "beta6": 0.1, "beta3": 0.1, "beta1": 0.0005}
    v = bl.simulate_baseline("hysteresis", model, steps=60, v0=2.0, v1=2.3, params=prm)
    full = np.concatenate([[2.0, 2.0, 2.3], v])  # v_{−1} = v_0
    for i in range(3, len(full)):
        x = full[i - 1] - 2 * full[i - 2] + full[i - 3]
        r = sym.model_equation(full[i], x, prm["beta9"], prm["beta6"], prm["beta3"],
                               prm["beta1"])
        assert abs(r) < 1e-9 * max(1.0, abs(full[i]) * max(1.0, abs(x)) ** 2)


def test_hard_lasso_division_by_zero_stops(model):
    # v0 = v1 gives v'' = 0 at the first step, and β1 = 0 makes β6 v'' − β1 = 0
    with pytest.raises(SymfallError, match="division by zero"):
        bl.simulate_baseline("hard-lasso", model, steps=10, params={"beta1": 0.0})


def test_quadric_picks_a_root_each_step_reproducibly(model):
    prm = bl.baseline_parameters("quadric", model)
    a = bl.simulate_baseline("quadric", model, steps=40, seed=3)
    b = bl.simulate_baseline("quadric", model, steps=40, seed=3)
    c = bl.simulate_baseline("quadric", model, steps=40, seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    vbar = model["params"]["vbar"]
    full = np.concatenate([[vbar, vbar], a])
    for i in range(1, len(full) - 1):
        ddv = full[i + 1] - 2 * full[i] + full[i - 1]
        r = sym.model_equation(full[i], ddv, prm["beta9"], prm["beta6"], prm["beta3"],
                               prm["beta1"])
        assert abs(r) < 1e-8 * max(1.0, abs(full[i]), ddv * ddv)


def test_quadric_without_real_root_stops(model):
    with pytest.raises(SymfallError, match="no real root"):
        bl.simulate_baseline("quadric", model, steps=10, seed=0,
                             params={"beta9": 1.0, "beta6": 0.0, "beta3": 0.0, "beta1": -1.0})


def test_taylor_coefficients_reproduce_the_expressions():
    rng = np.random.default_rng(1)
    h = bl._hysteresis_function()
    q = bl._quadric_function()
    for _ in range(20):
        b = rng.normal(size=4)
        x, v = rng.normal(size=2)
        n0, n1, n2, s0, s1 = bl._numbers(h, *b)
        # (model-equation1): v = −(β9 x − β3) x / (β6 x − β1)
        assert (n0 + n1 * x + n2 * x * x) / (s0 + s1 * x) == pytest.approx(
            -(b[0] * x - b[2]) * x / (b[1] * x - b[3]), rel=1e-10)
        a0, a1, b0, b1, k0, k1 = bl._numbers(q, *b)
        lhs = (a0 + a1 * v) * x * x + (b0 + b1 * v) * x + (k0 + k1 * v)
        assert lhs == pytest.approx(sym.model_equation(v, x, *b), rel=1e-10, abs=1e-12)


def test_unknown_model_and_parameter_are_refused(model):
    with pytest.raises(SymfallError, match="unknown model"):
        bl.simulate_baseline("galileo", model, steps=10)
    with pytest.raises(SymfallError, match="no parameter"):
        bl.simulate_baseline("newton", model, steps=10, params={"lam": 1.0})


@pytest.fixture()
def model_file(tmp_path, model):
    p = tmp_path / "m.json"
    p.write_text(json.dumps(model))
    return p


@pytest.mark.parametrize("name", ["newton", "stokes", "lee", "hard-lasso", "quadric"])
def test_cli_runs_each_baseline(model_file, capsys, name):
    argv = ["simulate", str(model_file), "--model", name, "--steps", "20", "--seed", "1"]
    if name == "hard-lasso":
        argv += ["--v0", "2", "--v1", "2.3"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 20 and all(math.isfinite(float(x)) for x in lines)


@pytest.mark.parametrize("argv, words", [
    (["--model", "stokes", "--steps", "20000"], "overflowed"),
    (["--model", "galileo", "--steps", "5"], "unknown model"),
    (["--model", "newton", "--steps", "5", "--param", "g"], "NAME=VALUE"),
    (["--model", "newton", "--steps", "5", "--backend", "c"], "Python only"),
    (["--model", "quadric", "--steps", "5", "--param", "beta6=0", "--param", "beta3=0",
      "--param", "beta1=-1"], "no real root"),
])
def test_cli_baseline_errors_are_one_line_exit_2(model_file, tmp_path, capsys, argv, words):
    out = tmp_path / "v.npy"
    assert main(["simulate", str(model_file), *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("symfall: error:") and err.count("\n") == 1 and words in err
    assert not out.exists()
