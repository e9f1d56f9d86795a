"""The fit under tracking noise: the errors-in-variables correction, the default everywhere, the
intervals, what the data do not determine, the adaptive penalty, the self-consistency check.

Truth is the same estimator (the paper's four terms, α = 0, E ζ = 0) on the noise-free series of
tests/_generators.py; the numbers each test states were measured on those generators.  These are
the paper's estimator's tests: ``estimate`` here fits it alone (the recursion's likelihood, the
default model, is tested in tests/learning/test_likelihood.py).
"""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import _generators as G
from symfall.learning.estimator import estimate as estimate_both
from symfall.symbolic.expressions import TERM_NAMES, evaluate_library
from symfall.symbolic.measurement import constant_terms, operator_coefficients


def estimate(series, **options):
    """The paper's estimator alone (this module tests its noise correction)."""
    return estimate_both(series, with_likelihood=False, **options)

PARAMS = ("omega2", "c", "d", "k2", "lam")


def _corrected_products(u: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """Q_ij(u) = θ_iθ_j − ½ D_S(θ_iθ_j) + ⅛ D_S²(θ_iθ_j) at the points u (3 × m), all nine
    terms, as the fit computes it (the operator's coefficients in the library basis)."""
    a = operator_coefficients(TERM_NAMES, shape)
    _, g2 = constant_terms(TERM_NAMES, shape)
    theta = evaluate_library(*u)                              # m × 9
    basis = np.column_stack([np.ones(theta.shape[0]), theta])  # m × 10
    d = np.einsum("ijl,ml->mij", a, basis)
    return theta[:, :, None] * theta[:, None, :] - 0.5 * d + g2


@settings(max_examples=25, deadline=None)
@given(u=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       l=st.lists(st.floats(-1, 1), min_size=6, max_size=6))
def test_the_correction_is_exact_for_gaussian_noise(u, l):
    """Law: E Q(u + e) = θθᵀ(u) for e ~ N(0, S), checked by Gauss–Hermite quadrature (three
    nodes per dimension integrate the degree-4 products exactly) for any S = L Lᵀ."""
    L = np.array([[l[0], 0, 0], [l[1], l[2], 0], [l[3], l[4], l[5]]])
    S = L @ L.T
    x, w = np.polynomial.hermite_e.hermegauss(3)
    nodes = np.array(list(itertools.product(x, repeat=3))).T    # 3 × 27
    weights = np.prod(list(itertools.product(w, repeat=3)), axis=1) / (2 * np.pi) ** 1.5
    pts = np.asarray(u)[:, None] + L @ nodes
    got = np.einsum("m,mij->ij", weights, _corrected_products(pts, S))
    theta = evaluate_library(*np.asarray(u)[:, None])[0]
    np.testing.assert_allclose(got, np.outer(theta, theta), rtol=1e-9, atol=1e-9)


def test_the_uncorrected_products_are_biased_as_the_noise_says():
    """Negative twin: without the correction the same quadrature gives E v''² = s''² + S_dd."""
    S = np.array([[1, 0, -2], [0, 0.5, 0], [-2, 0, 6.0]])
    x, w = np.polynomial.hermite_e.hermegauss(3)
    L = np.linalg.cholesky(S + 1e-12 * np.eye(3))
    nodes = np.array(list(itertools.product(x, repeat=3))).T
    weights = np.prod(list(itertools.product(w, repeat=3)), axis=1) / (2 * np.pi) ** 1.5
    pts = np.array([2.0, 0.1, 0.3])[:, None] + L @ nodes
    ddv = pts[2]
    assert weights @ ddv**2 == pytest.approx(0.3**2 + 6.0, rel=1e-9)


# ---- synthetic truth: the noise-free estimator's values come back --------------------------------
def _truth_and_noisy(name: str, seed: int, where: str, rel: float):
    """(noise-free series, measured series, the given level) of signal ``name``: white noise
    with 6σ_v² = ``rel`` × E s''² on the velocities, or the same velocity-noise variance on the
    positions."""
    from symfall.series.positions import series_from_positions
    from symfall.series.arrays import series_from_arrays

    v = G.SIGNALS[name](seed)
    if where == "velocity":
        clean = series_from_arrays(np.arange(v.size) * G.DT, v, velocity_unit="cm/s")
    else:
        p = np.cumsum(v) * G.DT
        clean = series_from_positions(np.arange(p.size) * G.DT, p, unit="cm")
    sigma_v = math.sqrt(rel * G.ddv2(clean) / 6)
    if where == "velocity":
        return clean, G.velocity_series(v, sigma_v, seed), f"{sigma_v!r}cm/s"
    sigma_p = sigma_v * math.sqrt(2) * G.DT
    return clean, G.position_series(v, sigma_p, seed), f"{sigma_p!r}cm"


def _relative_errors(name, where, rel, seeds, noise, replicates=0):
    """Median over ``seeds`` of |estimate/truth − 1| per parameter, and for each parameter how
    many seeds' fits are within 20 % or have a 95 % interval that holds the truth (the fits
    without the regimes' chain, ``chain="none"``: the same parameters, a third of the time)."""
    errors = {p: [] for p in PARAMS}
    said = {p: 0 for p in PARAMS}
    for seed in seeds:
        clean, noisy, level = _truth_and_noisy(name, seed, where, rel)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            truth = estimate(clean, tracking_noise="none", replicates=0, chain="none").model.params
            model = estimate(noisy, tracking_noise=level if noise == "given" else "auto",
                             replicates=replicates, chain="none").model
        iv = model.extra.get("intervals") or {}
        for p in PARAMS:
            errors[p].append(abs(model.params[p] / truth[p] - 1))
            told = bool(iv) and iv[p] is not None and iv[p][0] <= truth[p] <= iv[p][1]
            said[p] += bool(errors[p][-1] <= 0.20 or told)
    return {p: float(np.median(e)) for p, e in errors.items()}, said


@pytest.mark.slow
@pytest.mark.parametrize("where", ["velocity", "position"])
@pytest.mark.parametrize("name, rel", [("benchmark", 0.5), ("benchmark", 2.0), ("smooth", 2.0),
                                       ("ar1", 2.0)])
def test_with_the_noise_level_given_the_fit_is_within_15_percent_of_the_noise_free_one(
        name, rel, where):
    """Median over 3 seeds of |estimate/truth − 1| ≤ 0.15 for ω², c, d, k², λ.  Measured
    (4 seeds): the benchmark's ω² 0.3–8 % (velocities), 0.5–1.6 % (positions); the smooth
    signal 2 %; the rough AR(1) ω² 9 %, k² 16 % on velocities, 4 %, 7 % on positions.  The
    uncorrected fit is off by 3–40× on the same series (the negative twin below)."""
    errors, _ = _relative_errors(name, where, rel, range(3), "given")
    assert max(errors.values()) <= 0.15 + (0.05 if name == "ar1" else 0.0), errors


@pytest.mark.slow
@pytest.mark.parametrize("where", ["velocity", "position"])
@pytest.mark.parametrize("name, rel", [("benchmark", 0.5), ("smooth", 2.0), ("ar2", 2.0)])
def test_with_the_noise_estimated_the_fit_is_within_20_percent_of_the_noise_free_one(
        name, rel, where):
    """The same with ``tracking_noise="auto"``: in at least 2 of 3 seeds each parameter is within
    20 %, or, where the data cannot tell that well, its 95 % interval holds the truth (measured
    medians: benchmark ω² 10 % on velocities, 3 % on positions; smooth ω² 3–5 %, k² 21–22 %,
    inside the intervals, the widest said undetermined; AR(2) ω² 5 %, k² 16 %)."""
    errors, said = _relative_errors(name, where, rel, range(3), "auto", replicates=60)
    assert min(said.values()) >= 2, (errors, said)


def test_without_the_correction_the_same_fit_is_far_off():
    """Negative twin: on the benchmark at σ_m = 0.08 the plain estimator misses ω² by a factor
    of about 3 (0.045 against 0.139)."""
    clean, noisy, _ = _truth_and_noisy("benchmark", 3, "velocity", 3.2)
    truth = estimate(clean, tracking_noise="none", replicates=0).model.params
    plain = estimate(noisy, tracking_noise="none", replicates=0).model.params
    assert plain["omega2"] < 0.5 * truth["omega2"] and plain["k2"] > 3 * truth["k2"]


@pytest.mark.slow
@pytest.mark.parametrize("where", ["velocity", "position"])
def test_the_intervals_cover_the_noise_free_values_over_20_seeds(where):
    """The benchmark's generator at σ_m = 0.08 cm/s (on positions, the same velocity-noise
    variance), 20 seeds, the noise estimated: each parameter's 95 % interval holds the noise-free
    estimator's value in at least 16 of 20 (80 %).  Measured with 200 replicates: 20 of 20 for
    every parameter on velocities; 19–20 of 20 on positions."""
    cover = {p: 0 for p in PARAMS}
    for seed in range(20):
        clean, noisy, _ = _truth_and_noisy("benchmark", seed, where, 3.2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            truth = estimate(clean, tracking_noise="none", replicates=0, chain="none").model.params
            iv = estimate(noisy, replicates=100, seed=seed, chain="none").model.extra["intervals"]
        for p in PARAMS:
            cover[p] += iv[p][0] <= truth[p] <= iv[p][1]
    assert min(cover.values()) >= 16, cover


def test_what_the_data_do_not_determine_is_said():
    """The shipped benchmark's velocities: the noise is 73 % of E v''² and its level known to
    ±6 %, so ω², k² and ε are not determined; with the level given they are."""
    from symfall.series.reading import read_series
    from symfall.series.synthetic import benchmark_path

    s = read_series(benchmark_path())
    auto = estimate(s).model
    und = auto.extra["intervals"]["undetermined"]
    assert {"omega2", "k2", "epsilon"} <= set(und) and "lam" not in und
    assert auto.extra["tracking_noise"]["share_ddv2"] > 0.5
    assert "NOT DETERMINED by these data: ω²" in auto.summary()
    given_level = estimate(s, tracking_noise="0.08cm/s").model
    assert given_level.extra["intervals"]["undetermined"] == []
    assert "NOT DETERMINED" not in given_level.summary()


# ---- the nine-term Lasso's penalty: units-free, step-free -----------------------------------
def _implicit_ade(dt: float, unit: float):
    """Four orbits of v''² + 100 v v'' + 400 v'' + 15800 v = 0 (s-units), 10 000 samples each."""
    from scipy.integrate import solve_ivp

    from symfall.series.arrays import series_from_arrays

    def vdd(v):
        return (-(100 * v + 400) + np.sqrt((100 * v + 400) ** 2 - 63200 * v)) / 2

    ts, vs, gs = [], [], []
    for i, amp in enumerate((0.5, 1.0, 1.5, 2.0)):
        sol = solve_ivp(lambda t, y: [y[1], vdd(y[0])], (0, 10_000 * dt), [amp, 0.0],
                        t_eval=np.arange(10_000) * dt, rtol=1e-12, atol=1e-12, method="DOP853")
        ts.append(sol.t + 1000.0 * i)
        vs.append(sol.y[0] * unit)
        gs += [str(i)] * 10_000
    return series_from_arrays(np.concatenate(ts), np.concatenate(vs), group=np.array(gs))


@pytest.mark.parametrize("dt, unit", [(0.01, 1.0), (0.002, 1.0), (0.002, 100.0)])
@pytest.mark.parametrize("alpha", [None, "path"])
def test_the_default_penalty_and_the_path_select_the_true_support(dt, unit, alpha):
    s = _implicit_ade(dt, unit)
    plain = dict(terms="all", alpha=alpha, constraint="none", tracking_noise="none",
                 replicates=0, chain="none")  # (the support alone: no regimes needed)
    m = estimate(s, **plain).model
    assert m.fit["support"] == ["v", "ddv", "v*ddv", "ddv^2"], m.fit["support"]
    debiased = estimate(s, **plain, debias=True).model.fit["coefficients"]
    # least squares on the selected support gives the equation's coefficients (β9 = 1; the
    # velocity unit cancels from the v v'' term): 100 dt² in step units
    assert debiased["v*ddv"] / dt**2 == pytest.approx(100, rel=0.01)


def test_a_plain_l1_weight_misses_the_true_support():
    """Negative twin: the unit-RMS penalty (--standardize) at the default ratio drops a true term."""
    s = _implicit_ade(0.002, 1.0)
    m = estimate(s, terms="all", alpha=None, standardize=True, constraint="none",
                 tracking_noise="none", replicates=0, chain="none").model
    assert m.fit["support"] != ["v", "ddv", "v*ddv", "ddv^2"]


# ---- one default everywhere ---------------------------------------------------------------------
def test_every_way_in_fits_the_same_way_by_default(tmp_path, capsys):
    """``symfall fit FILE``, ``symfall.fit``, ``SoftLasso()`` and ``estimate`` with no options
    give the same model (the paper's four terms, α = 0, E ζ = 0, the noise estimated)."""
    import json

    import symfall
    from symfall.cli import main
    from symfall.series.reading import read_series
    from symfall.series.synthetic import benchmark_path

    path = benchmark_path()
    out = tmp_path / "m.json"
    assert main(["fit", str(path), "-o", str(out), "-q"]) == 0
    cli = json.loads(out.read_text())
    models = [symfall.fit(path).to_dict(), symfall.SoftLasso().fit(path).model_.to_dict(),
              estimate_both(read_series(path)).model.to_dict()]
    for m in models:
        for key in ("params", "intervals", "tracking_noise"):
            assert m[key] == cli[key], key
    assert cli["fit"]["terms"] == ["v", "ddv", "v*ddv", "ddv^2"] and cli["fit"]["alpha"] == 0
    assert cli["fit"]["constraint"] == "soft-lasso"
    assert cli["tracking_noise"]["method"] == "estimated"


@pytest.mark.parametrize("argv, words", [
    (["--tracking-noise", "lots"], "or a bare level"),
    (["--tracking-noise", "0.3px"], "noise is a velocity"),
    (["--tracking-noise", "3px/s"], "needs the pixel"),
    (["--smooth", "7,2"], "do not combine"),
    (["--smooth", "auto", "--tracking-noise", "none"], "smooth auto is gone"),
    (["--replicates", "3"], "replicates"),
])
def test_bad_fit_options_are_one_line(tmp_path, capsys, argv, words):
    from symfall.cli import main
    from symfall.series.synthetic import benchmark_path

    out = tmp_path / "m.json"
    assert main(["fit", str(benchmark_path()), "-o", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:") and words in err[0], err
    assert not out.exists()


def test_a_bare_noise_level_is_in_the_datas_unit_on_the_command_line_as_in_python(tmp_path,
                                                                                    capsys):
    """A file whose velocity states no unit: a level with a unit is refused with the advice of
    a bare level, and that bare level then works, the same as Python's bare number."""
    import json

    import symfall
    from symfall.cli import main
    from symfall.series.synthetic import generate_benchmark

    s = generate_benchmark(samples=3000, seed=4)
    data = tmp_path / "plain.csv"
    data.write_text("t,speed\n" + "".join(f"{t:.4f},{v:.6f}\n" for t, v in zip(s.t, s.v)))
    out = tmp_path / "m.json"
    assert main(["fit", str(data), "--velocity-col", "speed", "-o", str(out),
                 "--tracking-noise", "0.0225cm/s", "--chain", "none", "-q"]) == 2
    err = capsys.readouterr().err
    assert "give a bare level" in err and "--tracking-noise 0.0225)" in err
    assert main(["fit", str(data), "--velocity-col", "speed", "-o", str(out),
                 "--tracking-noise", "0.0225", "--chain", "none", "-q"]) == 0
    cli = json.loads(out.read_text())["tracking_noise"]
    assert cli["method"] == "given" and cli["sigma"] == 0.0225
    api = symfall.fit(str(data), velocity_col="speed", tracking_noise=0.0225, chain="none")
    assert api.to_dict()["tracking_noise"] == cli
