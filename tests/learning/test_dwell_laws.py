"""The fit's dwell laws (parts.dwell, symfall.learning.dwell_laws) and the command line's way from
them to a simulated semi-Markov model: fit, match --drive semi-markov, simulate."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from symfall.cli import main
from symfall.learning.dwell_laws import estimate_dwell_laws, geometric_test, sojourns
from symfall.learning.options import FitOptions
from symfall.series.synthetic import benchmark_csv_text, generate_benchmark


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dwell")
    data = folder / "bench.csv"
    data.write_text(benchmark_csv_text(generate_benchmark(40_000, seed=3)))
    assert main(["fit", str(data), "--replicates", "0", "-o", str(folder / "fit.json")]) == 0
    return folder


def test_the_default_fit_records_the_dwell_laws_of_its_split(fitted):
    """parts.dwell is the estimate from the split's labels of the series (the sojourns the
    report's dwell tables count), and the benchmark's bursts reject the geometric law."""
    from symfall.series.reading import read_series

    assert FitOptions().chain == "semi-markov"
    model = json.loads((fitted / "fit.json").read_text())
    dwell = model["parts"]["dwell"]
    series = read_series(fitted / "bench.csv")
    again = estimate_dwell_laws([series.v[s] for s in series.segments()],
                                model["parts"]["threshold"])
    assert dwell == json.loads(json.dumps(again))
    assert dwell["bursts"]["geometric_test"]["p_value"] < 0.01 and dwell["geometric"] is False
    assert model["fit"]["options"]["chain"] == "semi-markov"


def test_match_and_simulate_the_semi_markov_model(fitted, tmp_path, capsys):
    model = tmp_path / "m.json"
    model.write_text((fitted / "fit.json").read_text())
    assert main(["match", "--model", str(model), "--family", "uniform",
                 "--drive", "semi-markov"]) == 0
    assert "semi-Markov noise" in capsys.readouterr().out
    mix = json.loads(model.read_text())["mixture"]
    assert mix["noise"] == "semi-markov" and mix["weight"] == pytest.approx(
        mix["chain"]["low_share"], rel=1e-12)
    assert main(["simulate", str(model), "--steps", "2000", "--seed", "3"]) == 0
    v = np.array(capsys.readouterr().out.split(), dtype=float)
    assert v.size == 2000 and np.all(np.isfinite(v))


def test_match_without_dwell_laws_is_one_line(fitted, tmp_path, capsys):
    model = tmp_path / "m.json"
    m = json.loads((fitted / "fit.json").read_text())
    del m["parts"]["dwell"]
    model.write_text(json.dumps(m))
    assert main(["match", "--model", str(model), "--family", "uniform",
                 "--drive", "semi-markov"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("symfall: error: ") and "\n" not in err and "parts.dwell" in err


def test_the_chi_square_test_keeps_geometric_laws_and_rejects_fixed_ones():
    """Geometric samples of 20 and 200 sojourns: their p-values over 200 seeds are roughly
    uniform (at most 5 % below 0.01, the test's level, with room for the χ² approximation);
    sojourns of 40 ± 2 steps are rejected at p < 1e-6 from 20 on."""
    rng = np.random.default_rng(11)
    for n in (20, 200):
        p = np.array([geometric_test(rng.geometric(1 / 30, n))["p_value"] for _ in range(200)])
        assert np.mean(p < 0.01) <= 0.05, n
    assert geometric_test(40 + rng.integers(-2, 3, 20))["p_value"] < 1e-6
    ones = geometric_test(np.ones(30, dtype=int))  # the geometric law of p = 1 exactly
    assert (ones["statistic"], ones["p_value"]) == (0.0, 1.0)


def test_sojourns_of_one_length_give_a_valid_law():
    from symfall.learning.dwell_laws import estimate_law
    from symfall.mixtures.semi_markov import dwell_law

    for length in (1, 7):
        law = estimate_law(np.full(30, length))
        assert dwell_law(law).mean() == pytest.approx(length)


def test_censored_first_and_last_sojourns_are_left_out():
    v = np.array([5, 5, 0, 0, 0, 5, 5, 5, 0, 5, 0, 0, 5, 5], dtype=float)
    gaps, bursts = sojourns([v], 1.0)
    assert bursts.tolist() == [3, 1] and gaps.tolist() == [3, 1, 2]
    assert math.isclose(sum(sojourns([v, v], 1.0)[1]), 8)


def test_chain_markov_records_no_dwell_laws_and_a_bad_chain_is_one_line(fitted):
    from symfall.errors import SymfallError
    from symfall.learning.estimator import estimate
    from symfall.series.reading import read_series

    fit = estimate(read_series(fitted / "bench.csv"), chain="markov", replicates=0).model
    assert "dwell" not in fit.parts and "chain" in fit.parts
    assert fit.fit["options"]["chain"] == "markov"
    with pytest.raises(SymfallError, match="unknown chain 'hmm'"):
        FitOptions(chain="hmm").checked()
