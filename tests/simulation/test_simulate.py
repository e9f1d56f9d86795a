"""Tests of the soft-Lasso simulator (symfall.simulate, symfall.simulation.kernel, symfall simulate)."""

from __future__ import annotations

import copy
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from _sim_models import make_model  # noqa: E402

from symfall import compiling as build  # noqa: E402
from symfall.simulation import kernel as ckernel  # noqa: E402
from symfall import symbolic as sym  # noqa: E402
from symfall.cli import main  # noqa: E402
from symfall.errors import SymfallError  # noqa: E402
from symfall.patterns.fused import simulate  # noqa: E402
from symfall.simulation.setup import setup_from_model  # noqa: E402
from symfall.simulation.streams import trajectory_generators  # noqa: E402

FAMILIES = ("uniform", "wigner", "triangular")
DISCS = ("paper", "consistent")


@pytest.fixture(scope="module")
def models():
    return {(f, d): make_model(f, d) for f in FAMILIES for d in DISCS}


def _c_available() -> bool:
    try:
        ckernel.load_kernel()
        return True
    except build.CompilerUnavailable:
        return False


needs_cc = pytest.mark.skipif(not _c_available(), reason="no working C compiler")


# ---- the stream contract, a private reference --------------------------------------------
def _reference_sample(mixture: dict, n: int, rng: np.random.Generator) -> np.ndarray:
    """The stream contract of Superposition.sample, typed from its specification."""
    u = rng.random((n, 3))
    out = np.empty(n)
    for i in range(n):
        c = mixture["components"][0 if u[i, 0] < mixture["weight"] else 1]
        a, b, u1, u2 = c["a"], c["b"], u[i, 1], u[i, 2]
        if mixture["family"] == "uniform":
            out[i] = a + (b - a) * u1
        elif mixture["family"] == "triangular":
            mode = c["mode"]
            if u1 < (mode - a) / (b - a):
                out[i] = a + math.sqrt(u1 * (b - a) * (mode - a))
            else:
                out[i] = b - math.sqrt((1 - u1) * (b - a) * (b - mode))
        else:
            out[i] = 0.5 * (a + b) + 0.5 * (b - a) * math.sqrt(u1) * math.cos(2 * math.pi * u2)
    return out


def _reference_trajectory(model: dict, steps: int, seed: int, j: int = 0) -> np.ndarray:
    """The recursion typed from the module doc: trajectory j, v0 = v1 = v̄, no burn-in."""
    setup = setup_from_model(model)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(j,))))
    eta = _reference_sample(model["mixture"], steps, rng) - model["mixture"]["mean"]
    phi1, phi2, psi, mu = setup.coefficients
    vp = vn = model["mixture"]["mean"]
    out = []
    for e in eta:
        vp, vn = vn, mu + phi1 * vn + phi2 * vp + psi * e
        out.append(vn)
    return np.array(out)


@pytest.mark.parametrize("family", FAMILIES)
def test_distributions_sampler_follows_the_stream_contract(models, family):
    from symfall.mixtures.superposition import superposition_from_dict

    mix = models[(family, "paper")]["mixture"]
    a = superposition_from_dict(mix).sample(2000, np.random.default_rng(5))
    b = _reference_sample(mix, 2000, np.random.default_rng(5))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)


@needs_cc
@pytest.mark.parametrize("family", FAMILIES)
def test_c_backend_reproduces_the_reference_recursion(models, family):
    m = models[(family, "paper")]
    ref = _reference_trajectory(m, 3000, seed=11, j=0)
    got = simulate(m, steps=3000, seed=11, backend="c")
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9)


@needs_cc
@pytest.mark.parametrize("seed", [0, 1, 12345, 2**32, 2**40 + 7, 2**64 - 1])
def test_c_seed_sequence_matches_numpy(models, seed):
    """C's SeedSequence + PCG64 seeding equals numpy's: the seeded and the state-fed runs agree."""
    setup = setup_from_model(models[("uniform", "paper")])
    kernel = ckernel.load_kernel()
    args = dict(random_init=False, v0=setup.vbar, v1=setup.vbar, burn_in=0, steps=50,
                trajectories=3)
    fed = kernel.run(setup.discretisation, setup.params, setup.family, setup.mixture_vector,
                     states=ckernel.states_of(trajectory_generators(seed, 3)), **args)
    seeded = kernel.run(setup.discretisation, setup.params, setup.family, setup.mixture_vector,
                        seed=seed, **args)
    np.testing.assert_array_equal(fed, seeded)


@needs_cc
def test_generated_coefficients_equal_casadi_vm(models):
    kernel = ckernel.load_kernel()
    for (family, disc), m in models.items():
        setup = setup_from_model(m)
        vm = [float(c) for c in sym.ar2_coefficients_function(disc)(*setup.params)]
        np.testing.assert_allclose(kernel.coefficients(disc, setup.params), vm, rtol=1e-15)


