"""The out-of-sample validation (the report's §8) and the dwell-time laws it shows, on series
whose true dwell law is known: the chain-driven recursion (geometric dwell times) and bursts of
a fixed duration (not geometric)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter

from symfall.learning.estimator import estimate
from symfall.patterns.dwell import burst_rate, distances, dwell_summary, dwell_times, pooled_acf
from symfall.report.validation import split_series, validation_numbers
from symfall.report.validation_text import validation_lines

sys.path.insert(0, str(Path(__file__).parents[1] / "learning"))
import test_regimes as T  # noqa: E402  (the chain-driven recursion of the benchmark's fit)

RUNS = 6


def test_dwell_times_leave_the_censored_runs_out():
    v = np.array([5, 5, 0, 0, 0, 5, 5, 5, 0, 5, 0, 0, 5, 5], dtype=float)
    durations, gaps = dwell_times(v, 1.0)
    assert durations.tolist() == [3, 1] and gaps.tolist() == [3, 1, 2]
    assert burst_rate(v, 1.0) == pytest.approx(1000 * 4 / v.size)
    d2, g2 = dwell_times([v, v], 1.0)  # two trajectories: their runs together
    assert d2.tolist() == [3, 1, 3, 1] and g2.size == 6


def test_the_pooled_acf_is_the_lag_products_within_each_trajectory():
    rng = np.random.default_rng(1)
    xs = [rng.normal(size=300), rng.normal(size=200) + 1]
    m = np.concatenate(xs).mean()
    def gamma(k):
        num = sum(float(np.sum((x[k:] - m) * (x[:x.size - k] - m))) for x in xs)
        return num / sum(x.size - k for x in xs)
    acf = pooled_acf(xs, 5)
    np.testing.assert_allclose(acf, [gamma(k) / gamma(0) for k in range(6)], rtol=1e-10)


def test_a_geometric_law_has_the_geometric_cv_and_distances_are_scipys():
    rng = np.random.default_rng(2)
    t = rng.geometric(1 / 30, 4000)
    s = dwell_summary(t)
    assert s["cv"] == pytest.approx(s["geometric_cv"], abs=3 / math.sqrt(t.size))
    d = distances(t, t + 5)
    assert d["w1"] == pytest.approx(5.0) and 0 < d["ks"] < 1


def fixed_bursts(seed: int, steps: int = 40_000, duration: int = 40, gap: float = 1250.0):
    """A two-level velocity (2 and 7 cm/s) with bursts of exactly ``duration`` steps and
    geometric gaps, smoothed over two steps, with AR(1) noise of sd 0.5 (correlation 0.9)."""
    rng = np.random.default_rng(seed)
    labels = []
    while len(labels) < steps + 3000:
        labels += [0.0] * int(rng.geometric(1 / gap)) + [1.0] * duration
    level = lfilter([0.5], [1, -0.5], 2 + 5 * np.array(labels[:steps + 3000]))
    noise = lfilter([0.5 * math.sqrt(1 - 0.81)], [1, -0.9], rng.standard_normal(level.size))
    return (level + noise)[3000:]


def validate(v: np.ndarray, seed: int) -> dict:
    """§8's numbers on the first half against the second (the split these series were made
    for: 20 000 held-out steps hold some 15 bursts of 40 steps; the report's 30 % hold 9)."""
    series = T.series(v)
    fit = estimate(series, replicates=0, tracking_noise="none")
    return validation_numbers(series, fit.model, seed, RUNS, share=0.5)


def rows(val: dict) -> dict:
    return {r["statistic"]: r for r in val["rows"]}


