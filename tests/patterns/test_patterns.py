"""Pattern statistics: known answers, the chunked == in-memory law, W1 against scipy, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import wasserstein_distance

from symfall.cli import main
from symfall.errors import SymfallError
from symfall.patterns.otsu import otsu_threshold
from symfall.patterns.statistics import pattern_statistics
from symfall.patterns.trajectories import load_trajectory
from symfall.patterns.wasserstein import wasserstein1_samples


def _ar1(n, phi=0.8, seed=0, m=None):
    rng = np.random.default_rng(seed)
    shape = (n,) if m is None else (m, n)
    e = rng.standard_normal(shape)
    x = np.empty(shape)
    x[..., 0] = e[..., 0]
    for i in range(1, n):
        x[..., i] = phi * x[..., i - 1] + e[..., i]
    return 3.0 + x


def _acf_direct(x, max_lag=10):
    """γ(k)/γ(0), γ(k) = mean over within-run pairs of (x_n − x̄)(x_{n+k} − x̄)."""
    x = np.atleast_2d(x)
    mu = x.mean()
    out = []
    for k in range(max_lag + 1):
        prods = [(r[: r.size - k] - mu) * (r[k:] - mu) for r in x]
        out.append(np.concatenate(prods).mean())
    return np.array(out) / out[0]


# ---- known answers ------------------------------------------------------------------------
KNOWN = np.array([0, 5, 5, 0, 5, 0, 0, 5, 5, 5], dtype=float)


@pytest.mark.parametrize("chunk", [1, 2, 3, 4, 10])
def test_excursions_known_answer_whatever_the_chunking(chunk):
    s = pattern_statistics(KNOWN, threshold=4.5, max_lag=2, windows=2, chunk=chunk)
    assert s.excursions == 3                   # runs of length 2, 1, 3
    assert s.share_above == pytest.approx(0.6)
    assert s.excursion_mean_duration == pytest.approx(2.0)
    assert s.excursion_rate == pytest.approx(300.0)   # 3 per 10 steps
    assert s.window_shares.tolist() == [[0.6, 0.6]]


def test_an_excursion_does_not_continue_into_the_next_run():
    traj = np.array([[0, 0, 0, 5, 5], [5, 5, 0, 0, 0]], dtype=float)
    s = pattern_statistics(traj, threshold=1.0, max_lag=2, windows=1, chunk=2)
    assert s.excursions == 2 and s.excursion_mean_duration == 2.0


def test_no_excursion_gives_nan_duration_and_null_in_json():
    s = pattern_statistics(np.zeros(20) + np.arange(20) * 1e-3, threshold=10.0)
    assert s.excursions == 0 and np.isnan(s.excursion_mean_duration)
    d = s.to_dict()
    assert d["excursion_mean_duration_steps"] is None
    json.dumps(d, allow_nan=False)


def test_mean_variance_and_acf_equal_direct_formulas():
    x = _ar1(3000, seed=1)
    s = pattern_statistics(x, threshold=4.0)
    assert s.mean == pytest.approx(x.mean(), rel=1e-12)
    assert s.variance == pytest.approx(x.var(), rel=1e-10)
    assert np.allclose(s.acf, _acf_direct(x), rtol=1e-9, atol=1e-12)
    # AR(1) with φ = 0.8: lag-k correlation φ^k; the estimator's standard error at lag 1 is
    # about sqrt((1 − φ²)/n) ≈ 0.011 for n = 3000: allow 4 standard errors.
    assert abs(s.acf[1] - 0.8) < 4 * np.sqrt((1 - 0.64) / 3000)


def test_windows_and_runs_spread_known_answer():
    # nine windows of 10 steps whose levels are 0, 1, …, 8 (constant inside each window)
    traj = np.repeat(np.arange(9.0), 10)
    s = pattern_statistics(traj, threshold=4.5, windows=9, chunk=7)
    assert np.allclose(s.window_means, np.arange(9.0)[None, :])
    assert np.allclose(s.window_variances, 0.0)
    assert s.window_spread["mean"] == pytest.approx(np.std(np.arange(9.0), ddof=1))
    assert s.run_spread is None
    runs = np.stack([traj, traj + 1.0, traj + 2.0])
    r = pattern_statistics(runs, threshold=4.5, windows=9)
    assert np.allclose(r.run_means, [4.0, 5.0, 6.0])
    assert r.run_spread["mean"] == pytest.approx(1.0)
    assert r.run_spread["variance"] == pytest.approx(0.0, abs=1e-12)


def test_default_threshold_is_otsu_and_finds_the_gap():
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(2, 0.5, 9700), rng.normal(7, 0.5, 300)])
    s = pattern_statistics(x)
    assert s.threshold_rule == "otsu"
    assert 3.5 < s.threshold < 5.5
    assert 3.5 < otsu_threshold(x) < 5.5
    assert s.share_above == pytest.approx(0.03, abs=0.002)


# ---- the chunked == in-memory law -----------------------------------------------------------
TRAJ_1D = _ar1(1500, seed=2)
TRAJ_2D = _ar1(400, seed=3, m=3)
TARGET = np.random.default_rng(4).normal(3, 1.5, 700)


def _same(a, b):
    assert a.excursions == b.excursions and a.share_above == b.share_above
    assert a.threshold == b.threshold and a.w1 == b.w1
    assert a.mean == pytest.approx(b.mean, rel=1e-12, abs=1e-12)
    assert a.variance == pytest.approx(b.variance, rel=1e-10)
    assert np.allclose(a.acf, b.acf, rtol=1e-9, atol=1e-12)
    for name in ("window_means", "window_variances", "window_shares", "run_means",
                 "run_variances", "run_shares", "run_lag1"):
        assert np.allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-12), name


@settings(max_examples=40, deadline=None)
@given(chunk=st.integers(1, 1600), windows=st.integers(1, 20), two_d=st.booleans(),
       otsu=st.booleans())
def test_chunked_equals_in_memory(chunk, windows, two_d, otsu):
    traj = TRAJ_2D if two_d else TRAJ_1D
    thr = None if otsu else 3.7
    whole = pattern_statistics(traj, threshold=thr, target=TARGET, windows=windows,
                               chunk=traj.size)
    parts = pattern_statistics(traj, threshold=thr, target=TARGET, windows=windows, chunk=chunk)
    _same(parts, whole)


def test_memory_mapped_npy_path_equals_the_array(tmp_path):
    path = tmp_path / "traj.npy"
    np.save(path, TRAJ_2D)
    arr = load_trajectory(path)
    assert isinstance(arr, np.memmap)
    _same(pattern_statistics(path, threshold=3.7, target=TARGET, chunk=64),
          pattern_statistics(TRAJ_2D, threshold=3.7, target=TARGET))


# ---- W1 -----------------------------------------------------------------------------------------
@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-100, 100), min_size=1, max_size=60),
       st.lists(st.floats(-100, 100), min_size=1, max_size=60))
def test_exact_sample_w1_equals_scipy(a, b):
    assert wasserstein1_samples(a, b) == pytest.approx(wasserstein_distance(a, b), rel=1e-9,
                                                       abs=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_grid_w1_within_its_stated_error_of_scipy(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(2, 1, 5000)
    y = rng.gamma(3.0, 1.0, 3000)
    s = pattern_statistics(x, threshold=3.0, target=y, bins=512)
    assert abs(s.w1 - wasserstein_distance(x, y)) <= 2 * s.w1_bin_width


class _UniformCdf:
    """Uniform(0, 1), a target given by its cdf."""

    @staticmethod
    def cdf(v):
        return np.clip(np.asarray(v, dtype=float), 0.0, 1.0)


def _w1_to_uniform_exact(x):
    """∫_0^1 |F_n(v) − v| dv for a sample in [0, 1], piece by piece."""
    xs = np.concatenate([[0.0], np.sort(x), [1.0]])
    total = 0.0
    for i in range(xs.size - 1):
        a, b, c = xs[i], xs[i + 1], i / x.size  # F_n = c on [a, b)
        if c <= a:
            total += 0.5 * ((b - c) ** 2 - (a - c) ** 2)
        elif c >= b:
            total += 0.5 * ((c - a) ** 2 - (c - b) ** 2)
        else:
            total += 0.5 * ((c - a) ** 2 + (b - c) ** 2)
    return total


def test_grid_w1_against_a_cdf_target_within_its_stated_error():
    x = np.random.default_rng(5).beta(2.0, 3.0, 4000)
    s = pattern_statistics(x, threshold=0.5, target=_UniformCdf(), bins=1024)
    assert abs(s.w1 - _w1_to_uniform_exact(x)) <= 2 * s.w1_bin_width


def test_w1_to_a_superposition_of_its_own_sample_is_small():
    from symfall.mixtures.superposition import Superposition
    from symfall.mixtures.families import Uniform

    mix = Superposition(0.9683, Uniform(0.547, 3.5392), Uniform(5.461, 8.5577))
    x = mix.sample(20000, np.random.default_rng(0))
    s = pattern_statistics(x, threshold=4.5, target=mix)
    # W1 of an empirical law of n iid draws is O(n^-1/2) times the spread (about 1.2 here):
    # 0.05 is several times its typical size 1.2/sqrt(20000) ≈ 0.009
    assert s.w1 < 0.05
    far = pattern_statistics(x + 1.0, threshold=4.5, target=mix)
    assert far.w1 == pytest.approx(1.0, abs=0.05)


# ---- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize("bad, match", [
    (np.array([1.0, np.nan] * 10), "non-finite"),
    (np.zeros((2, 2, 20)), "shape"),
    (np.arange(5.0), "at least"),
    (np.array(["a"] * 20), "numeric"),
])
def test_bad_trajectories_are_refused(bad, match):
    with pytest.raises(SymfallError, match=match):
        pattern_statistics(bad, threshold=1.0)


def test_bad_options_are_refused():
    x = np.arange(50.0)
    for kw in ({"chunk": 0}, {"windows": 51}, {"bins": 1}, {"threshold": np.inf},
               {"threshold": "x"}, {"chunk": 2.5}):
        with pytest.raises(SymfallError):
            pattern_statistics(x, **kw)


# ---- files and the command line ---------------------------------------------------------------
def test_reads_the_csv_that_simulate_writes(tmp_path):
    path = tmp_path / "t.csv"
    rows = "\n".join(f"{i},{a!r},{b!r}" for i, (a, b) in enumerate(TRAJ_2D[:2].T.tolist()))
    path.write_text("step,traj_0,traj_1\n" + rows + "\n")
    arr = load_trajectory(path)
    assert arr.shape == (2, TRAJ_2D.shape[1])
    assert np.array_equal(arr, TRAJ_2D[:2])


def test_cli_json_on_an_npy_file(tmp_path, capsys):
    path = tmp_path / "traj.npy"
    np.save(path, TRAJ_2D)
    out = tmp_path / "p.json"
    assert main(["patterns", str(path), "--json", "--threshold", "3.7", "-o", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert json.loads(out.read_text()) == printed
    assert printed["runs"] == 3 and printed["threshold"] == 3.7
    assert len(printed["acf"]) == 11 and printed["run_spread"] is not None


def test_cli_default_input_is_the_benchmark_series(capsys):
    assert main(["patterns"]) == 0
    text = capsys.readouterr().out
    assert "1 x 40000 steps" in text and "otsu" in text


@pytest.mark.parametrize("content, name", [
    (b"", "empty.csv"), (b"\x00\x01\x02", "bin.csv"), (b"v\n1\nnan\n" + b"1\n" * 20, "nan.csv"),
    (b"1,2\n", "short.csv"), (b"1\n2\n", "x.dat"),
])
def test_cli_bad_files_are_one_line_exit_2_and_write_nothing(tmp_path, capsys, content, name):
    path = tmp_path / name
    path.write_bytes(content)
    out = tmp_path / "out.json"
    assert main(["patterns", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:")
    assert not out.exists()


def test_cli_missing_file_and_bad_model(tmp_path, capsys):
    assert main(["patterns", str(tmp_path / "none.npy")]) == 2
    bad = tmp_path / "m.json"
    bad.write_text("{not json")
    assert main(["patterns", "--model", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("symfall: error:") for e in err)


@pytest.mark.slow
def test_cli_with_a_model_uses_its_threshold_and_mixture(tmp_path, capsys):
    from symfall.series.synthetic import benchmark_path

    model = tmp_path / "model.json"
    assert main(["fit", str(benchmark_path()), "--terms", "paper", "--alpha", "0",
                 "-o", str(model)]) == 0
    assert main(["match", "--model", str(model), "--family", "wigner"]) == 0
    capsys.readouterr()
    assert main(["patterns", "--model", str(model), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    parts = json.loads(model.read_text())["parts"]
    assert d["threshold_rule"] == "model" and d["threshold"] == parts["threshold"]
    # the fit's parts are taken on the samples with both neighbours (n − 2 of them), ours on all
    # n = 40000: the shares differ by at most 2 samples' worth
    assert d["share_above"] == pytest.approx(1 - parts["weight"], abs=2.5 / 40000)
    assert d["w1"] is not None and 0 < d["w1"] < 0.5
