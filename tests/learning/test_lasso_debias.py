"""The nine-term Lasso's numbers, not only its support: the selected model refitted by least
squares on its support by default (``debias``), its coefficients' 95 % intervals, the penalised
ones when asked (``debias=False``), the paper's four-term default unaffected."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.stats import binom

from symfall.errors import SymfallError
from symfall.learning.estimator import estimate
from symfall.learning.options import FitOptions

from test_tracking_noise import _implicit_ade

TRUE_SUPPORT = ["v", "ddv", "v*ddv", "ddv^2"]
FREE = ("v", "ddv", "v*ddv")


def true_coefficients(dt: float) -> dict:
    """v''² + 100 v v'' + 400 v'' + 15800 v = 0 (s-units) in step units, b9 = 1: each term's
    coefficient carries dt to the power of the derivatives it lacks (v'' per step² = dt² v'')."""
    return {"v": 15800 * dt**4, "ddv": 400 * dt**2, "v*ddv": 100 * dt**2, "ddv^2": 1.0}


def nine_term_fit(dt: float, **options):
    """``symfall fit --terms all`` with its defaults (the noise estimated, E Θb = 0), no
    replicates unless given, no regimes (the coefficients are what is checked)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return estimate(_implicit_ade(dt, 1.0), **{"terms": "all", "replicates": 0,
                                                   "chain": "none", **options}).model


def relative_errors(model, dt: float) -> dict:
    truth = true_coefficients(dt)
    return {t: model.fit["coefficients"][t] / truth[t] - 1 for t in FREE}


def test_the_nine_term_default_refits_the_selected_support_to_the_equations_coefficients():
    """Four orbits of the implicit ADE at dt = 0.01 and 0.002 s, ``--terms all`` with every
    default: the true support, and coefficients within 0.15 % and 0.006 % of the equation's
    (measured: −0.107, −0.075, −0.059 % for v, v'', v v'' at 0.01 s; −0.0040, −0.0027, −0.0022 %
    at 0.002 s).  The error is the central differences' truncation, O(dt²) (the orbits' angular
    frequency about 6.3 /s, (ω dt)²/12 = 3e-4 at 0.01 s): it falls 27-fold for the 25-fold
    smaller dt².  The penalised coefficients the default gave before were 39–64 % of these."""
    fits = {dt: nine_term_fit(dt) for dt in (0.01, 0.002)}
    assert all(m.fit["support"] == TRUE_SUPPORT for m in fits.values())
    err = {dt: relative_errors(m, dt) for dt, m in fits.items()}
    assert max(abs(e) for e in err[0.01].values()) < 1.5e-3, err
    assert max(abs(e) for e in err[0.002].values()) < 6e-5, err
    for t in FREE:  # the truncation's dt² law: (0.01/0.002)² = 25
        assert 15 < err[0.01][t] / err[0.002][t] < 40, (t, err)
    assert all(m.fit["debias"] is True for m in fits.values())


def test_debias_false_keeps_the_penalised_shrunken_coefficients():
    """``debias=False`` (``--no-debias``): the same support, the coefficients the penalty leaves,
    40 %, 39 % and 64 % of the equation's for v, v'', v v'' (measured 0.403, 0.387, 0.636)."""
    m = nine_term_fit(0.01, debias=False)
    assert m.fit["support"] == TRUE_SUPPORT and m.fit["debias"] is False
    share = {t: 1 + e for t, e in relative_errors(m, 0.01).items()}
    assert all(0.3 < s < 0.7 for s in share.values()), share
    assert share["v*ddv"] > share["v"] + 0.2  # shrunk by the penalty's weights, unevenly
    assert "debiased" not in m.summary()


def test_the_refitted_coefficients_carry_95_percent_intervals():
    """With replicates, each free term of the support has its interval (the parameters' block
    bootstrap, the least squares refitted on the support in each replicate) around the
    estimate; ``show`` prints them.  At dt = 0.002 s the noise-free orbits fix the coefficients
    to within 0.01 %."""
    m = nine_term_fit(0.002, replicates=40)
    rec = m.extra["estimators"]["paper"]["intervals"]["coefficients"]  # the ADE's
    assert list(rec["terms"]) == ["v", "ddv", "v*ddv"] and rec["replicates"] == 40
    truth = true_coefficients(0.002)
    for t, r in rec["terms"].items():
        lo, hi = r["interval"]
        assert lo <= r["estimate"] == m.fit["coefficients"][t] <= hi and r["se"] > 0
        assert (hi - lo) / truth[t] < 1e-4
    assert rec["failed_share"] == 0.0 and "conditional on the support" in rec["method"]
    assert "95% coefs  v [" in m.summary()
    penalised = nine_term_fit(0.002, replicates=40, debias=False)
    assert "coefficients" not in penalised.extra["estimators"]["paper"]["intervals"]


