"""The L1 fit on the Gram matrix, derived parameters, parts, stationarity, `symfall fit`/`show`."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st
from scipy.signal import lfilter

from symfall.cli import main
from symfall.series.differences import derivatives
from symfall.errors import SymfallError
from symfall.learning.library import TERM_SETS, library_matrix, minimum_samples
from symfall.learning.stationarity import adf_test, drift_test
from symfall.series.parts import otsu_threshold, two_parts
from _fits import fit_series
from symfall.series.arrays import series_from_arrays
from symfall.symbolic.expressions import TERM_NAMES, evaluate_library

SHARED = Path(__file__).resolve().parents[2].parent / "shared"
DROPS = SHARED / "data" / "ball-drops-air"
needs_drops = pytest.mark.skipif(not DROPS.is_dir(), reason="../shared/data/ball-drops-air absent")


def ar2_series(n=4000, seed=0, phi=(1.6, -0.8), mean=25.0, dt=0.01):
    """A stationary AR(2) velocity series around ``mean`` (roots inside the unit circle)."""
    rng = np.random.default_rng(seed)
    x = lfilter([1.0], [1.0, -phi[0], -phi[1]], rng.normal(size=n + 500))[500:]
    return series_from_arrays(np.arange(n) * dt, mean + x)


def raw_columns(series, terms):
    d = derivatives(series)
    cols = dict(zip(TERM_NAMES, [d.v, d.dv, d.ddv, d.v * d.dv, d.v * d.ddv, d.dv * d.ddv,
                                 d.v**2, d.dv**2, d.ddv**2]))
    return np.column_stack([cols[t] for t in terms])


def test_library_matrix_equals_the_casadi_library():
    s = ar2_series(300)
    d = derivatives(s)
    np.testing.assert_allclose(library_matrix(d).T, evaluate_library(d.v, d.dv, d.ddv),
                               rtol=1e-14, atol=0)


@pytest.mark.parametrize("terms", ["paper", "all"])
def test_alpha_zero_equals_an_independent_least_squares_solve(terms):
    s = ar2_series()
    m = fit_series(s, alpha=0, terms=terms)
    names = TERM_SETS[terms]
    theta = raw_columns(s, names)
    free = [j for j, t in enumerate(names) if t != "ddv^2"]
    # β9 = 1 moved to the right-hand side: Θ_free b = −θ_9
    b, *_ = np.linalg.lstsq(theta[:, free], -theta[:, names.index("ddv^2")], rcond=None)
    got = np.array([m.fit["coefficients"][names[j]] for j in free])
    np.testing.assert_allclose(got, b, rtol=1e-7, atol=0)
    assert m.fit["coefficients"]["ddv^2"] == 1.0
    for t in TERM_NAMES:
        if t not in names:
            assert m.fit["coefficients"][t] == 0.0
    r = theta @ np.array([m.fit["coefficients"][t] for t in names])
    assert m.fit["residual"] == pytest.approx(r @ r / (2 * len(r)), rel=1e-9)


def _kkt_violation(theta, b, alpha, free, scale):
    """Largest violation of the lasso optimality conditions, computed from Θ (not from G)."""
    n = theta.shape[0]
    grad = (theta.T @ (theta @ b) / n)[free] / scale[free]  # gradient in the penalized scale
    gam = b[free] * scale[free]
    on = gam != 0
    viol_on = np.abs(grad[on] + alpha * np.sign(gam[on]))
    viol_off = np.clip(np.abs(grad[~on]) - alpha, 0, None)
    return float(max(viol_on.max(initial=0), viol_off.max(initial=0)))


@pytest.mark.parametrize("standardize", [False, True])
@pytest.mark.parametrize("ratio", [1e-4, 1e-2, 0.3])
def test_l1_solution_satisfies_the_lasso_optimality_conditions(standardize, ratio):
    s = ar2_series(3000, seed=3)
    names = TERM_NAMES
    theta = raw_columns(s, names)
    if standardize:
        scale = np.sqrt(np.mean(theta**2, axis=0))
    else:  # the adaptive weights 1/|b̂_j|, b̂ the least-squares fit with b9 = 1
        g = theta.T @ theta
        b_ls = np.r_[-np.linalg.solve(g[:8, :8], g[:8, 8]), 1.0]
        scale = 1.0 / np.abs(b_ls)
        scale[8] = 1.0
    free = np.arange(8)
    g9 = theta.T @ theta[:, 8] / len(theta) / scale / scale[8] * scale[8]
    alpha_max = float(np.max(np.abs(g9[free])))
    m = fit_series(s, alpha=ratio * alpha_max, terms="all", standardize=standardize)
    assert m.fit["alpha_max"] == pytest.approx(alpha_max, rel=1e-9)
    b = np.array([m.fit["coefficients"][t] for t in names])
    viol = _kkt_violation(theta, b, ratio * alpha_max, free, scale)
    # the gradient terms are of size alpha_max; allow 1e-7 of that for the rounding in Θᵀ Θ
    assert viol <= 1e-7 * alpha_max
    assert m.fit["support"] == [t for t in names if b[names.index(t)] != 0]


def test_alpha_at_alpha_max_zeroes_every_free_term_and_is_inadmissible(tmp_path):
    s = ar2_series(500)
    m = fit_series(s, alpha=1e9, terms="paper")
    assert m.fit["support"] == ["ddv^2"]
    assert not m.admissible and "beta6" in m.reason
    assert m.params["omega2"] is None and m.params["vbar"] == pytest.approx(float(np.mean(s.v[1:-1])))


def test_debias_is_least_squares_on_the_selected_support():
    s = ar2_series(3000, seed=5)
    m = fit_series(s, alpha=1e-2 * fit_series(s, alpha=0).fit["alpha_max"], debias=True)
    names = m.fit["support"]
    assert len(names) < 9
    theta = raw_columns(s, names)
    free = [j for j, t in enumerate(names) if t != "ddv^2"]
    b, *_ = np.linalg.lstsq(theta[:, free], -theta[:, names.index("ddv^2")], rcond=None)
    np.testing.assert_allclose([m.fit["coefficients"][names[j]] for j in free], b, rtol=1e-7)


def test_alpha_path_records_every_alpha_and_picks_the_minimum_bic():
    s = ar2_series(2000, seed=7)
    m = fit_series(s, alpha="path")
    path = m.fit["path"]
    assert len(path) == 31 and "BIC" in m.fit["alpha_rule"]
    alphas = [p["alpha"] for p in path]
    assert alphas[0] == pytest.approx(m.fit["alpha_max"]) and np.all(np.diff(alphas) < 0)
    assert path[0]["support"] == ["ddv^2"]
    best = min(range(len(path)), key=lambda i: (path[i]["bic"], -path[i]["alpha"]))
    assert m.fit["alpha"] == path[best]["alpha"]
    assert m.fit["support"] == path[best]["support"]


def test_derived_parameters_follow_the_reformulation():
    s = ar2_series(4000, seed=11)
    m = fit_series(s, alpha=0, terms="paper")
    co = m.fit["coefficients"]
    b9, b6, b3, b1 = co["ddv^2"], co["v*ddv"], -co["ddv"], -co["v"]  # NOTES.md §1
    p = m.params
    d = derivatives(s)
    assert p["vbar"] == pytest.approx(d.v.mean(), rel=1e-12)
    assert p["sigma2"] == pytest.approx(d.v.var(), rel=1e-12)
    assert p["lam"] == pytest.approx(math.sqrt(np.mean(d.dv**2) / np.mean((d.v - d.v.mean())**2)), rel=1e-12)
    assert p["omega2"] == pytest.approx(b6 / (2 * b9), rel=1e-12)
    assert p["c"] == pytest.approx(b3 / b6, rel=1e-12)
    assert 1 - p["d"] == pytest.approx(2 * b1 * b9 / (b3 * b6), rel=1e-10)
    assert p["k2"] == pytest.approx((p["sigma2"] + 2 * p["vbar"] * p["c"] * (1 - p["d"])) / p["sigma2"], rel=1e-10)
    assert p["lam_per_s"] == pytest.approx(p["lam"] / s.dt)
    assert m.admissible == (p["omega2"] > 0 and p["k2"] > 0)


def test_too_few_samples_states_the_true_minimum():
    assert minimum_samples("all") == 11 and minimum_samples("paper") == 6
    assert minimum_samples("all", n_groups=2) == 13
    t = np.arange(10.0)
    s = series_from_arrays(t, np.sin(t) + 2)
    with pytest.raises(SymfallError, match="at least 9 rows, i.e. at least 11 samples"):
        fit_series(s, alpha=0)
    m = fit_series(series_from_arrays(np.arange(11.0), np.sin(np.arange(11.0)) + 2), alpha=0)
    assert m.fit["rows"] == 9


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-50, 50), min_size=2, max_size=25))
@example([0.0, -5e-324])  # neighbours closer than a midpoint can resolve
def test_otsu_threshold_maximises_the_between_part_variance(values):
    v = np.array(values)
    if np.ptp(v) == 0:
        with pytest.raises(SymfallError):
            otsu_threshold(v)
        return
    thr = otsu_threshold(v)
    def between(th):
        lo, hi = v[v <= th], v[v > th]
        w = lo.size / v.size
        return w * (1 - w) * (lo.mean() - hi.mean()) ** 2
    xs = np.unique(v)
    brute = max(between(a) for a in xs[:-1])  # every split "v <= a" between distinct values
    assert between(thr) >= brute - 1e-9 * (1 + brute)


def test_two_parts_of_a_bimodal_sample():
    rng = np.random.default_rng(2)
    v = np.r_[rng.normal(2.0, 0.5, 9000), rng.normal(7.0, 0.5, 1000)]
    p = two_parts(v)
    assert 3.5 < p["threshold"] < 5.5
    assert p["weight"] == pytest.approx(0.9, abs=1e-3)
    # m1 is a mean of 9000 N(2, 0.25) draws: standard error 0.5/sqrt(9000) ≈ 0.005; 5 se
    assert p["m1"] == pytest.approx(2.0, abs=0.027)
    assert p["var2"] == pytest.approx(0.25, rel=0.25)  # se of a variance of 1000: 0.25·sqrt(2/1000)
    q = two_parts(v, threshold=4.0)
    assert q["rule"] == "given" and q["threshold"] == 4.0
    with pytest.raises(SymfallError, match="leaves one part empty"):
        two_parts(v, threshold=100.0)


def test_adf_statistic_matches_a_direct_regression_and_rejects_only_stationary():
    rng = np.random.default_rng(4)
    y = lfilter([1.0], [1.0, -0.5], rng.normal(size=3000))
    r = adf_test(y)
    p = r["lags"]
    ys = (y - y.mean()) / y.std()
    dy = np.diff(ys)
    x = np.column_stack([np.ones(dy.size - p), ys[p:-1]] + [dy[p - i:dy.size - i] for i in range(1, p + 1)])
    c, *_ = np.linalg.lstsq(x, dy[p:], rcond=None)
    e = dy[p:] - x @ c
    se = math.sqrt(e @ e / (len(e) - x.shape[1]) * np.linalg.inv(x.T @ x)[1, 1])
    assert r["statistic"] == pytest.approx(c[1] / se, rel=1e-9)
    assert r["critical_values"]["5%"] == pytest.approx(-2.86154 - 2.8903 / r["nobs"], abs=1e-5)
    assert r["passed"]
    assert not adf_test(np.cumsum(rng.normal(size=3000)))["passed"]


def test_drift_test_sees_a_level_shift_but_not_noise():
    rng = np.random.default_rng(6)
    assert drift_test(rng.normal(size=2000))["passed"]
    assert not drift_test(np.r_[rng.normal(size=1000), 1.0 + rng.normal(size=1000)])["passed"]


def test_stationary_and_transient_series_are_told_apart():
    m = fit_series(ar2_series(5000, seed=9), alpha=0, terms="paper")
    assert m.diagnostics["stationary"] is True
    t = np.arange(3000) * 0.01
    rng = np.random.default_rng(9)
    transient = 30 * (1 - np.exp(-t / 8)) + 0.05 * rng.normal(size=t.size)  # approach to v_terminal
    with pytest.warns(UserWarning, match="does not look stationary"):
        m = fit_series(series_from_arrays(t, transient), alpha=0, terms="paper")
    assert m.diagnostics["stationary"] is False


# --------------------------------------------------------------------------------------------
# The command line
# --------------------------------------------------------------------------------------------
def _csv(tmp_path, series, name="data.csv"):
    p = tmp_path / name
    p.write_text("t,v\n" + "\n".join(f"{a!r},{b!r}" for a, b in zip(series.t.tolist(), series.v.tolist())))
    return p


def test_cli_fit_writes_the_model_and_show_prints_the_paper_form(tmp_path, capsys):
    data = _csv(tmp_path, ar2_series(3000, seed=1))
    out = tmp_path / "m.json"
    rc = main(["fit", str(data), "-o", str(out), "--terms", "paper", "--alpha", "0"])
    assert rc == 0
    obj = json.loads(out.read_text())
    assert obj["schema"] == "symfall.model/1" and obj["admissible"] is True
    assert obj["fit"]["normalization"] == "beta9=1" and set(obj["fit"]["coefficients"]) == set(TERM_NAMES)
    capsys.readouterr()
    assert main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    assert "β9 v''² + β6 v''v − β3 v'' − β1 v = 0" in text
    assert "omega2 =" in text and "stationary yes" in text


def test_cli_inadmissible_fit_writes_the_model_and_exits_3(tmp_path, capsys):
    data = _csv(tmp_path, ar2_series(500))
    out = tmp_path / "m.json"
    rc = main(["fit", str(data), "-o", str(out), "--terms", "paper", "--alpha", "1e12", "-q",
               "--constraint", "none", "--tracking-noise", "none", "--estimator", "paper"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3
    assert err[-1].startswith("symfall: error: the fit is not admissible: beta6")
    obj = json.loads(out.read_text())
    assert obj["admissible"] is False and "beta6" in obj["reason"]
    # the default model, the likelihood's, is admissible on the same file: exit 0, the paper's
    # estimator's failure said beside it
    assert main(["fit", str(data), "-o", str(out), "--terms", "paper", "--alpha", "1e12", "-q",
                 "--constraint", "none", "--tracking-noise", "none"]) == 0
    obj = json.loads(out.read_text())
    assert obj["admissible"] is True and obj["estimator"] == "likelihood"
    assert obj["estimators"]["paper"]["admissible"] is False
    assert "beta6" in obj["estimators"]["paper"]["reason"]


@pytest.mark.parametrize("content", ["", "t,v\n0,1\n1,2\n2,3\n", "t,v\n" + "".join(f"{i},{i % 3}\n" for i in range(8)),
                                     "\x00\x01\x02binary", "t,v\n0,nan\n1,2\n"])
def test_cli_refuses_bad_input_with_one_line_and_writes_nothing(tmp_path, capsys, content):
    data = tmp_path / "bad.csv"
    data.write_text(content)
    out = tmp_path / "m.json"
    rc = main(["fit", str(data), "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("symfall: error: ")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [data]  # no temporary file left either


def test_cli_bad_alpha_is_refused(tmp_path, capsys):
    data = _csv(tmp_path, ar2_series(100))
    assert main(["fit", str(data), "-o", str(tmp_path / "m.json"), "--alpha", "-1"]) == 2
    assert main(["fit", str(data), "-o", str(tmp_path / "m.json"), "--alpha", "lots"]) == 2
    assert not (tmp_path / "m.json").exists()


@needs_drops
def test_real_ball_drops_fit_without_traceback_and_are_not_stationary(tmp_path, capsys):
    for f in sorted(DROPS.glob("*.csv")):
        out = tmp_path / (f.stem + ".json")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rc = main(["fit", str(f), "--time-col", "t_s", "--velocity-col", "velocity_m_per_s",
                       "--group", "drop", "-o", str(out), "-q"])
        assert rc in (0, 3), f.name
        obj = json.loads(out.read_text())
        assert obj["diagnostics"]["stationary"] is False, f.name
        assert obj["data"]["sign"] == "flipped" and obj["data"]["resampled"] is True
        assert obj["data"]["groups"] == ["1", "2"]
        assert obj["data"]["units"] == {"time": "s", "velocity": "m/s"}
    capsys.readouterr()
    assert main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    assert "stationary NO" in text and "m/s" in text


@needs_drops
def test_real_ball_drops_directory_other_files_are_refused_with_one_line(tmp_path, capsys):
    others = sorted(f for f in DROPS.iterdir() if f.is_file() and f.suffix != ".csv")
    assert others  # LICENSE, README.md, balls.txt
    for f in others:
        out = tmp_path / "m.json"
        rc = main(["fit", str(f), "--time-col", "t_s", "--velocity-col", "velocity_m_per_s",
                   "--group", "drop", "-o", str(out), "-q"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2, f.name
        assert len(err) == 1 and err[0].startswith("symfall: error: "), f.name
        assert not out.exists()


def test_show_prints_the_unit_the_units_comment_declares(tmp_path, capsys):
    from symfall.series.synthetic import benchmark_path

    out = tmp_path / "m.json"
    assert main(["fit", str(benchmark_path()), "-o", str(out), "--terms", "paper", "--alpha", "0",
                 "-q"]) == 0
    assert json.loads(out.read_text())["data"]["units"]["velocity"] == "cm/s"
    capsys.readouterr()
    assert main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    assert "v̄ = " in text and "cm/s" in text.split("v̄ = ", 1)[1].split(",", 1)[0]


def test_chain_none_fits_the_same_numbers_without_the_regimes(tmp_path, capsys):
    """--chain none: the same parameters, intervals and parts as the default fit, no regimes'
    chain and no dwell laws (parts.chain_error says why), and what needs the chain refuses in one
    line naming the option."""
    from symfall.learning.estimator import estimate
    from symfall.learning.options import NOT_ESTIMATED
    from symfall.model import load_model
    from symfall.report.bursts import burst_models
    from symfall.series.reading import read_series
    from symfall.series.synthetic import benchmark_path

    series = read_series(benchmark_path())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        full = estimate(series, replicates=30).model
        bare = estimate(series, replicates=30, chain="none").model
    assert bare.params == full.params and bare.extra["intervals"] == full.extra["intervals"]
    assert "chain" in full.parts and "dwell" in full.parts
    assert "chain" not in bare.parts and "dwell" not in bare.parts
    assert bare.parts["chain_error"] == NOT_ESTIMATED
    assert {k: v for k, v in bare.parts.items() if k != "chain_error"} == \
        {k: v for k, v in full.parts.items() if k not in ("chain", "dwell")}
    with pytest.raises(SymfallError, match="--chain none"):
        burst_models(bare, {"mm-uniform": bare})
    out = tmp_path / "bare.json"
    assert main(["fit", str(benchmark_path()), "--chain", "none", "--replicates", "0", "-o",
                 str(out), "-q"]) == 0
    assert load_model(out).fit["options"]["chain"] == "none"
    capsys.readouterr()
    before = out.read_bytes()
    for noise in ("markov", "semi-markov"):
        assert main(["match", "--model", str(out), "--family", "uniform", "--drive",
                     noise]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("symfall: error:"), err
        assert "--chain" in err[0], err
    assert out.read_bytes() == before  # the model file is left as it was
