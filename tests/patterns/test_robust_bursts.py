"""The bursts robust to tracking noise (symfall.patterns.bursts): the law, its negative twin, its
properties, and its consumers (pattern_statistics, ``symfall patterns``, observation space).

The law: on the same motion, the burst rate and mean duration move by at most 15 %
between 0, 0.05 and 0.1 px of white tracking noise (0.0125 cm/px, 50 frames/s: σ_e = 0, 0.022
and 0.044 cm/s on the velocity).  The motions are ``_motions``' (positions the exact integral of
the velocity, read as users read them: a velocity column with white noise, or the central
difference of noisy positions).  The count of bursts of a motion is roughly Poisson, so one
motion's rate has a relative sd of 1/√n: the law is judged on the *same* motion at the three
noise levels (the paired difference, which is the noise's doing alone), and only on motions
with enough bursts that 15 % is several bursts (n ≥ 40: one burst is 2.5 %, 15 % is 6 of them),
so that neither one split burst fails it nor the count's own Poisson spread (16 % at n = 40)
enters it.

Measured when the statistic was chosen (rate per 1000 steps × mean duration in steps, at 0 /
0.05 / 0.1 px; robust: band 2 σ_e, minimum dwell 3 steps):

* a two-state motion with slow switches (τ_s = 0.6 s), seed 1, velocity column: plain 1.25 ×
  132 / 1.35 × 123 / 1.75 × 95 (+40 % in rate); robust 1.25 × 132 at all three;
* the benchmark's motion split at Otsu's threshold (inside its oscillation), seed 1: plain
  17.5 × 18.7 / 18.3 × 17.9 / 20.0 × 16.4; robust 16.25 × 20.2 / 16.1 × 20.3 / 15.8 × 20.6;
* the shipped benchmark (its split 4.509 cm/s), velocities: plain 0.675 × 50.0 / 0.675 × 50.0 /
  0.70 × 48.2; robust 0.65 × 52.7 / 52.7 / 52.8.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import _motions
import _sim_models
from symfall.cli import main
from symfall.errors import SymfallError
from symfall.patterns.bursts import (BAND_SIGMAS, MIN_DWELL, burst_runs, observe, reading_noise,
                                     robust_band, velocity_noise_sd)
from symfall.patterns.dwell import burst_rate, dwell_times
from symfall.patterns.statistics import pattern_statistics
from symfall.series.parts import otsu_threshold

LEVELS_PX = (0.0, 0.05, 0.1)
LAW = 0.15
SEEDS = (1, 2, 3)
#: A two-state motion whose switches take ~2 s (two stages of τ_s = 0.6 s): the velocity lingers
#: near the split, where a single threshold counts the noise's crossings.
SLOW = _motions.TwoStateParameters(tau_s=0.6, sigma_x=0.05, burst_mean=2.0, burst_share=0.2,
                                   f0=0.5)


def _readings(motion, reading: str, seed: int):
    """[(velocity, σ_e)] of ``motion`` read at the three noise levels with one noise draw."""
    out = []
    for px in LEVELS_PX:
        r = _motions.observe(motion, px, seed=seed)
        out.append((np.asarray(r.frame(reading)["v_cm_s"], dtype=float), r.sigma_velocity))
    return out


def _moves(values) -> float:
    """The largest relative move of the values from the noise-free one (the first)."""
    return max(abs(x - values[0]) / values[0] for x in values[1:])


def _robust(readings, threshold):
    return [burst_runs(v, threshold, robust_band(s), MIN_DWELL) for v, s in readings]


def _plain(readings, threshold):
    return [burst_runs(v, threshold) for v, _ in readings]


# --------------------------------------------------------------------------------------------
# The law and its negative twin
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("reading", ["velocities", "differenced"])
@pytest.mark.parametrize("seed", SEEDS)
def test_slow_switches_robust_law_holds_and_the_plain_statistic_fails_it(seed, reading):
    motion = _motions.two_state_motion(seed=seed, frames=40_000, params=SLOW)
    readings = _readings(motion, reading, 1000 + seed)
    thr = 0.5 * (SLOW.U_quiet + SLOW.U_burst)
    robust, plain = _robust(readings, thr), _plain(readings, thr)
    assert min(b.count for b in robust) >= 40          # 15 % is at least 6 bursts
    assert _moves([b.rate for b in robust]) <= LAW
    assert _moves([b.mean_duration for b in robust]) <= LAW
    assert robust[0].rate == plain[0].rate                 # no noise: nothing to remove
    # the negative twin: the single threshold counts the noise's crossings at 0.1 px
    assert plain[-1].rate > (1 + LAW) * plain[0].rate
    assert plain[-1].mean_duration < (1 - LAW) * plain[0].mean_duration


@pytest.mark.parametrize("reading", ["velocities", "differenced"])
@pytest.mark.parametrize("seed", (1, 3))
def test_benchmark_motion_split_inside_its_oscillation(seed, reading):
    """Otsu's threshold of these motions falls in the slow level's oscillation (hundreds of
    crossings): the law holds there too."""
    motion = _motions.benchmark_motion(seed=seed)
    readings = _readings(motion, reading, 1000 + seed)
    thr = otsu_threshold(readings[0][0])
    robust = _robust(readings, thr)
    assert min(b.count for b in robust) >= 40
    assert _moves([b.rate for b in robust]) <= LAW
    assert _moves([b.mean_duration for b in robust]) <= LAW


@pytest.mark.parametrize("make", ["sphere", "two-state"])
def test_level_shift_generators_keep_their_bursts(make):
    """The physical sphere and the two-state motion (fast switches): few bursts a motion
    (~13), pooled over three seeds; the robust statistic sees the same bursts at every level."""
    counts, durations = [], []
    for seed in SEEDS:
        motion = _motions.GENERATORS[make](seed=seed)
        thr = (_motions.sphere_expected_bursts()["threshold"] if make == "sphere"
               else 0.5 * (motion.params["U_quiet"] + motion.params["U_burst"]))
        rob = _robust(_readings(motion, "differenced", 1000 + seed), thr)
        counts.append([b.count for b in rob])
        durations.append([b.burst_steps for b in rob])
    total, steps = np.sum(counts, axis=0), np.sum(durations, axis=0)
    assert total[0] >= 27
    assert _moves(total) <= LAW and _moves(steps / total) <= LAW


def test_shipped_benchmark_read_with_more_noise():
    """The shipped series (already read with 0.08 cm/s of noise) read again with 0.05 and 0.1
    px more, as velocities and as positions (integrated, noisy, centrally differenced); the band
    is 2 σ_e of the noise it then has."""
    import symfall
    from symfall.series.synthetic import benchmark_path

    s = symfall.read_series(benchmark_path())
    v, dt = np.asarray(s.v, dtype=float), float(s.dt)
    base = 0.0819                                          # its fitted noise, cm/s
    thr = otsu_threshold(v)
    e = np.random.Generator(np.random.PCG64(5)).standard_normal(v.size + 2)
    for reading in ("velocity", "position"):
        rates, durs, plain = [], [], []
        for px in LEVELS_PX:
            sp = px * _motions.PIXEL_CM
            sv = sp / (math.sqrt(2.0) * dt)
            if reading == "velocity":
                w = v + sv * e[:v.size]
            else:
                z = np.concatenate([[0.0], np.cumsum(v) * dt, [v.sum() * dt + v[-1] * dt]])
                zn = z + sp * e
                w = v + (zn[2:] - zn[:-2] - (z[2:] - z[:-2])) / (2 * dt)
            b = burst_runs(w, thr, robust_band(math.hypot(base, sv)), MIN_DWELL)
            rates.append(b.rate)
            durs.append(b.mean_duration)
            plain.append(burst_rate(w, thr))
        assert _moves(rates) <= LAW and _moves(durs) <= LAW
        assert 0.5 <= rates[0] <= 0.8 and 45 <= durs[0] <= 60      # ~0.65 × ~53


# --------------------------------------------------------------------------------------------
# Properties
# --------------------------------------------------------------------------------------------
_series = st.lists(st.floats(-3, 3, allow_nan=False, width=32), min_size=1, max_size=300)


@settings(max_examples=150, deadline=None)
@given(_series, st.integers(1, 40), st.floats(-1, 1))
def test_band_zero_dwell_one_is_the_plain_statistic(x, chunk, thr):
    x = np.asarray(x, dtype=float)
    b = burst_runs(x, thr, 0.0, 1, chunk=chunk)
    d, g = dwell_times(x, thr)
    assert np.array_equal(b.durations, d) and np.array_equal(b.gaps, g)
    assert b.rate == pytest.approx(burst_rate(x, thr), rel=0, abs=1e-12)
    assert b.burst_steps == int((x > thr).sum())


@settings(max_examples=150, deadline=None)
@given(_series, st.integers(1, 40), st.floats(0, 2), st.integers(1, 6))
def test_chunks_do_not_change_the_bursts(x, chunk, band, dwell):
    x = np.asarray(x, dtype=float)
    a, b = burst_runs(x, 0.1, band, dwell, chunk=chunk), burst_runs(x, 0.1, band, dwell)
    assert (a.count, a.burst_steps, a.steps) == (b.count, b.burst_steps, b.steps)
    assert np.array_equal(a.durations, b.durations) and np.array_equal(a.gaps, b.gaps)


@settings(max_examples=150, deadline=None)
@given(_series, st.floats(0, 2), st.integers(1, 6))
def test_runs_partition_the_samples_and_respect_the_dwell(x, band, dwell):
    """The uncensored bursts and gaps, with the censored first and last runs, are the samples;
    every run after the first lasts at least the minimum dwell."""
    x = np.asarray(x, dtype=float)
    b = burst_runs(x, 0.0, band, dwell)
    assert b.steps == x.size and 0 <= b.burst_steps <= x.size
    inner = int(b.durations.sum() + b.gaps.sum())
    assert inner <= x.size and b.durations.size <= b.count
    assert np.all(b.durations >= dwell) and np.all(b.gaps >= dwell)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.floats(-2, 2, allow_nan=False, width=32), st.integers(1, 30)),
                min_size=1, max_size=30), st.floats(0, 1), st.floats(0, 1))
def test_a_wider_band_never_counts_more_bursts_on_a_step_motion(steps, h1, h2):
    """On a noise-free step motion (piecewise-constant levels) the decisive samples of a wider
    band are a subset of a narrower one's with the same labels: never more bursts (dwell 1)."""
    x = np.concatenate([np.full(n, level) for level, n in steps])
    lo, hi = sorted((h1, h2))
    assert burst_runs(x, 0.0, hi, 1).count <= burst_runs(x, 0.0, lo, 1).count


