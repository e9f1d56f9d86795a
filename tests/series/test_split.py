"""The two-part split: a Gaussian mixture started from Otsu's threshold, on the benchmark
generator's seeds, with the method and the parts' separation recorded."""

from __future__ import annotations

import numpy as np
import pytest

from symfall.errors import SymfallError
from symfall.series.parts import mixture_split, otsu_threshold, two_parts
from symfall.series.synthetic import generate_benchmark


@pytest.mark.slow
def test_the_mixture_split_finds_the_bursts_on_40_benchmark_seeds():
    """The generator's bursts hold about 3 % of the samples; on every one of 40 seeds the
    mixture's high part weighs between 0.01 and 0.07, while Otsu's threshold alone lands inside
    the low part (a high part above 0.2) on some of them."""
    high, otsu_high = [], []
    for seed in range(40):
        v = generate_benchmark(seed=seed).v
        parts = two_parts(v)
        assert parts["rule"] == "gaussian-mixture"
        high.append(1 - parts["weight"])
        otsu_high.append(1 - parts["split"]["otsu_weight"])
    assert 0.01 <= min(high) and max(high) <= 0.07, (min(high), max(high))
    assert sum(h > 0.2 for h in otsu_high) >= 1  # the seeds this split is for


def test_the_split_records_its_method_and_separation():
    rng = np.random.default_rng(2)
    v = np.r_[rng.normal(2.0, 0.5, 9500), rng.normal(7.0, 0.5, 500)]
    p = two_parts(v)
    sp = p["split"]
    assert p["rule"] == sp["method"] == "gaussian-mixture"
    mix = sp["mixture"]
    # each component's mean is a mean of ~9500 (~500) draws of sd 0.5: 5 standard errors
    assert mix["means"][0] == pytest.approx(2.0, abs=5 * 0.5 / np.sqrt(9500))
    assert mix["means"][1] == pytest.approx(7.0, abs=5 * 0.5 / np.sqrt(500))
    assert mix["weights"][1] == pytest.approx(0.05, abs=5 * np.sqrt(0.05 * 0.95 / 10_000))
    # Ashman's D = √2·5/√(0.25 + 0.25) = 10; the components barely overlap
    assert sp["separation"] == pytest.approx(10.0, rel=0.1)
    assert 0 <= sp["misclassified"] < 1e-4
    # the decision boundary is where both components are equally likely, between the means
    w, m, s2 = mix["weights"], mix["means"], mix["variances"]
    dens = [w[k] / np.sqrt(2 * np.pi * s2[k]) * np.exp(-0.5 * (mix["boundary"] - m[k]) ** 2
                                                          / s2[k]) for k in range(2)]
    assert dens[0] == pytest.approx(dens[1], rel=1e-6)
    # the threshold: Otsu's criterion within the gap [μ1 + 2σ1, μ2 − 2σ2], here Otsu's own
    lo, hi = sp["gap"]
    assert lo == pytest.approx(m[0] + 2 * np.sqrt(s2[0])) and lo <= p["threshold"] <= hi
    assert sp["threshold_rule"] == "otsu within the mixture's gap"
    assert p["threshold"] == sp["otsu_threshold"] == otsu_threshold(v)


def test_parts_of_unequal_widths_are_split_in_the_gap_not_at_the_narrow_ones_edge():
    """A narrow low part and a wide high one: the decision boundary lies near the narrow part;
    the threshold, Otsu's within the gap, lies between the two parts' bulks."""
    rng = np.random.default_rng(8)
    v = np.r_[rng.normal(2.0, 0.1, 9000), rng.normal(7.0, 1.0, 1000)]
    p = two_parts(v)
    boundary = p["split"]["mixture"]["boundary"]
    assert boundary < 2.6  # the equal-density point: 4 sd of the narrow part
    assert 2.4 < p["threshold"] < 5.0 and p["weight"] == pytest.approx(0.9, abs=0.003)


def test_otsu_and_a_given_threshold_still_split():
    rng = np.random.default_rng(3)
    v = np.r_[rng.normal(2.0, 0.5, 900), rng.normal(7.0, 0.5, 100)]
    o = two_parts(v, method="otsu")
    assert o["rule"] == "otsu" and o["threshold"] == otsu_threshold(v)
    g = two_parts(v, threshold=4.0)
    assert g["rule"] == "given" and g["split"] == {"method": "given"}
    with pytest.raises(SymfallError, match="unknown split method"):
        two_parts(v, method="kmeans")


def test_long_samples_are_split_on_a_fine_histogram():
    """Above 2^14 values the EM runs on 2^14 bins: its components and threshold agree with the
    EM on the values themselves to within a few bin widths (binning moves each value by at most
    half a bin)."""
    from symfall.series import parts as P

    rng = np.random.default_rng(5)
    v = np.r_[rng.normal(2.0, 0.6, 95_000), rng.normal(7.0, 0.7, 5_000)]
    binned = mixture_split(v)
    _, w, m, s2, _ = P._em(v, np.ones(v.size), v <= otsu_threshold(v), 1e-8 * v.var())
    width = np.ptp(v) / (1 << 14)
    assert binned["means"] == pytest.approx(list(m), abs=width)
    assert binned["threshold"] == pytest.approx(P._boundary(w, m, s2), abs=4 * width)