def beats(row: dict, a: str, b: str) -> bool:
    """Model ``a`` is closer to the data than ``b`` by more than twice their combined Monte
    Carlo errors (the section's rule for a pair)."""
    ea, eb = row[a], row[b]
    return eb["error"] - ea["error"] > 2 * math.hypot(ea["mc_error"], eb["mc_error"])


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:the series does not look stationary")
def test_geometric_dwell_the_regime_model_predicts_the_held_out_part():
    """The chain-driven recursion (κ = 0.97): the held-out bursts' CV is the geometric law's
    within 3/√n (the sample CV of a geometric law has standard deviation ≈ 1/√n), the training
    part's κ̂ is within 3 standard errors of 0.97 and its test does not reject the geometric
    dwell law, and out of sample the regime-switching model wins the burst-duration and acf rows
    against the iid model, and the mean burst duration too, the held-out one outside the iid
    model's predictive range; the semi-Markov model, whose laws are then near-geometric, is not
    beaten by the regime-switching model on any of those rows.  (Counted robustly, with the
    minimum dwell of 3 steps, the regime-switching model's bursts are shorter than the held-out
    ones: measured 27 ± 2 steps against 42, outside its predictive range, where the iid model
    predicts 3.4; with the plain single threshold the held-out mean lay inside it.)"""
    val = validate(T.velocity(0.97, 1, 40_000), 3)
    durations = val["dwell"]["durations"]["data"]
    assert abs(durations["cv"] - durations["geometric_cv"]) < 3 / math.sqrt(durations["n"])
    chain = val["fit"]["chain"]
    assert abs(chain["kappa_estimate"] - 0.97) < 3 * chain["se"]
    assert val["dwell_laws"]["geometric"] is True
    r = rows(val)
    for name in ("burst durations W1 [steps]", "burst durations KS",
                 "acf rms difference, lags 1–50"):
        assert beats(r[name], "markov", "iid"), name
        assert not beats(r[name], "markov", "semi-markov"), name
    mean = r["mean burst duration [steps]"]
    assert beats(mean, "markov", "iid") and not mean["iid"]["within"]


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:the series does not look stationary")
def test_fixed_durations_are_measured_and_the_geometric_models_are_shown_losing():
    """Bursts of exactly 40 steps: the held-out durations have mean 40 within two steps (the
    smoothing and the noise move a crossing by a step or so) and a CV far below the geometric
    law's; both geometric models miss the mean duration's predictive range and their predicted
    durations are far from the held-out ones (KS at least 0.5: a point mass against any
    geometric law), and the text shows them **out**.  The training part's test rejects the
    geometric burst law, and the semi-Markov model, which draws its bursts from the estimated
    law, predicts the mean duration within two steps of 40 and is the closest of §7's three
    models on the burst-duration, gap and acf rows (on the gaps' KS distance within the Monte Carlo error of
    the iid model, whose bursts are few once its 1–2-step excursions fall under the minimum
    dwell: 0.24 per 1000 steps, its gap distances noisy, KS 0.30 ± 0.09 against 0.222 ± 0.001)."""
    val = validate(fixed_bursts(4), 5)
    durations = val["dwell"]["durations"]["data"]
    assert durations["mean"] == pytest.approx(40, abs=2)
    assert durations["cv"] < durations["geometric_cv"] - 3 / math.sqrt(durations["n"])
    r = rows(val)
    for model in ("iid", "markov"):
        assert r["mean burst duration [steps]"][model]["within"] is False
        assert r["burst durations KS"][model]["mean"] >= 0.5
    assert val["dwell_laws"]["bursts"]["geometric_test"]["p_value"] < 0.01
    assert val["dwell_laws"]["geometric"] is False
    assert r["mean burst duration [steps]"]["semi-markov"]["mean"] == pytest.approx(40, abs=2)
    for name in ("burst durations W1 [steps]", "burst durations KS", "gaps between bursts KS",
                 "acf rms difference, lags 1–50", "acf rms difference, lags 20–50"):
        # among §7's three (the drive's regimes, §10, may be closer still: on the acf rows they
        # are, their autocorrelation being the recursion's with the fitted memory)
        errors = {k: r[name][k]["error"] for k in ("iid", "markov", "semi-markov")}
        assert min(errors, key=errors.get) == "semi-markov", name
    text = "\n".join(validation_lines({"validation": val}, "cm/s"))
    assert "| mean burst duration [steps] |" in text and "(**out**)" in text
    assert "semi-Markov prediction" in text and "The iid model loses on" in text


def test_the_training_part_is_the_first_70_percent_of_each_trajectory():
    t = np.arange(10) * 0.1
    from symfall.series.arrays import series_from_arrays

    s = series_from_arrays(np.r_[t, t], np.r_[np.arange(10.0), 100 + np.arange(10.0)],
                           group=["a"] * 10 + ["b"] * 10, sign="keep")
    train, held = split_series(s)
    assert train.v.tolist() == [0, 1, 2, 3, 4, 5, 6, 100, 101, 102, 103, 104, 105, 106]
    assert [h.tolist() for h in held] == [[7, 8, 9], [107, 108, 109]]
    assert train.n_groups == 2
    train, held = split_series(s, 0.5)
    assert [h.tolist() for h in held] == [[5, 6, 7, 8, 9], [105, 106, 107, 108, 109]]


def test_the_held_out_bands_cover_a_known_acf_95_percent_of_the_time():
    """data_bands on an AR(1) of φ = 0.9 (12 000 steps, 400 seeds), whose acf is φ^k: the
    band covers it at lags 1, 5 and 20 on at least 90 % of the seeds (measured 0.93–0.94 with
    Student's t of 7 df; 3 binomial sd below 0.935 is 0.898).  With the normal quantile 1.96
    the same bands covered 0.88–0.90: this test is what said so."""
    from symfall.report.validation import data_bands

    seeds, lags = 400, (1, 5, 20)
    covered = np.zeros(len(lags))
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        x = lfilter([1.0], [1.0, -0.9], rng.standard_normal(13_000))[1000:]
        b = data_bands([x], 10.0, 0.0)
        covered += [b["acf_lo"][k] <= 0.9 ** k <= b["acf_hi"][k] for k in lags]
    assert np.all(covered / seeds >= 0.90), covered / seeds
