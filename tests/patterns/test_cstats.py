"""The C pattern statistics (symfall_stats.h) against the Python reference accumulators, and the
statistics fused into the simulation against pattern_statistics of the simulated trajectory.

Agreement is 1e-12 relative; the spreads (std over windows or runs of values that agree to
about 1e-3 of each other) are differences of nearly equal numbers, so theirs is 1e-12 of the
data's scale (max(|mean|, variance, 1)), as is every value's.  Integer counts agree exactly.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symfall.cli import main
from symfall.errors import SymfallError
from symfall.mixtures.superposition import superposition_from_dict
from symfall.patterns.cstats import STATS_BLOCK
from symfall.patterns.fused import simulate_statistics
from symfall.patterns.bursts import BURST_KEYS
from symfall.patterns.statistics import PatternStatistics, pattern_statistics
from symfall.simulation.kernel import states_of
from symfall.patterns.fused import simulate
from symfall.simulation.setup import setup_from_model
from symfall.simulation.streams import trajectory_generators

import _sim_models

REL = 1e-12


def _flat(d, path=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _flat(v, f"{path}.{k}")
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _flat(v, f"{path}[{i}]")
    else:
        yield path, d


#: The robust bursts (symfall.patterns.bursts): computed by the C pass fused into a simulation
#: only when it is given their reading (``bursts=``, as symfall.simulate gives it); else None.
NOT_FUSED = tuple(f".{k}" for k in BURST_KEYS)


def assert_same_statistics(a: PatternStatistics, b: PatternStatistics, rel: float = REL,
                           fused: bool = False):
    """Every entry of the two to_dict()s: ints and None equal, floats to ``rel`` (module doc);
    ``fused``: ``a`` is the fused pass's, whose robust bursts are None (:data:`NOT_FUSED`)."""
    scale = max(abs(b.mean), b.variance, 1.0)
    fa, fb = dict(_flat(a.to_dict())), dict(_flat(b.to_dict()))
    if fused:
        assert all(fa[k] is None for k in NOT_FUSED) and fb[NOT_FUSED[0]] is not None
        fa = {k: x for k, x in fa.items() if k not in NOT_FUSED}
        fb = {k: x for k, x in fb.items() if k not in NOT_FUSED}
    assert fa.keys() == fb.keys()
    for key, x in fa.items():
        y = fb[key]
        if isinstance(x, float) and isinstance(y, float):
            assert abs(x - y) <= rel * max(abs(x), abs(y), scale), (key, x, y)
        else:
            assert x == y, (key, x, y)


def _both(x, **kw):
    return (pattern_statistics(x, engine="c", **kw), pattern_statistics(x, engine="python", **kw))


# --------------------------------------------------------------------------------------------
# The array pass
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("shape", [(5000,), (3, 4001)])
def test_random_series_agree_with_the_python_reference(seed, shape):
    rng = np.random.default_rng(seed)
    x = 4.0 + np.cumsum(rng.standard_normal(shape), axis=-1) * 0.1
    target = rng.normal(4.0, 1.0, 300)
    for kw in (dict(), dict(threshold=4.0, target=target, windows=5, chunk=777),
               dict(max_lag=0, windows=1, bins=17), dict(max_lag=3, target=target, chunk=4096)):
        assert_same_statistics(*_both(x, **kw))


@settings(max_examples=40, deadline=None)
@given(n=st.integers(12, 9000), m=st.integers(1, 3), seed=st.integers(0, 2**32 - 1),
       max_lag=st.integers(0, 10), windows=st.integers(1, 9), chunk=st.integers(1, 5000),
       level=st.floats(-1e3, 1e3), quantile=st.floats(0.0, 1.0))
def test_the_c_pass_is_the_python_reference(n, m, seed, max_lag, windows, chunk, level,
                                             quantile):
    rng = np.random.default_rng(seed)
    x = level + np.cumsum(rng.standard_normal((m, n)), axis=1)
    threshold = float(np.quantile(x, quantile))
    assert_same_statistics(*_both(x, threshold=threshold, max_lag=max_lag, windows=windows,
                                  chunk=chunk, target=x[0, ::7]))


def test_a_cdf_target_and_float32_input_agree():
    sp = superposition_from_dict(_sim_models.make_model("triangular")["mixture"])
    x = np.asarray(sp.sample(20_000, np.random.default_rng(3)), dtype=np.float32)
    assert_same_statistics(*_both(x, target=sp, chunk=1000))


def test_all_above_and_all_below():
    x = np.random.default_rng(4).uniform(5.0, 6.0, 9000)
    up_c, up_py = _both(x, threshold=1.0)
    down_c, down_py = _both(x, threshold=10.0)
    assert_same_statistics(up_c, up_py)
    assert_same_statistics(down_c, down_py)
    assert (up_c.excursions, up_c.share_above, up_c.excursion_mean_duration) == (1, 1.0, 9000.0)
    assert down_c.excursions == 0 and down_c.share_above == 0.0
    assert np.isnan(down_c.excursion_mean_duration)


