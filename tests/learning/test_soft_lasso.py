"""The soft-Lasso constraint E ζ = 0 (m·b = 0), its diagnostics, and the refit on the paper's terms."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from scipy.signal import lfilter

from symfall.cli import main
from symfall.errors import SymfallError
from symfall.learning.estimator import TERM_SETS
from _fits import fit_series
from symfall.model import Model
from symfall.series.differences import derivatives
from symfall.series.arrays import series_from_arrays
from symfall.series.reading import read_series
from symfall.series.synthetic import benchmark_path
from symfall.symbolic.expressions import TERM_NAMES

PAPER = ("v", "ddv", "v*ddv", "ddv^2")


def ar2_series(n=4000, seed=0, phi=(1.6, -0.8), mean=25.0, dt=0.01):
    rng = np.random.default_rng(seed)
    x = lfilter([1.0], [1.0, -phi[0], -phi[1]], rng.normal(size=n + 500))[500:]
    return series_from_arrays(np.arange(n) * dt, mean + x)


def columns(series, terms):
    """Θ (rows × terms) computed here from the differences, not by the library module."""
    d = derivatives(series)
    cols = dict(zip(TERM_NAMES, [d.v, d.dv, d.ddv, d.v * d.dv, d.v * d.ddv, d.dv * d.ddv,
                                 d.v**2, d.dv**2, d.ddv**2]))
    return np.column_stack([cols[t] for t in terms])


def coef(model, terms):
    return np.array([model.fit["coefficients"][t] for t in terms])


def kkt_solve(theta, fixed):
    """min ‖Θb‖² s.t. b_fixed = 1 and mean(Θb) = 0, by numpy's solve of the KKT system."""
    n, k = theta.shape
    g, m = theta.T @ theta / n, theta.mean(axis=0)
    free = [j for j in range(k) if j != fixed]
    kkt = np.zeros((k, k))
    kkt[:-1, :-1] = g[np.ix_(free, free)]
    kkt[:-1, -1] = kkt[-1, :-1] = m[free]
    sol = np.linalg.solve(kkt, np.r_[-g[free, fixed], -m[fixed]])
    b = np.ones(k)
    b[free] = sol[:-1]
    return b


@pytest.fixture(scope="module")
def benchmark():
    return read_series(benchmark_path())


@pytest.mark.parametrize("terms", ["paper", "all"])
@pytest.mark.parametrize("alpha", [0.0, None])
def test_the_constrained_fit_has_a_zero_sample_mean_of_theta_b(terms, alpha):
    s = ar2_series(seed=2)
    names = TERM_SETS[terms]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the nine-term fit's refit warning
        m = fit_series(s, alpha=alpha, terms=terms, constraint="soft-lasso")
    assert m.fit["constraint"] == "soft-lasso"
    theta = columns(s, names)
    b = coef(m, names)
    residual = theta @ b
    scale = float(np.mean(np.abs(theta) @ np.abs(b)))  # the size of the terms that cancel
    assert abs(residual.mean()) <= 1e-10 * scale
    # and the unconstrained fit does not have it (else this test could not fail)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = fit_series(s, alpha=alpha, terms=terms)
    assert abs((theta @ coef(free, names)).mean()) > 1e-6 * scale


@pytest.mark.parametrize("terms", ["paper", "all"])
def test_at_alpha_zero_the_constrained_fit_is_the_equality_constrained_least_squares(terms):
    s = ar2_series(seed=3)
    names = TERM_SETS[terms]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = fit_series(s, alpha=0, terms=terms, constraint="soft-lasso")
    want = kkt_solve(columns(s, names), names.index("ddv^2"))
    np.testing.assert_allclose(coef(m, names), want, rtol=1e-10, atol=0)
    assert m.diagnostics["polished"] is True


def test_the_benchmark_constrained_fit_at_default_alpha_keeps_e_theta_b_zero(benchmark):
    from symfall import fit

    with pytest.warns(UserWarning, match="outside the paper's four terms"):
        m = fit(benchmark_path(), terms="all", tracking_noise="none", replicates=0,
                estimator="paper")
    with pytest.warns(UserWarning, match="outside the paper's four terms"):
        plain = fit_series(benchmark, constraint="soft-lasso", estimator="paper",
                           debias=True).to_dict()  # the default refit
    got = {k: v for k, v in m.to_dict().items() if k not in ("estimator", "estimators")}
    assert got == {**plain, "fit": {**plain["fit"], "options": got["fit"]["options"]}}
    assert m.fit["alpha"] > 0 and m.diagnostics["polished"] is True
    ratio = fit_series(benchmark, terms="paper", alpha=0, constraint="soft-lasso").fit["alpha_max"]
    m = fit_series(benchmark, terms="paper", alpha=1e-3 * ratio, constraint="soft-lasso")
    assert m.fit["alpha"] > 0 and m.admissible
    theta = columns(benchmark, PAPER)
    b = coef(m, PAPER)
    assert abs((theta @ b).mean()) <= 1e-10 * float(np.mean(np.abs(theta) @ np.abs(b)))
    assert abs(m.diagnostics["soft_lasso"]["E_zeta_over_sd_zeta"]) < 1e-9