def test_affine_step_is_the_solved_recursion():
    """step_function_affine(…, ar2 coefficients) equals symbolic.step_function on random points."""
    rng = np.random.default_rng(0)
    step = ckernel.step_function_affine()
    for disc in DISCS:
        full = sym.step_function(disc)
        coef = sym.ar2_coefficients_function(disc)
        for _ in range(50):
            vp, vn, eta = rng.normal(3, 2, 3)
            p = (rng.uniform(0.01, 1), rng.uniform(0.01, 0.5), rng.uniform(0, 0.5),
                 rng.uniform(1, 5), rng.uniform(0.5, 2))
            want = float(full(vp, vn, eta, *p))
            got = float(step(vp, vn, eta, *[float(c) for c in coef(*p)]))
            assert got == pytest.approx(want, rel=1e-12, abs=1e-12)


# ---- backends agree -------------------------------------------------------------------------
@needs_cc
@pytest.mark.parametrize("disc", DISCS)
@pytest.mark.parametrize("family", FAMILIES)
def test_backends_agree_for_one_seed(models, family, disc):
    m = models[(family, disc)]
    kw = dict(steps=2500, seed=2024, trajectories=2, burn_in=100, random_init=True)
    runs = {b: simulate(m, backend=b, **kw) for b in ("python", "casadi", "c")}
    assert runs["c"].shape == (2, 2500)
    for b in ("python", "casadi"):
        np.testing.assert_allclose(runs[b], runs["c"], rtol=0, atol=1e-9)
    if family != "wigner":  # only correctly rounded operations: the same bits
        np.testing.assert_array_equal(runs["python"], runs["c"])


@needs_cc
def test_trajectory_streams_do_not_depend_on_m(models):
    m = models[("triangular", "paper")]
    four = simulate(m, steps=400, seed=9, trajectories=4)
    for j in range(4):
        np.testing.assert_array_equal(four[j], simulate(m, steps=400, seed=9,
                                                        trajectories=j + 1)[j])
    np.testing.assert_array_equal(four[0], simulate(m, steps=400, seed=9))
    assert not np.array_equal(four[0], four[1])


@needs_cc
def test_threads_do_not_change_the_result(models):
    setup = setup_from_model(models[("wigner", "paper")])
    kernel = ckernel.load_kernel()
    gens = trajectory_generators(3, 5)
    runs = [kernel.run(setup.discretisation, setup.params, setup.family, setup.mixture_vector,
                       random_init=True, v0=0, v1=0, burn_in=7, steps=300,
                       states=ckernel.states_of(gens), trajectories=5, nthreads=t)
            for t in (1, 2, 3)]
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])


@pytest.mark.parametrize("backend", ["python", "casadi"] + (["c"] if _c_available() else []))
def test_burn_in_drops_the_first_steps(models, backend):
    m = models[("uniform", "consistent")]
    full = simulate(m, steps=5000, seed=4, backend=backend)
    part = simulate(m, steps=5000 - 4321, seed=4, backend=backend, burn_in=4321)
    np.testing.assert_array_equal(part, full[4321:])


def test_same_seed_same_numbers_and_generator_seed(models):
    m = models[("uniform", "paper")]
    a = simulate(m, steps=300, seed=np.random.default_rng(8), backend="python")
    b = simulate(m, steps=300, seed=np.random.default_rng(8), backend="python")
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(simulate(m, steps=300, seed=1, backend="python"),
                              simulate(m, steps=300, seed=2, backend="python"))


def test_initial_values_are_used(models):
    m = models[("uniform", "paper")]
    s = setup_from_model(m)
    v = simulate(m, steps=2, seed=0, backend="python", v0=1.0, v1=5.0)
    rng = trajectory_generators(0, 1)[0]
    eta = _reference_sample(m["mixture"], 2, rng) - s.vbar
    phi1, phi2, psi, mu = s.coefficients
    v2 = mu + phi1 * 5.0 + phi2 * 1.0 + psi * eta[0]
    assert v[0] == pytest.approx(v2, rel=1e-14)
    assert v[1] == pytest.approx(mu + phi1 * v2 + phi2 * 5.0 + psi * eta[1], rel=1e-14)