def test_several_trajectories_are_pooled_without_a_run_across_them():
    rows = np.array([[0, 1, 1, 1, 0, 0, 0, 1, 1, 1],
                     [1, 1, 1, 0, 0, 0, 1, 1, 1, 0]], dtype=float)
    b = burst_runs(rows, 0.5, 0.0, 3)
    # the second row's last quiet sample is shorter than the dwell: its burst lasts 4 (censored)
    assert b.count == 4 and b.steps == 20 and b.burst_steps == 13
    assert b.durations.tolist() == [3] and b.gaps.tolist() == [3, 3]
    assert b.rate == 200.0 and b.mean_duration == 13 / 4
    assert burst_runs([rows[0], rows[1][:4]], 0.5, 0.0, 3).count == 3


def test_hysteresis_and_dwell_on_a_known_series():
    x = np.array([0, 0.9, 0.4, 1.2, 0.1, 1.2, 1.3, 0.45, 1.2, 1.1, -0.2, 0, 0])
    assert burst_runs(x, 0.5, 0.0, 1).count == 4          # every crossing of 0.5
    h = burst_runs(x, 0.5, 0.5, 1)                         # enter above 1, leave at or below 0
    assert h.count == 1 and h.durations.tolist() == [7] and h.gaps.size == 0
    d = burst_runs(x, 0.5, 0.0, 2)                         # runs of one sample change nothing
    assert d.count == 1 and d.durations.tolist() == [5]
    assert burst_runs(x, 0.5, 0.0, 3).count == 0          # no run above lasts 3 steps


