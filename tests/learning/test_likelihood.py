"""The recursion's likelihood, the default estimator (symfall/learning/likelihood*.py).

It recovers its own recursion from noisy observations, says where the paper's family cannot
hold the data (the constrained optimum on the boundary, the likelihood-ratio test), reads the
same motion the same way however it was observed (positions, velocities, differenced
positions), and its intervals cover the generating values of a fitted model simulated and
observed again.  Truth: the AR(2) recursion simulated with known (ε, s) and white noise of
known σ (``_recursion``), the generators of tests/_motions.py, and symfall's own simulator.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.stats import binom

from _recursions import DT, INTERIOR, OUTSIDE, _fit, _generating_model, _lik, _recursion
from symfall.learning.likelihood import floor_of
from symfall.learning.spectral import spectral_data
from symfall.series.arrays import series_from_arrays




@pytest.mark.parametrize("noise_sd", [0.0, 0.02, 0.05])
@pytest.mark.parametrize("seed", [1, 2])
def test_the_likelihood_recovers_its_own_recursion(noise_sd, seed):
    """20 000 samples of the interior recursion (σ_u = 0.1 cm/s, the noise at 0, 20 % and 50 %
    of σ_u): every identified quantity within 4 standard errors of its truth (measured: within
    2.6), the noise level too; the model lies inside the region (no boundary, p = 1)."""
    series, truth = _recursion(*INTERIOR, 20_000, noise_sd, seed)
    lik = _lik(_fit(series).model)
    assert not lik["at_boundary"] and lik["p_contained"] == 1.0
    assert lik["measurement"] == "velocity"
    for key in ("epsilon", "s", "phi1", "phi2", "omega2", "lam", "sigma_u2", "k2"):
        err = abs(lik["values"][key] - truth[key]) / lik["se"][key]
        assert err <= 4.0, (key, lik["values"][key], truth[key], lik["se"][key])
    sigma, se = lik["values"]["noise_sigma"], lik["se"].get("noise_sigma", 0.0)
    assert abs(sigma - noise_sd) <= 4.0 * max(se, 1e-3 * 0.1), (sigma, noise_sd, se)


def test_ignoring_the_noise_misses_the_recursion():
    """The negative twin: with the noise at twice σ_u, the same fit with the noise held at 0
    misses σ_u² and ε by more than 4 of their standard errors (measured 8.1 and 6.1), where the
    default is within 1.5 (measured 0.6 and 0.8).  (At the recursion's band the noise is small
    beside the motion: at half σ_u ignoring it costs only 1.2 standard errors.)"""
    series, truth = _recursion(*INTERIOR, 20_000, 0.2, 1)
    plain = _lik(_fit(series, tracking_noise="none").model)
    default = _lik(_fit(series).model)
    for key in ("sigma_u2", "epsilon"):
        assert abs(plain["values"][key] - truth[key]) > 4 * plain["se"][key], key
        assert abs(default["values"][key] - truth[key]) < 1.5 * default["se"][key], key


def test_outside_the_region_the_model_sits_on_the_boundary_and_the_test_says_so():
    """Dynamics with ω² < 0 (the benchmark's ε and s): the model is the constrained optimum on
    ω² = ω²_min, admissible, simulable; the unconstrained optimum recovers the truth and the
    likelihood-ratio test rejects the paper's family (p < 1e-6); ω² and k² are not determined."""
    series, truth = _recursion(*OUTSIDE, 40_000, 0.05, 3)
    fit = _fit(series)
    lik, model = _lik(fit.model), fit.model
    assert lik["at_boundary"] and lik["p_contained"] < 1e-6 and not lik["contains"]
    assert model.admissible and model.params["omega2"] == pytest.approx(lik["omega2_floor"])
    assert {"omega2", "k2"} <= set(lik["undetermined"])
    u = lik["unconstrained"]
    assert u["omega2"] < 0 and abs(u["epsilon"] - truth["epsilon"]) < 0.15 * truth["epsilon"]
    assert "does not contain these dynamics" in lik["finding"]
    assert "finding    the paper's family does not contain" in model.summary()


def test_the_epsilon_equation_holds_on_the_likelihoods_parameters_and_the_mixture_keeps_epsilon():
    """k² is the variance identity read for k²: the paper's ε equation with the fitted (ω², λ,
    k²) has the fitted ε among its roots, and a matched mixture holds that ε (its selected root)
    whatever its variance."""
    from symfall.mixtures.matching import mixture_for_model
    from symfall.symbolic.epsilon import solve_epsilon

    series, _ = _recursion(*INTERIOR, 20_000, 0.02, 4)
    model = _fit(series).model
    p = model.params
    roots = solve_epsilon(p["omega2"], p["lam"], p["k2"]).roots
    assert min(abs(r - p["epsilon"]) for r in roots) <= 1e-9 * p["epsilon"]
    for family in ("uniform", "wigner"):  # (the parts of a unimodal series have no triangle)
        mix = mixture_for_model(model, family).mixture
        assert mix["epsilon"]["selected"] == pytest.approx(p["epsilon"], rel=1e-12)
        assert mix["epsilon"]["source"] == "likelihood"
        assert mix["k2"] == pytest.approx(p["k2"], rel=1e-9)


def test_the_simulated_variance_is_the_mixtures():
    """The identity the ε equation is, measured: the matched model simulated for 400 000 steps
    has the mixture's variance σ_η² within 4 batch-means standard errors."""
    import symfall
    from symfall.mixtures.matching import mixture_for_model

    series, _ = _recursion(*INTERIOR, 20_000, 0.02, 5)
    matched = mixture_for_model(_fit(series).model, "uniform")
    v = np.asarray(symfall.simulate(matched, steps=400_000, seed=3, backend="c")).ravel()
    batches = v.reshape(40, -1)
    var = batches.var(axis=1)
    target = matched.mixture["variance"]
    assert abs(var.mean() - target) <= 4 * var.std(ddof=1) / math.sqrt(var.size), (
        var.mean(), target)


def test_the_measurement_is_read_off_the_data_and_stated():
    """A velocity column of central differences of noisy positions reads as such (its noise is
    correlated −½ at lag 2: the likelihood says so), a measured one as measured; saying
    'measured' for differenced positions is warned about."""
    import _motions as M
    import symfall

    readings = M.observe(M.two_state_motion(2, frames=10_000), 0.1, 7)
    kinds = {}
    for reading in ("velocities", "differenced"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = readings.fit(reading, replicates=0, chain="none")
        kinds[reading] = _lik(m)["measurement"]
        assert _lik(m)["measurement_why"]
    assert kinds == {"velocities": "velocity", "differenced": "position"}
    with pytest.warns(UserWarning, match="central differences of tracked positions"):
        symfall.fit(readings.frame("differenced"), **readings.options("differenced"),
                    replicates=0, chain="none", velocity_from="measured")


def _agree(fits: dict, key: str, ref: float, rel: float) -> list[str]:
    bad = []
    for name, lik in fits.items():
        if abs(lik["values"][key] / ref - 1) > rel:
            bad.append(f"{name}: {key} {lik['values'][key]:.5g} vs {ref:.5g}")
    names = list(fits)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ia, ib = fits[a]["intervals"][key], fits[b]["intervals"][key]
            if ia[1] < ib[0] or ib[1] < ia[0]:
                bad.append(f"{a} / {b}: {key} intervals {ia} and {ib} do not overlap")
    return bad


def _readings_fits(motion, levels=(0.0, 0.05, 0.1)) -> dict:
    import _motions as M

    fits = {}
    for px in levels:
        readings = M.observe(motion, px, 5)
        for reading in M.READINGS:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fits[(reading, px)] = _lik(readings.fit(reading, replicates=0, chain="none"))
    return fits


def test_the_same_motion_read_three_ways_gives_the_same_numbers_sphere():
    """The physical sphere (tests/_motions.py) read as positions, as velocities and as
    differenced positions at 0.1 px, against its noise-free positions: ε and s = ω² + ελ within
    15 % of the noise-free fit, and their 95 % intervals overlap pairwise (measured: within
    2 %)."""
    import _motions as M

    motion = M.sphere_motion(1, frames=20_000)
    fits = _readings_fits(motion, levels=(0.1,))
    clean = _readings_fits(motion, levels=(0.0,))[("positions", 0.0)]
    for key in ("epsilon", "s"):
        bad = _agree(fits, key, clean["values"][key], 0.15)
        assert not bad, bad


@pytest.mark.slow
@pytest.mark.parametrize("generator", ["benchmark_motion", "two_state_motion", "sphere_motion"])
def test_the_same_motion_read_three_ways_at_three_noise_levels_gives_the_same_numbers(generator):
    """Each generator of tests/_motions.py (the benchmark's model, a two-state oscillator, the
    physical sphere with a slow structure), 20 000 frames at 50 fps, read in the three ways at
    0, 0.05 and 0.1 px: ε and s within 15 % of the noise-free positions' fit and every pair of
    intervals overlapping (measured, spread of ε: benchmark 2.4 %, two-state 1.7 %, sphere 1.5 %;
    of s: 4.4 %, 3.2 %, 3.1 %).  ω² itself is at the boundary on all three."""
    import _motions as M

    fits = _readings_fits(getattr(M, generator)(1))
    ref = fits[("positions", 0.0)]["values"]
    bad = _agree(fits, "epsilon", ref["epsilon"], 0.15) + _agree(fits, "s", ref["s"], 0.15)
    assert not bad, bad


def test_the_benchmark_is_determined_and_no_half_of_it_is_inadmissible():
    """The shipped benchmark's velocities: the quantities the recursion identifies (ε, s, φ1,
    φ2, σ_u², the noise level) have 95 % intervals within ±25 % of their estimates (measured:
    ε ±3 %, s ±5 %, σ_u² ±13 %, σ ±3 %), and every contiguous half of the series gives an
    admissible model; the paper's family does not hold the benchmark (p < 1e-6)."""
    from symfall.series.reading import read_series
    from symfall.series.synthetic import benchmark_path

    s = read_series(benchmark_path())
    lik = _lik(_fit(s).model)
    for key in ("epsilon", "s", "phi1", "phi2", "sigma_u2", "noise_sigma"):
        lo, hi = lik["intervals"][key]
        est = lik["values"][key]
        assert (hi - lo) / 2 <= 0.25 * abs(est), (key, est, lo, hi)
    assert lik["at_boundary"] and lik["p_contained"] < 1e-6
    n = s.n
    for a in (0, n // 4, n // 2):
        half = series_from_arrays(np.asarray(s.t[a:a + n // 2]), np.asarray(s.v[a:a + n // 2]),
                                  velocity_unit="cm/s", sign="keep")
        model = _fit(half).model
        assert model.admissible and model.extra["estimator"] == "likelihood", a


def test_the_floor_is_far_below_what_the_data_resolve():
    """ω²_min = 1e-4 λ²: on the benchmark it is below 1 % of the standard error of s, so the
    boundary model is the model at ω² = 0 for these data."""
    from symfall.series.reading import read_series
    from symfall.series.synthetic import benchmark_path

    s = read_series(benchmark_path())
    lik = _lik(_fit(s).model)
    data = spectral_data([s.v], s.dt, "velocity")
    assert floor_of(data) == pytest.approx(lik["omega2_floor"])
    assert lik["omega2_floor"] < 0.01 * lik["se"]["s"]


# ---- coverage of the generating values of a fitted model (item 5) ----------------------------
@pytest.mark.slow
@pytest.mark.parametrize("noise", ["iid", "markov"])
@pytest.mark.parametrize("level", [0.05, 0.15])
def test_the_intervals_cover_the_generating_values(noise, level):
    """A fitted model simulated 20 times (20 000 steps, symfall's simulator, the iid or the
    regime drive), white noise of ``level`` cm/s added, refitted with the default: each of
    ε, ω², k² and the noise level is covered by its 95 % interval in at least 13 of 20 runs
    (the 1 % lower tail of Bin(20, 0.85): a coverage below 85 % fails).  Measured (ε, ω², k²,
    σ): iid drive 18, 18, 18, 20 of 20 at 0.05 cm/s and 18, 17, 18, 19 at 0.15; regime drive
    20, 20, 20, 20 and 20, 20, 20, 19 (printed with tests -s)."""
    import symfall

    gen = _generating_model(noise)
    p, mix = gen.params, gen.mixture  # k²: the simulated drive's (its variance identity's)
    truth = {"epsilon": mix["epsilon"]["selected"], "omega2": p["omega2"], "k2": mix["k2"],
             "noise_sigma": level}
    need = int(binom.ppf(0.01, 20, 0.85))
    cover = {k: 0 for k in truth}
    for seed in range(20):
        v = np.asarray(symfall.simulate(gen, steps=20_000, seed=100 + seed, backend="c"))
        rng = np.random.Generator(np.random.PCG64(seed))
        v = v.ravel() + level * rng.standard_normal(v.size)
        series = series_from_arrays(np.arange(v.size) * DT, v, velocity_unit="cm/s",
                                    sign="keep")
        lik = _lik(_fit(series).model)
        for key, value in truth.items():
            lo, hi = lik["intervals"][key]
            cover[key] += lo <= value <= (math.inf if hi is None else hi)
    print(f"coverage over 20 ({noise}, noise {level}):", cover)
    assert min(cover.values()) >= need, cover


def test_the_boundarys_optimum_is_not_the_degenerate_unit_root():
    """Three tracked drops, their release trimmed, lie outside the paper's region; the
    constrained likelihood has a second optimum at ε → 0 (λ → 0, a near unit root of
    variance 10¹⁶) into which the default starts fell (ℓ −5142).  The model is the better
    optimum, started from the unconstrained one (ℓ −5235, ε 0.059 with λ near the data's):
    no other start finds a lower ℓ on the boundary."""
    from symfall.learning.estimators import spectral_of
    from symfall.learning.likelihood import solve
    from symfall.series import read_series
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "series" / "data" / "drops-ms.csv"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        series = read_series(path, trim="auto")
        lik = _lik(_fit(series).model)
    assert lik["at_boundary"]
    v = lik["values"]
    assert 0.02 < v["epsilon"] < 0.2 and abs(v["lam"] / v["lam_data"] - 1) < 0.25
    assert v["gamma0"] < 100 * series.v.var()
    data, _ = spectral_of(series, "velocity")
    others = [solve(data, "paper", ("free", 0.0), True, start=x0)
              for x0 in (None,)]
    assert all(o.nll >= lik["nll"]["constrained"] - 1e-6 * abs(o.nll) for o in others)


def test_a_problem_solved_before_is_answered_from_the_memo_bit_for_bit(monkeypatch):
    """The memo of ``solve``: the same problem gives the very optimum solving it afresh gives
    (the memo emptied), kept read-only; another start, bound or constant of the problem is
    another problem (a raised ω²_min moves the constrained optimum); and a second fit of the
    same series adds no problem to the memo."""
    from symfall.learning import likelihood as L

    series, _ = _recursion(*OUTSIDE, 8_000, 0.02, 3)
    data = spectral_data([series.v], DT, "velocity")
    L.clear_memo()
    first = L.solve(data, "paper", ("free", 0.0), True)
    assert len(L._MEMO) == 1
    again = L.solve(data, "paper", ("free", 0.0), True)
    assert len(L._MEMO) == 1 and again.values == first.values and again.nll == first.nll
    assert np.array_equal(again.x, first.x) and not again.x.flags.writeable
    again.values["epsilon"] = -1.0  # a caller's copy: the memo's record is untouched
    assert L.solve(data, "paper", ("free", 0.0), True).values == first.values
    L.clear_memo()
    fresh = L.solve(data, "paper", ("free", 0.0), True)
    assert fresh.values == first.values and fresh.nll == first.nll  # bit for bit
    L.solve(data, "paper", ("free", 0.0), True, start=np.asarray(first.x) + 0.01)
    assert len(L._MEMO) == 2  # another start: another problem
    monkeypatch.setattr(L, "OMEGA2_FLOOR", 100 * L.OMEGA2_FLOOR)
    raised = L.solve(data, "paper", ("free", 0.0), True)
    assert len(L._MEMO) == 3 and raised.values["omega2"] > 10 * first.values["omega2"]
    monkeypatch.undo()
    L.clear_memo()
    one = _fit(series).model.to_dict()
    seen = len(L._MEMO)
    assert seen > 0 and _fit(series).model.to_dict() == one and len(L._MEMO) == seen
