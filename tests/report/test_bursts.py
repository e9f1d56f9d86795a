"""The report's section "Persistent bursts (beyond the paper)": its figure, its numbers
recomputed from the models and streams it documents, its checks, and the out-of-sample rows in
its text."""

from __future__ import annotations

import math

import numpy as np
import pytest

from symfall.report.burst_targets import Z95, mixture_checks
from symfall.report.bursts import BATCHES_PER_RUN, BURST_LAG, batch_errors, burst_models
from symfall.report.markdown import cited_figures
from symfall.report.pipeline import run_report
from symfall.report.settings import stream

SEED, STEPS, RUNS = 11, 3000, 2


@pytest.fixture(scope="module")
def bursts_report(tmp_path_factory):
    """The benchmark's report with Figures 12 and 13 only (short statistics runs)."""
    out = tmp_path_factory.mktemp("bursts") / "rep"
    result = run_report(out_dir=out, replicates=99, stats_steps=STEPS, stats_runs=RUNS,
                        progress=False, seed=SEED, figures={12, 13})
    return out, result


def test_the_report_has_the_section_and_its_figure(bursts_report):
    out, result = bursts_report
    md = (out / "report.md").read_text()
    assert "## 8. Persistent bursts (beyond the paper)" in md
    assert result["figures"]["13"] == "figures/fig13-bursts.png"
    assert (out / "figures" / "fig13-bursts.png").stat().st_size > 10_000
    assert "![Figure 13](figures/fig13-bursts.png)" in md
    for n in cited_figures(md):  # every figure the report cites is drawn
        assert (out / result["figures"][str(n)]).is_file()
    b = result["bursts"]
    assert b["superposition"] == "mm-uniform" and "stretch" not in b
    assert len(b["statistics"]["markov"]["acf"]) == BURST_LAG + 1
    assert b["split"]["method"] == "gaussian-mixture"
    assert b["fit_chain"]["estimator"] == "markov-switching-recursion"
    assert "**Out of sample.**" in md and len(b["validation"]["rows"]) == 10


def test_the_iid_runs_are_section_6s(bursts_report):
    _, result = bursts_report
    iid = result["bursts"]["statistics"]["iid"]
    six = result["patterns"]["simulations"]["mm-uniform"]
    for key in ("mean", "variance", "share_above", "excursion_rate_per_1000_steps"):
        assert iid[key] == pytest.approx(six[key], rel=1e-12)
    np.testing.assert_allclose(iid["acf"][:11], six["acf"], rtol=1e-9, atol=1e-12)


def test_the_regime_switching_numbers_are_recomputed_from_the_model(bursts_report):
    """The documented model and stream, simulated here by the reference backend, give the
    section's statistics and Monte Carlo errors."""
    import symfall
    from symfall.model import load_model
    from symfall.patterns.statistics import pattern_statistics
    from symfall.report.figures import series_for_model

    out, result = bursts_report
    fit = load_model(out / "models" / "fit.json")
    models = {"mm-uniform": load_model(out / "models" / "mm-uniform.json")}
    _, _, markov = burst_models(fit, models)
    assert markov.mixture["chain"]["kappa"] == fit.parts["chain"]["kappa"]
    traj = symfall.simulate(markov, STEPS, trajectories=RUNS, backend="python", random_init=True,
                            burn_in=1000,
                            seed=stream(SEED, "bursts", 4))
    series = series_for_model(fit)
    got = pattern_statistics(traj, threshold=fit.parts["threshold"], target=series.v,
                             max_lag=BURST_LAG).to_dict()
    b = result["bursts"]
    for key in ("mean", "variance", "share_above", "excursion_mean_duration_steps", "w1"):
        assert b["statistics"]["markov"][key] == pytest.approx(got[key], rel=1e-9)
    np.testing.assert_allclose(b["statistics"]["markov"]["acf"], got["acf"], rtol=1e-9,
                               atol=1e-12)
    mc = batch_errors(traj)
    assert mc["batches"] == RUNS * BATCHES_PER_RUN == b["mc_error"]["batches"]
    assert b["mc_error"]["se_mean"] == pytest.approx(mc["se_mean"], rel=1e-9)


def test_the_checks_and_the_out_of_sample_rows_are_in_the_text(bursts_report):
    out, result = bursts_report
    b = result["bursts"]
    again = mixture_checks(b["statistics"]["markov"], b["mixture"], b["mc_error"])
    assert [(r["target"], r["met"]) for r in again] == [(r["target"], r["met"])
                                                         for r in b["checks"]]
    md = (out / "report.md").read_text().split("## 8.")[1].split("## 9.")[0]
    for row in b["validation"]["rows"]:
        assert f"| {row['statistic']} |" in md
    wins = {k: sum(r["closer"] == k for r in b["validation"]["rows"])
            for k in ("iid", "markov", "semi-markov", "memory")}
    assert (f"the iid one on {wins['iid']}, the regime-switching one on {wins['markov']}, the "
            f"semi-Markov one on {wins['semi-markov']}, the drive-memory one on "
            f"{wins['memory']} of 10 rows") in md
    chain = b["validation"]["memory_chain"]
    assert f"κ = {chain['kappa']:.4g}" in md and f"share r = {chain['r']:.3g} of σ_η²" in md
    kappa = b["fit_chain"]["kappa_estimate"]
    assert f"κ̂ = {kappa:.4g}" in md


def test_a_check_says_by_how_much_it_is_missed():
    sim = {"mean": 0.01 + 3 * 0.01, "variance": 1.0}
    rows = mixture_checks(sim, {"mean": 0.01, "variance": 1.0},
                          {"se_mean": 0.01, "se_variance": 0.1})
    assert not rows[0]["met"] and rows[0]["missed_by"] == pytest.approx(0.03 - Z95 * 0.01)
    assert rows[1]["met"] and rows[1]["missed_by"] == 0.0


def test_batch_means_error_of_white_noise_is_sigma_over_root_n():
    """For independent N(0, 1) samples SE(mean) = 1/√n; the batch estimate of it, from B
    batches, has a relative standard error 1/√(2(B − 1)); four of them is the tolerance."""
    rng = np.random.default_rng(3)
    traj = rng.standard_normal((4, 50_000))
    mc = batch_errors(traj)
    b = mc["batches"]
    tol = 4 / math.sqrt(2 * (b - 1))
    assert mc["se_mean"] * math.sqrt(traj.size) == pytest.approx(1.0, rel=tol)
    # var of (x − m)² for N(0, 1) is 2: SE(variance) = √(2/n)
    assert mc["se_variance"] * math.sqrt(traj.size / 2) == pytest.approx(1.0, rel=tol)
