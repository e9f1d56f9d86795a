"""The report's section "Persistent bursts (beyond the paper)": its figure, its numbers
recomputed from the models and streams it documents, its targets from those numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from symfall.report.burst_targets import Z95, burst_targets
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


def test_the_target_table_is_the_computed_targets(bursts_report):
    out, result = bursts_report
    b = result["bursts"]
    again = burst_targets(b["statistics"], b["mixture"], b["mc_error"])
    assert [(r["target"], r["met"]) for r in again] == [(r["target"], r["met"])
                                                         for r in b["targets"]]
    for mine, theirs in zip(again, b["targets"]):
        assert mine["value"] == pytest.approx(theirs["value"], rel=1e-12)
    md = (out / "report.md").read_text().split("## 8.")[1].split("## 9.")[0]
    rate = b["statistics"]["markov"]["excursion_rate_per_1000_steps"]
    data_rate = b["statistics"]["data"]["excursion_rate_per_1000_steps"]
    rel = (rate - data_rate) / data_rate
    assert f"{rel:+.1%} (simulated {rate:.4g}, data {data_rate:.4g})" in md
    for row in b["targets"]:
        assert row["target"] in md
        assert (row["met"] is True) == (row["missed_by"] == 0.0)
    n_missed = sum(not r["met"] for r in b["targets"])
    assert md.count("**missed**") == 2 * n_missed  # in the table and in the closing note


def test_relative_and_acf_targets_say_by_how_much_they_are_missed():
    data = {"mean": 0.0, "variance": 1.0, "share_above": 0.10,
            "excursion_rate_per_1000_steps": 1.0, "excursion_mean_duration_steps": 40.0,
            "acf": [1.0] + [0.9] * 10}
    iid = {**data, "acf": [1.0] + [0.5] * 10}
    markov = {**data, "excursion_rate_per_1000_steps": 1.4, "share_above": 0.11,
              "acf": [1.0] + [0.8] * 9 + [0.2]}
    rows = burst_targets({"data": data, "iid": iid, "markov": markov},
                         {"mean": 0.01, "variance": 1.0}, {"se_mean": 0.01, "se_variance": 0.1})
    by = {r["target"].split(" within")[0].split(" at")[0]: r for r in rows}
    assert by["mean"]["met"] and by["variance"]["met"]  # |Δ| = 1 SE ≤ 1.96 SE
    assert not by["excursion rate (per 1000 steps)"]["met"]
    assert by["excursion rate (per 1000 steps)"]["missed_by"] == pytest.approx(0.40 - 0.25)
    assert by["share of time above the split"]["met"]  # +10 % ≤ 20 %
    acf = by["acf"]
    assert not acf["met"] and acf["value"] == 9 and acf["detail"].endswith("lag 10")
    assert acf["missed_by"] == pytest.approx(0.7 - 0.4)
    far = burst_targets({"data": data, "iid": iid, "markov": markov},
                        {"mean": 0.01 + 3 * 0.01, "variance": 1.0},
                        {"se_mean": 0.01, "se_variance": 0.1})[0]
    assert not far["met"] and far["missed_by"] == pytest.approx(0.04 - Z95 * 0.01)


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
