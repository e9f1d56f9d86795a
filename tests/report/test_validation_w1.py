"""The velocity distribution's row of §8 on synthetic truth: a model whose series are drawn from
the held-out data's own law is at W1/sd ≈ 0, one shifted by δ at δ/sd, each within a few of its
jackknife errors (the row's Monte Carlo error, computed over the series)."""

from __future__ import annotations

import numpy as np
import pytest

from symfall.report.validation import _velocity_row


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_velocity_row_measures_a_known_shift_in_units_of_the_datas_sd(seed):
    rng = np.random.default_rng(seed)
    sd, shift = 1.3, 0.26  # δ/sd = 0.2
    data = 2.0 + sd * rng.standard_normal(20_000)
    same = [2.0 + sd * rng.standard_normal(20_000) for _ in range(8)]
    moved = [2.0 + shift + sd * rng.standard_normal(20_000) for _ in range(8)]
    row = _velocity_row(data, {"iid": same, "markov": moved})
    iid, markov = row["iid"], row["markov"]
    assert iid["mean"] < 0.03 and iid["mc_error"] > 0  # two samples of one law: sampling W1 only
    assert abs(markov["mean"] - shift / data.std()) <= 0.03 + 4 * markov["mc_error"], markov
    assert row["closer"] == "iid"
