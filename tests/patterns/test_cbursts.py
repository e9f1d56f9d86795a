"""The bursts robust to tracking noise in the C pass (symfall_stats.h, SYMFALL_STATS_BURSTS).

The law: whatever the trajectory, the threshold, band, dwell and reading noise, and however the
trajectory is cut into calls, the C state machine's (samples, bursts, samples in bursts) are
those of :func:`symfall.patterns.bursts.burst_runs` on the trajectory read by
:func:`symfall.patterns.bursts.observe_stream` from the same stream, exactly.  Then the places
that use it: ``symfall.simulate(..., stats=True)`` (both backends), a sweep row and the
resume guard of the sweep's schema.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from _sim_models import make_model
from symfall.patterns.bursts import MIN_DWELL, burst_runs, observe_stream, robust_band
from symfall.patterns.cstats import ABOVE, BURSTS, MOMENTS, BurstReading, CRunAccumulator
from symfall.patterns.fused import simulate
from symfall import compiling as build
from symfall.simulation.kernel import load_kernel, states_of
from symfall.simulation.streams import observation_generators


def _c_available() -> bool:
    try:
        load_kernel()
        return True
    except build.CompilerUnavailable:
        return False


pytestmark = pytest.mark.skipif(not _c_available(), reason="no working C compiler")

NOISES = [None, {"observed": "velocity", "sigma": 0.05},
          {"observed": "position", "sigma": 0.0008, "dt": 0.02}]


def _state(seed: int) -> tuple:
    return tuple(int(w) for w in states_of([np.random.Generator(np.random.PCG64(seed))])[0])


def _c_counts(v, threshold, band, dwell, noise, seed, cuts):
    acc = CRunAccumulator(v.size, threshold, 0.0, 3, 10, MOMENTS | ABOVE | BURSTS, None,
                          BurstReading(band, dwell, noise, _state(seed)))
    for a, b in zip([0, *cuts], [*cuts, v.size]):
        acc.feed(v[a:b])
    return acc.robust_bursts


def _reference(v, threshold, band, dwell, noise, seed):
    y = observe_stream(v, noise, np.random.Generator(np.random.PCG64(seed)))
    b = burst_runs(y, threshold, band, dwell)
    return b.steps, b.count, b.burst_steps


@settings(max_examples=150, deadline=None)
@given(data=st.data(), n=st.integers(1, 600), switch=st.floats(0.005, 0.5),
       band=st.sampled_from([0.0, 0.02, 0.1, 0.3]), dwell=st.integers(1, 6),
       noise=st.sampled_from(range(len(NOISES))), seed=st.integers(0, 2**32))
def test_the_c_state_machine_is_burst_runs_of_the_same_reading(data, n, switch, band, dwell,
                                                              noise, seed):
    rng = np.random.default_rng(seed)
    level = np.cumsum(rng.random(n) < switch) % 2
    v = 1.0 + 0.4 * level + 0.08 * rng.standard_normal(n)
    cuts = sorted(set(data.draw(st.lists(st.integers(1, max(n - 1, 1)), max_size=5))))
    cuts = [c for c in cuts if 0 < c < n]
    args = (v, 1.2, band, dwell, NOISES[noise], seed)
    assert _c_counts(*args, cuts) == _reference(*args)


def test_long_trajectories_across_the_c_blocks_agree_and_the_band_and_dwell_matter():
    """2·10⁵ samples (49 blocks of 4096) with a noisy reading: equal counts; the plain
    statistic (h = 0, d = 1) on the noisy reading counts more bursts than the robust one (the
    noise crosses the threshold again and again while a switch passes it), and
    the robust one on the noisy reading stays within 15 % of the noise-free one (the law of
    docs/paper.md §7 on a slow-switch motion)."""
    rng = np.random.default_rng(3)
    n = 200_000
    level = np.cumsum(rng.random(n) < 0.01) % 2  # level shifts, switched over 20 steps
    v = 1.0 + 0.4 * np.convolve(level, np.full(20, 0.05), mode="same") \
        + 0.03 * rng.standard_normal(n)
    noise = NOISES[1]
    plain = _c_counts(v, 1.2, 0.0, 1, noise, 9, [12_345, 100_000])
    robust = _c_counts(v, 1.2, robust_band(0.05), MIN_DWELL, noise, 9, [12_345, 100_000])
    clean = _c_counts(v, 1.2, robust_band(0.05), MIN_DWELL, None, 9, [])
    assert robust == _reference(v, 1.2, robust_band(0.05), MIN_DWELL, noise, 9)
    assert plain == _reference(v, 1.2, 0.0, 1, noise, 9)
    assert plain[1] > 1.5 * robust[1]
    assert abs(robust[1] / clean[1] - 1) <= 0.15
    assert abs((robust[2] / robust[1]) / (clean[2] / clean[1]) - 1) <= 0.15


def _noisy_model(observed: str = "velocity") -> dict:
    model = make_model("uniform")
    model["tracking_noise"] = {"observed": observed, "method": "estimated", "sigma": 0.2,
                               "unit": "cm/s" if observed == "velocity" else "cm",
                               "shape": {"v_v": 1.0 if observed == "velocity" else 0.5 / 0.01 ** 2}}
    return model


@pytest.mark.parametrize("observed", ["velocity", "position"])
def test_simulate_stats_counts_the_robust_bursts_of_the_simulation_read_as_the_data_were(
        observed):
    model = _noisy_model(observed)
    if observed == "position":
        model["tracking_noise"]["sigma"] = 0.002  # [cm]: σ_e = 0.002/(√2 0.01) = 0.14 cm/s
    seed, steps, m = 11, 20_000, 2
    stats = simulate(model, steps=steps, seed=seed, trajectories=m, stats=True).to_dict()
    v = simulate(model, steps=steps, seed=seed, trajectories=m)
    sigma_e = 0.2 if observed == "velocity" else 0.002 / (2 ** 0.5 * 0.01)
    noise = {"observed": observed, "sigma": model["tracking_noise"]["sigma"], "dt": 0.01}
    read = [observe_stream(row, noise, g) for row, g in zip(v, observation_generators(seed, m))]
    ref = burst_runs(read, 4.5, robust_band(sigma_e), MIN_DWELL).to_dict()
    for k, x in ref.items():
        assert stats[k] == pytest.approx(x, rel=1e-12), k
    assert stats["burst_band"] == pytest.approx(2 * sigma_e, rel=1e-12)
    python = simulate(model, steps=steps, seed=seed, trajectories=m, stats=True,
                      backend="python").to_dict()
    assert {k: python[k] for k in ref} == pytest.approx({k: stats[k] for k in ref}, rel=1e-12)
    as_simulated = simulate(model, steps=steps, seed=seed, trajectories=m, stats=True,
                            observe=False).to_dict()
    bare = burst_runs(v, 4.5, robust_band(sigma_e), MIN_DWELL).to_dict()
    assert as_simulated["bursts"] == bare["bursts"]
    np.testing.assert_array_equal(simulate(model, steps=steps, seed=seed, trajectories=m), v)


def test_a_model_without_a_noise_record_counts_with_no_band_and_no_reading():
    model = make_model("uniform")
    stats = simulate(model, steps=5000, seed=2, stats=True).to_dict()
    bare = burst_runs(simulate(model, steps=5000, seed=2), 4.5, 0.0, MIN_DWELL).to_dict()
    assert stats["burst_band"] == 0.0 and stats["bursts"] == bare["bursts"]
    assert stats["burst_mean_duration_steps"] == pytest.approx(
        bare["burst_mean_duration_steps"], rel=1e-12)


def test_a_sweep_row_has_the_robust_bursts_of_symfall_simulate(tmp_path):
    import symfall.sweep as sw

    (tmp_path / "noisy.json").write_text(json.dumps(_noisy_model()))
    doc = {"task": [{"model": "noisy.json", "superposition": "model", "seed": 5,
                     "steps": 5000, "burn_in": 50, "windows": 4}]}
    (task,) = sw.parse_spec(doc, tmp_path).tasks
    row = sw.run_task(task)
    assert row["status"] == "ok", row["error"]
    stats = simulate(_noisy_model(), steps=5000, seed=5, burn_in=50, stats=True,
                     windows=4).to_dict()
    for k in ("burst_rate_per_1000_steps", "burst_mean_duration_steps", "burst_share",
              "burst_band", "burst_min_dwell", "excursions"):
        assert row[k] == pytest.approx(stats[k], rel=1e-12), k
    assert row["burst_band"] == pytest.approx(0.4) and row["burst_min_dwell"] == MIN_DWELL
    assert row["excursions"] > 1.3 * row["burst_rate_per_1000_steps"] * 5  # plain counts more


def test_results_of_another_symfall_version_are_refused_on_resume_with_one_line(tmp_path,
                                                                             monkeypatch):
    """Results written under the schema tag ``symfall.sweep/1`` (before the burst columns) are
    named as another version's, not as a stranger's, and nothing in them is touched."""
    import symfall.sweep.store as store
    from symfall.errors import SymfallError

    out = tmp_path / "results.parquet"
    with monkeypatch.context() as m:
        m.setattr(store, "SCHEMA", "symfall.sweep/1")
        store.open_store(out).append([{"key": "x", "status": "ok"}])
        assert len(store.open_store(out).rows()) == 1
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(SymfallError, match=r"another symfall version \(symfall.sweep/1; this "
                                           r"one writes symfall.sweep/2\)"):
        store.open_store(out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