@pytest.mark.parametrize("constraint", ["none", "soft-lasso"])
@pytest.mark.parametrize("seed", [4, 5])
def test_soft_lasso_diagnostics_satisfy_the_completed_square_identity(constraint, seed):
    """E ξ² − E η² − 2v̄c(1−d) = E ζ − 2(v̄ − c) E x (docs/paper.md §2, without E v'' = 0)."""
    s = ar2_series(seed=seed)
    m = fit_series(s, alpha=0, terms="paper", constraint=constraint)
    sl, p = m.diagnostics["soft_lasso"], m.params
    d = derivatives(s)
    b = coef(m, PAPER)
    zeta = columns(s, PAPER) @ b / (b[3] * p["omega2"] ** 2)
    assert sl["E_zeta_over_sd_zeta"] == pytest.approx(zeta.mean() / zeta.std(), rel=1e-8, abs=1e-12)
    assert sl["k2_formula"] == p["k2"] and sl["coefficients_from"] == "fit"
    x = d.ddv / p["omega2"]
    lhs = (sl["xi2_over_eta2_measured"] - 1) * p["sigma2"] - 2 * p["vbar"] * p["c"] * (1 - p["d"])
    rhs = zeta.mean() - 2 * (p["vbar"] - p["c"]) * x.mean()
    assert lhs == pytest.approx(rhs, abs=1e-8 * float(np.mean(zeta**2)) ** 0.5)
    if constraint == "soft-lasso":  # E ζ = 0: the measured ratio is k² up to the E v'' term
        gap = (sl["xi2_over_eta2_measured"] - sl["k2_formula"]) * p["sigma2"]
        assert gap == pytest.approx(-2 * (p["vbar"] - p["c"]) * x.mean(), abs=1e-8)


def test_an_unknown_constraint_is_refused_with_one_line():
    s = ar2_series(500)
    with pytest.raises(SymfallError, match="unknown constraint 'exact'; choose one of none, soft-lasso"):
        fit_series(s, alpha=0, terms="paper", constraint="exact")


def test_the_nine_term_fit_that_keeps_v2_derives_the_paper_refit_parameters(benchmark):
    with pytest.warns(UserWarning, match="keeps .*v\\^2.* outside the paper's four terms"):
        nine = fit_series(benchmark)
    assert nine.fit["coefficients"]["v^2"] != 0.0
    four = fit_series(benchmark, alpha=0, terms="paper")
    for k in ("omega2", "c", "d", "k2"):  # the same least squares, solved by another route
        assert nine.params[k] == pytest.approx(four.params[k], rel=1e-12), k
    assert nine.params["betas"] == pytest.approx(four.params["betas"], rel=1e-12)
    assert nine.admissible == four.admissible
    refit = nine.diagnostics["paper_refit"]
    assert "v^2" in refit["extra_terms"] and not set(refit["extra_terms"]) & set(PAPER)
    assert refit["coefficients"] == pytest.approx(four.fit["coefficients"], rel=1e-12)
    r4, r = four.fit["residual"], nine.fit["residual"]
    assert refit["extra_share_of_residual"] == pytest.approx((r4 - r) / r4, rel=1e-9)
    assert nine.diagnostics["soft_lasso"]["coefficients_from"] == "paper_refit"
    # the coefficients stay the nine-term fit's, and the summary prints the warning
    assert nine.fit["coefficients"] != four.fit["coefficients"]
    text = nine.summary()
    assert "warning    the nine-term fit keeps" in text and "soft Lasso E ζ/sd ζ" in text


def test_the_refit_uses_the_constraint_and_the_intervals_follow_it(benchmark):
    from symfall.learning.estimator import estimate as core

    with pytest.warns(UserWarning, match="outside the paper's four terms"):
        r = core(benchmark, terms="all", alpha=None, tracking_noise="none", replicates=50,
                 with_likelihood=False)
    four = fit_series(benchmark, alpha=0, terms="paper", constraint="soft-lasso")
    assert r.model.params["k2"] == pytest.approx(four.params["k2"], rel=1e-9)
    iv = r.model.extra["intervals"]
    assert "E zeta = 0" in iv["method"] and "four-term" in iv["method"]
    assert iv["omega2"][0] < r.model.params["omega2"] < iv["omega2"][1]
    np.testing.assert_allclose(r.means, columns(benchmark, TERM_SETS["all"]).mean(axis=0),
                               rtol=1e-12)


def test_model_files_without_a_constraint_read_and_a_bad_one_is_refused(tmp_path, capsys):
    m = fit_series(ar2_series(seed=7), alpha=0, terms="paper")
    d = m.to_dict()
    del d["fit"]["constraint"], d["diagnostics"]["soft_lasso"]
    assert Model.from_dict(d).fit.get("constraint", "none") == "none"
    d["fit"]["constraint"] = "hard"
    with pytest.raises(SymfallError, match="fit.constraint 'hard' is not one of none, soft-lasso"):
        Model.from_dict(d)
    d["fit"]["constraint"] = "soft-lasso"
    d["diagnostics"]["paper_refit"] = 3
    with pytest.raises(SymfallError, match="'diagnostics.paper_refit' is not an object"):
        Model.from_dict(d)


def test_cli_fit_constraint_is_recorded_and_shown(tmp_path, capsys):
    s = ar2_series(3000, seed=1)
    data = tmp_path / "data.csv"
    data.write_text("t,v\n" + "\n".join(f"{a!r},{b!r}" for a, b in zip(s.t.tolist(), s.v.tolist())))
    out = tmp_path / "m.json"
    assert main(["fit", str(data), "-o", str(out), "--terms", "paper", "--alpha", "0",
                 "--constraint", "soft-lasso"]) == 0
    text = capsys.readouterr().out
    assert "constraint soft-lasso" in text and "soft Lasso E ζ/sd ζ = " in text
    obj = json.loads(out.read_text())
    assert obj["fit"]["constraint"] == "soft-lasso"
    assert abs(obj["diagnostics"]["soft_lasso"]["E_zeta_over_sd_zeta"]) < 1e-9