def test_bad_input_is_one_error():
    for kw, msg in (({"band": -0.1}, "band must be >= 0"), ({"min_dwell": 0}, "minimum dwell"),
                    ({"min_dwell": 2.5}, "minimum dwell"), ({"band": math.inf}, "finite")):
        with pytest.raises(SymfallError, match=msg):
            burst_runs(np.zeros(5), 0.0, **kw)
    with pytest.raises(SymfallError, match="non-finite value at step 2"):
        burst_runs(np.array([0.0, 1.0, math.nan]), 0.5)
    with pytest.raises(SymfallError, match="threshold"):
        burst_runs(np.zeros(5), math.nan)


# --------------------------------------------------------------------------------------------
# Observation space and the reading's noise
# --------------------------------------------------------------------------------------------
def test_reading_noise_of_velocity_and_position_records():
    vel = {"tracking_noise": {"observed": "velocity", "method": "estimated", "sigma": 0.08,
                              "shape": {"v_v": 1.0}}}
    assert reading_noise(vel)["velocity_sd"] == 0.08 and velocity_noise_sd(vel) == 0.08
    dt = 0.02
    pos = {"tracking_noise": {"observed": "position", "method": "given", "sigma": 0.00125,
                              "shape": {"v_v": 1 / (2 * dt * dt)}}}
    n = reading_noise(pos)
    assert n["velocity_sd"] == pytest.approx(0.00125 / (math.sqrt(2) * dt), rel=1e-12)
    assert n["dt"] == pytest.approx(dt, rel=1e-12)
    assert reading_noise({"tracking_noise": {"method": "none", "sigma": 0.0}})["sigma"] == 0.0
    assert reading_noise({})["velocity_sd"] == 0.0
    assert robust_band(0.05) == BAND_SIGMAS * 0.05
    with pytest.raises(SymfallError, match="must be >= 0"):
        robust_band(-1.0)