# ---- the statistics of a long run -----------------------------------------------------------
def _ar2_autocorrelation_sum(phi1: float, phi2: float) -> float:
    """Σ_{h=−∞}^{∞} ρ(h) of the AR(2) = (long-run variance)/γ(0), from its known autocovariances:
    ρ(1) = φ1/(1 − φ2), ρ(h) = φ1 ρ(h−1) + φ2 ρ(h−2); summed until it is negligible."""
    rho = [1.0, phi1 / (1 - phi2)]
    while len(rho) < 200000 and abs(rho[-1]) + abs(rho[-2]) > 1e-14:
        rho.append(phi1 * rho[-1] + phi2 * rho[-2])
    return 1.0 + 2.0 * sum(rho[1:])


def _batch_se(x: np.ndarray, stat, batches: int = 100) -> float:
    """Standard error of a statistic by batch means: B non-overlapping batches, each much longer
    than the correlation time (here ~1/(1 − ρ) ≈ 30–70 steps against 2000 a batch), are nearly
    independent, so SE = sd(batch values)/sqrt(B)."""
    vals = np.array([stat(b) for b in np.array_split(x, batches)])
    return float(vals.std(ddof=1) / math.sqrt(batches))


def _check_statistics(m: dict, v: np.ndarray) -> None:
    setup = setup_from_model(m)
    phi1, phi2, _, _ = setup.coefficients
    mean, var = m["mixture"]["mean"], m["mixture"]["variance"]
    n = v.size
    # mean: Var(sample mean) = γ(0) Σρ(h) / N with the AR(2)'s exact autocorrelations
    se_mean = math.sqrt(var * _ar2_autocorrelation_sum(phi1, phi2) / n)
    assert abs(v.mean() - mean) < 5 * se_mean, (v.mean(), mean, se_mean)

    def variance(x):
        return float(np.mean((x - mean) ** 2))

    def lag1(x):
        d = x - mean
        return float(np.mean(d[1:] * d[:-1]) / np.mean(d * d))

    se_var = _batch_se(v, variance)
    assert abs(variance(v) - var) < 5 * se_var, (variance(v), var, se_var)
    a = (1 - setup.omega2 - setup.eps * setup.lam if setup.discretisation == "paper"
         else 1 - setup.omega2 / 2 - setup.eps * setup.lam)
    se_r = _batch_se(v, lag1)
    assert abs(lag1(v) - a) < 5 * se_r, (lag1(v), a, se_r)


@pytest.mark.parametrize("disc", DISCS)
@pytest.mark.parametrize("family", FAMILIES)
def test_long_run_has_the_mixture_moments_and_lag1_correlation(models, family, disc):
    m = models[(family, disc)]
    backend = "c" if _c_available() else "casadi"
    v = simulate(m, steps=200_000, seed=31, backend=backend)
    _check_statistics(m, v)


@needs_cc
@pytest.mark.parametrize("init", [dict(), dict(v0=0.0, v1=10.0), dict(v0=8.0, v1=-3.0),
                                  dict(random_init=True)])
def test_different_initial_values_give_the_same_statistics(models, init):
    m = models[("triangular", "paper")]
    v = simulate(m, steps=200_000, seed=77, backend="c", **init)
    _check_statistics(m, v)


# ---- bad input -------------------------------------------------------------------------------
def _without_mixture(m):
    d = copy.deepcopy(m)
    del d["mixture"]
    return d


def _with(m, path, value):
    d = copy.deepcopy(m)
    obj = d
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value
    return d


@pytest.mark.parametrize("mutate, words", [
    (_without_mixture, "no mixture"),
    (lambda m: _with(m, ("mixture", "epsilon", "selected"), None), "no admissible"),
    (lambda m: _with(m, ("mixture", "epsilon", "selected"), -0.1), "inadmissible"),
    (lambda m: _with(m, ("mixture", "epsilon", "selected"), 25.0), "inadmissible"),
    (lambda m: _with(m, ("mixture", "epsilon", "selected"), 0.5), "does not solve"),
    (lambda m: _with(m, ("params", "omega2"), float("nan")), "finite"),
    (lambda m: _with(m, ("params", "lam"), float("inf")), "finite"),
    (lambda m: _with(m, ("mixture", "k2"), -1.0), "k2"),
    (lambda m: _with(m, ("mixture", "family"), "gaussian"), "family"),
    (lambda m: _with(m, ("mixture", "components"), [{"a": 1, "b": 0}, {"a": 2, "b": 3}]), "a < b"),
])
def test_bad_models_are_refused(models, mutate, words):
    with pytest.raises(SymfallError, match=words):
        simulate(mutate(models[("uniform", "paper")]), steps=10, seed=0, backend="python")