def test_the_paper_four_term_default_is_not_refitted():
    """α = 0 is least squares already: the four-term default records ``debias`` false and no
    coefficient intervals; a penalised fit refits unless told not to; a bad value is one line."""
    assert FitOptions().checked().debias is False
    assert FitOptions(terms="all").checked().debias is True
    assert FitOptions(terms="all", alpha="path").checked().debias is True
    assert FitOptions(terms="all", alpha=0).checked().debias is False
    assert FitOptions(terms="all", debias=False).checked().debias is False
    with pytest.raises(SymfallError, match="debias must be True, False or None"):
        FitOptions(debias="yes").checked()


def test_no_debias_on_the_command_line(tmp_path, capsys):
    """``--no-debias`` writes the penalised coefficients; ``--debias`` is the default's."""
    import json

    from symfall.cli import main

    s = _implicit_ade(0.01, 1.0)
    data = tmp_path / "ade.csv"
    groups = np.repeat(["0", "1", "2", "3"], 10_000)
    data.write_text("t,v,group\n" + "".join(f"{t!r},{v!r},{g}\n" for t, v, g in
                                             zip(s.t.tolist(), s.v.tolist(), groups)))
    common = ["fit", str(data), "--group", "group", "--terms", "all", "--replicates", "0",
              "--chain", "none", "-q"]
    assert main([*common, "-o", str(tmp_path / "a.json"), "--no-debias"]) == 0
    assert main([*common, "-o", str(tmp_path / "b.json")]) == 0
    capsys.readouterr()
    a, b = (json.loads((tmp_path / f"{x}.json").read_text())["fit"] for x in "ab")
    assert (a["debias"], b["debias"]) == (False, True)
    truth = true_coefficients(0.01)
    assert abs(b["coefficients"]["ddv"] / truth["ddv"] - 1) < 1.5e-3
    assert 0.3 < a["coefficients"]["ddv"] / truth["ddv"] < 0.5


@pytest.mark.slow
def test_the_coefficient_intervals_cover_the_supports_population_least_squares():
    """20 series of 20 000 steps simulated from the moment-matched uniform model (tests'
    _sim_models), fitted with ``--terms all`` (every default, no tracking noise): each debiased
    coefficient's 95 % interval against the population least squares on the same support (that
    support refitted on one run of 2 000 000 steps).  The intervals are conditional on the
    support (which varies: four supports of 7 to 9 terms).  Measured: 135 of 143 intervals
    (94.4 %).  Checked: for each term, its count over the series it was kept in at least the
    binomial 99.5 % bound of calibrated intervals, Bonferroni over the 8 terms; and the mean of
    the series' covered shares at least 0.95 less 3 standard errors of that mean (the series are
    independent, a series' intervals are not)."""
    import symfall
    from _sim_models import make_model
    from symfall.learning.lasso import least_squares_on_support
    from symfall.learning.library import TERM_SETS
    from symfall.series.arrays import series_from_arrays

    model, names = make_model("uniform"), list(TERM_SETS["all"])

    def fit(v, replicates, seed=0):
        s = series_from_arrays(np.arange(v.size) * 0.02, v, sign="keep")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return estimate(s, terms="all", tracking_noise="none", chain="none",
                            replicates=replicates, seed=seed, with_likelihood=False)

    population = fit(symfall.simulate(model, 2_000_000, seed=999, burn_in=2000,
                                      random_init=True), 0)
    kept, covered, shares = {}, {}, []
    for seed in range(20):
        m = fit(symfall.simulate(model, 20_000, seed=seed, burn_in=2000, random_init=True),
                200, seed).model
        b = np.array([m.fit["coefficients"][t] for t in names])
        truth = least_squares_on_support(population.gram, b, names.index("ddv^2"),
                                         population.means)
        hits = []
        for t, r in m.extra["intervals"]["coefficients"]["terms"].items():
            lo, hi = r["interval"]
            hits.append(lo <= truth[names.index(t)] <= hi)
            kept[t], covered[t] = kept.get(t, 0) + 1, covered.get(t, 0) + hits[-1]
        shares.append(np.mean(hits))
    print("covered", covered, "of", kept, "mean share", np.mean(shares))
    for t in kept:
        assert covered[t] >= binom.ppf(0.005 / 8, kept[t], 0.95), (t, covered, kept)
    se = np.std(shares, ddof=1) / math.sqrt(len(shares))
    assert np.mean(shares) >= 0.95 - 3 * se, (np.mean(shares), se)