@pytest.mark.parametrize("chunk", [1000, STATS_BLOCK, 1 << 20])
def test_an_excursion_spanning_block_and_chunk_borders(chunk):
    n = 3 * STATS_BLOCK + 5
    x = np.zeros(n)
    x[STATS_BLOCK - 3:STATS_BLOCK + 9] = 1.0      # across the C block border
    x[999:1002] = 1.0                               # across a chunk border of 1000
    x[2 * STATS_BLOCK - 1] = 1.0                    # the last sample of a block, alone
    x[-1] = 1.0                                     # cut by the end
    c, py = _both(x + 2.0, threshold=2.5, chunk=chunk, windows=3)
    assert_same_statistics(c, py)
    assert c.excursions == 4
    assert round(c.share_above * n) == 12 + 3 + 1 + 1


def test_runs_do_not_share_excursions():
    x = np.ones((2, 100))
    x[0, -1] = x[1, 0] = 3.0                        # run 0 ends above, run 1 starts above
    c, py = _both(x, threshold=2.0, windows=2)
    assert_same_statistics(c, py)
    assert c.excursions == 2


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_value_is_the_same_error_in_both(bad):
    x = np.ones((2, 5000))
    x[0, 10] = 2.0
    x[1, 4321] = bad
    for engine in ("c", "python"):
        for threshold in (None, 1.5):                # the range pass, or the one C pass
            with pytest.raises(SymfallError, match="non-finite value at step 4321"):
                pattern_statistics(x, engine=engine, chunk=1000, threshold=threshold)
    with pytest.raises(SymfallError, match="non-finite value at step 7"):
        pattern_statistics(np.where(np.arange(100) == 7, np.nan, 1.0), threshold=0.5,
                           engine="c")


def test_an_unknown_engine_is_refused():
    with pytest.raises(SymfallError, match="engine"):
        pattern_statistics(np.arange(50.0), engine="fortran")


# --------------------------------------------------------------------------------------------
# Fused into the simulation
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tri():
    model = _sim_models.make_model("triangular")
    return model, setup_from_model(model), superposition_from_dict(model["mixture"])


@pytest.mark.parametrize("keep", [0, 1 << 30])           # simulated again / kept in memory
@pytest.mark.parametrize("threshold, target", [(5.0, None), (5.0, "sp"), (None, "sp")])
def test_fused_equals_the_array_pass_of_the_trajectory(tri, keep, threshold, target):
    model, setup, sp = tri
    target = sp if target == "sp" else None
    N, M, burn_in = 3 * STATS_BLOCK + 17, 2, 333
    fused = simulate_statistics(setup, N, states_of(trajectory_generators(7, M)), setup.vbar,
                                setup.vbar, burn_in=burn_in, threshold=threshold,
                                target=target, windows=4, keep=keep)
    x = simulate(model, N, seed=7, trajectories=M, burn_in=burn_in)
    c = pattern_statistics(x, threshold=threshold, target=target, windows=4, engine="c")
    assert_same_statistics(fused, c, rel=0.0, fused=True)  # the same C pass on the same blocks
    assert_same_statistics(fused, pattern_statistics(x, threshold=threshold, target=target,
                                                     windows=4, engine="python"), fused=True)


def test_simulate_stats_true_is_the_statistics_of_simulate(tri):
    import symfall

    model, _, sp = tri
    stats = symfall.simulate(model, 20_000, seed=5, stats=True, random_init=True,
                             trajectories=2)
    assert isinstance(stats, PatternStatistics) and stats.runs == 2
    x = symfall.simulate(model, 20_000, seed=5, random_init=True, trajectories=2)
    ref = pattern_statistics(x, threshold=model["parts"]["threshold"], target=sp,
                             threshold_rule="model", engine="python")
    assert_same_statistics(stats, ref)  # the robust bursts too (no noise record: h = 0, d = 3)
    assert stats.robust_bursts["burst_min_dwell"] == 3 and stats.robust_bursts["bursts"] > 0
    py = symfall.simulate(model, 20_000, seed=5, stats=True, random_init=True, trajectories=2,
                          backend="python", target=None, threshold=4.0)
    assert py.w1 is None and py.threshold == 4.0
    assert np.array_equal(symfall.simulate(model, 50, seed=1), simulate(model, 50, seed=1))


def test_simulate_stats_only_cli(tmp_path, capsys):
    path = tmp_path / "model.json"
    path.write_text(json.dumps(_sim_models.make_model("uniform")))
    out = tmp_path / "stats.json"
    assert main(["simulate", str(path), "--steps", "5000", "--seed", "2", "--stats-only",
                 "-o", str(out)]) == 0
    assert "excursions" in capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["steps"] == 5000 and d["threshold_rule"] == "model" and d["w1"] is not None
    assert main(["simulate", str(path), "--steps", "100", "--stats-only", "-o",
                 str(tmp_path / "x.npy")]) == 2
    assert "use a .json extension" in capsys.readouterr().err