def test_observe_reads_a_simulation_as_the_data_were():
    x = np.zeros((2, 200_000))
    vel = observe(x, {"observed": "velocity", "sigma": 0.1}, 3)
    assert np.array_equal(vel, observe(x, {"observed": "velocity", "sigma": 0.1}, 3))
    assert not np.array_equal(vel, observe(x, {"observed": "velocity", "sigma": 0.1}, 4))
    se = 1 / math.sqrt(2 * x.size)                          # relative se of an sd
    assert vel.std() == pytest.approx(0.1, rel=4 * se)
    dt, sp = 0.02, 0.00125
    pos = observe(x, {"observed": "position", "sigma": sp, "dt": dt}, 3)
    sv = sp / (math.sqrt(2) * dt)
    assert pos.std() == pytest.approx(sv, rel=4 * se)
    r = pos[0]
    lag2 = float(np.mean(r[2:] * r[:-2]) / np.mean(r * r))
    lag1 = float(np.mean(r[1:] * r[:-1]) / np.mean(r * r))
    assert abs(lag2 + 0.5) < 4 / math.sqrt(r.size) and abs(lag1) < 4 / math.sqrt(r.size)
    assert np.array_equal(observe(x[0], {"observed": "velocity", "sigma": 0.0}, 1), x[0])
    with pytest.raises(SymfallError, match="dt"):
        observe(x, {"observed": "position", "sigma": sp, "dt": None}, 1)


# --------------------------------------------------------------------------------------------
# Consumers
# --------------------------------------------------------------------------------------------
def test_pattern_statistics_report_the_robust_bursts_beside_the_plain_ones():
    motion = _motions.two_state_motion(seed=1, frames=40_000, params=SLOW)
    v, sv = _readings(motion, "velocities", 1001)[-1]
    thr = 0.5 * (SLOW.U_quiet + SLOW.U_burst)
    for engine in ("python", "c"):
        s = pattern_statistics(v, threshold=thr, burst_band=robust_band(sv), engine=engine,
                               chunk=4096)
        b = burst_runs(v, thr, robust_band(sv), MIN_DWELL)
        d = s.to_dict()
        assert d["bursts"] == b.count and d["burst_rate_per_1000_steps"] == b.rate
        assert d["burst_mean_duration_steps"] == b.mean_duration
        assert d["burst_min_dwell"] == MIN_DWELL and d["burst_band"] == robust_band(sv)
        assert d["excursions"] == burst_runs(v, thr).count > b.count
    with pytest.raises(SymfallError, match="minimum dwell"):
        pattern_statistics(v, threshold=thr, burst_min_dwell=0, engine="python")


def test_symfall_patterns_prints_the_robust_bursts(tmp_path, capsys):
    motion = _motions.two_state_motion(seed=2, frames=40_000, params=SLOW)
    v, sv = _readings(motion, "differenced", 1002)[-1]
    path = tmp_path / "v.npy"
    np.save(path, v)
    thr = 0.5 * (SLOW.U_quiet + SLOW.U_burst)
    out = tmp_path / "s.json"
    assert main(["patterns", str(path), "--threshold", str(thr), "--noise-sd", repr(sv),
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "bursts (hysteresis band" in text and "minimum dwell 3 steps" in text
    d = json.loads(out.read_text())
    b = burst_runs(v, thr, robust_band(sv), MIN_DWELL)
    assert d["bursts"] == b.count and d["burst_band"] == pytest.approx(2 * sv)
    m = _sim_models.make_model("uniform")
    m["parts"]["threshold"] = thr
    m["tracking_noise"] = {"observed": "velocity", "method": "given", "sigma": sv,
                           "sigma_se": 0.0, "unit": "cm/s", "variance": sv * sv,
                           "variance_se": 0.0, "shape": {"v_v": 1.0}}
    model = tmp_path / "m.json"
    model.write_text(json.dumps(m))
    capsys.readouterr()
    assert main(["patterns", str(path), "--model", str(model), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["threshold_rule"] == "model" and d["burst_band"] == pytest.approx(2 * sv)
    assert d["bursts"] == b.count
    for bad in (["--noise-sd", "-1"], ["--min-dwell", "0"]):
        assert main(["patterns", str(path), "--threshold", "4", *bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("symfall: error: ")