@pytest.mark.parametrize("kw, words", [
    (dict(steps=0), "N must be >= 1"), (dict(steps=2.5), "integer"),
    (dict(steps=10, backend="fortran"), "unknown backend"),
    (dict(steps=10, burn_in=-1), "burn-in"), (dict(steps=10, trajectories=0), "trajectories"),
    (dict(steps=10, v0=float("nan")), "v0"), (dict(steps=10, v0=1.0, random_init=True), "either"),
    (dict(steps=10, seed=-3), "seed"), (dict(steps=10, discretisation="euler"), "discretisation"),
])
def test_bad_arguments_are_refused(models, kw, words):
    with pytest.raises(SymfallError, match=words):
        simulate(models[("uniform", "paper")], **kw)


def test_consistent_discretisation_override_solves_epsilon_again(models):
    m = models[("uniform", "paper")]
    s = setup_from_model(m, "consistent")
    assert s.discretisation == "consistent"
    assert s.eps == pytest.approx(setup_from_model(models[("uniform", "consistent")]).eps)


# ---- the C build: cache and fallback ---------------------------------------------------------
@needs_cc
def test_kernel_is_compiled_once_and_cached_atomically(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    ckernel._load.cache_clear()
    try:
        first = ckernel.load_kernel()
        assert first.info.compiled
        ckernel._load.cache_clear()
        second = ckernel.load_kernel()
        assert not second.info.compiled and second.info.path == first.info.path
        files = sorted(os.listdir(tmp_path / "symfall"))
        lib = Path(first.info.path).name
        record = lib.rsplit("-", 1)[0] + ".json"  # the entry's record (its hash, cc, flags)
        assert files == sorted([lib, record])  # no temporary left behind
    finally:
        ckernel._load.cache_clear()


def test_no_compiler_falls_back_to_casadi_with_a_warning(models, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    ckernel._load.cache_clear()
    try:
        m = models[("uniform", "paper")]
        with pytest.warns(UserWarning, match="casadi"):
            v = simulate(m, steps=200, seed=1, backend="c")
        np.testing.assert_array_equal(v, simulate(m, steps=200, seed=1, backend="casadi"))
    finally:
        ckernel._load.cache_clear()


# ---- the command line ----------------------------------------------------------------------
@pytest.fixture()
def model_file(tmp_path, models):
    p = tmp_path / "model.json"
    p.write_text(json.dumps(models[("triangular", "paper")]))
    return p


def test_cli_prints_one_velocity_per_line(model_file, models, capsys):
    assert main(["simulate", str(model_file), "--steps", "50", "--seed", "3",
                 "--backend", "python"]) == 0
    lines = capsys.readouterr().out.splitlines()
    want = simulate(models[("triangular", "paper")], steps=50, seed=3, backend="python")
    assert lines == ["%.17g" % x for x in want]
    assert np.array_equal(np.array([float(s) for s in lines]), want)  # %.17g round-trips


def test_cli_writes_npy_and_csv(model_file, models, tmp_path, capsys):
    m = models[("triangular", "paper")]
    npy, csv = tmp_path / "v.npy", tmp_path / "v.csv"
    assert main(["simulate", str(model_file), "--steps", "40", "--seed", "5", "-m", "3",
                 "--burn-in", "10", "-o", str(npy)]) == 0
    want = simulate(m, steps=40, seed=5, trajectories=3, burn_in=10)
    np.testing.assert_array_equal(np.load(npy), want)
    assert main(["simulate", str(model_file), "--steps", "40", "--seed", "5", "-o", str(csv),
                 "--v0", "1", "--v1", "2"]) == 0
    lines = csv.read_text().splitlines()
    assert lines[0] == "step,v" and len(lines) == 41
    got = np.array([float(line.split(",")[1]) for line in lines[1:]])
    np.testing.assert_array_equal(got, simulate(m, steps=40, seed=5, v0=1, v1=2))


@pytest.mark.parametrize("argv, words", [
    (["--steps", "0"], "N must be >= 1"),
    (["--steps", "10", "--backend", "java"], "invalid choice"),
    (["--steps", "10", "-o", "OUT.txt"], "extension"),
    (["--steps", "10", "--v0", "1", "--random-init"], "either"),
    (["--steps", "10", "--param", "g=1"], "baseline"),
])
def test_cli_bad_input_is_one_line_exit_2(model_file, tmp_path, capsys, argv, words):
    argv = [a.replace("OUT", str(tmp_path / "out")) for a in argv]
    assert main(["simulate", str(model_file), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("symfall: error:") and err.count("\n") == 1 and words in err
    assert not (tmp_path / "out.txt").exists()


def test_cli_model_without_mixture_exit_2_and_no_output(tmp_path, models, capsys):
    p = tmp_path / "m.json"
    p.write_text(json.dumps(_without_mixture(models[("uniform", "paper")])))
    out = tmp_path / "v.npy"
    assert main(["simulate", str(p), "--steps", "10", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no mixture" in err and err.count("\n") == 1
    assert not out.exists() and os.listdir(tmp_path) == ["m.json"]
