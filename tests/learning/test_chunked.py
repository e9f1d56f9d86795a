"""The chunked fit (symfall fit --chunk): every number of its model equals the one-shot fit's to
1e-10, on a file CI can afford read in many small chunks; the exact pieces (the median step,
numpy's pairwise sums, the split) bit for bit; what it refuses."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import symfall.learning.chunked_parts as chunked_parts
import symfall.series.noise_stream as noise_stream
from symfall.cli import main
from symfall.errors import SymfallError
from symfall.learning.chunked import estimate_stream
from symfall.learning.chunked_parts import pairwise_sum
from symfall.learning.estimator import estimate
from symfall.series.reading import read_series
from symfall.series.streaming import open_stream, order_statistic
from symfall.series.synthetic import benchmark_csv_text, generate_benchmark

SAMPLES = 60_000


@pytest.fixture(scope="module")
def series_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("chunked") / "long.csv"
    path.write_text(benchmark_csv_text(generate_benchmark(SAMPLES, seed=5)))
    return path


def _differences(a, b, path="", out=None) -> list:
    """(path, a, b) of every number that differs by more than 1e-10 relative (1e-15 absolute
    for numbers that are zero to rounding), and of every other difference."""
    out = [] if out is None else out
    if isinstance(a, dict):
        assert set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            _differences(a[k], b[k], f"{path}/{k}", out)
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _differences(x, y, f"{path}[{i}]", out)
    elif isinstance(a, float) and isinstance(b, float):
        if not (abs(a - b) <= 1e-10 * max(abs(a), abs(b)) or abs(a - b) <= 1e-15):
            out.append((path, a, b))
    elif a != b:
        out.append((path, a, b))
    return out


@pytest.mark.parametrize("noise", ["auto", "0.08cm/s"])
def test_the_chunked_fit_equals_the_one_shot_fit_to_1e_10(series_file, monkeypatch, noise):
    monkeypatch.setattr(noise_stream, "_SEGMENTS_PER_CHUNK", 100)  # many chunks of each kind
    monkeypatch.setattr(chunked_parts, "_LEAF", 1000)
    one = estimate(read_series(series_file), tracking_noise=noise).model.to_dict()
    with open_stream(series_file) as stream:
        chunked = estimate_stream(stream, chunk=1 << 12, memory_samples=10_000,
                                  tracking_noise=noise).model.to_dict()
    assert _differences(one, chunked) == []
    assert one["parts"]["split"] == chunked["parts"]["split"]  # the split bit for bit
    assert one["parts"]["threshold"] == chunked["parts"]["threshold"]
    assert chunked["diagnostics"]["tests"][0]["adf"]["nobs"] == SAMPLES - 1 - \
        chunked["diagnostics"]["tests"][0]["adf"]["lags"]


def test_the_stream_reads_what_the_reader_reads(tmp_path):
    s = generate_benchmark(5000, seed=2)
    text = "time_ms,v_cm_s\n" + "".join(
        f"{float(1000 * t)!r},{float(v)!r}\n" for t, v in zip(s.t, s.v))
    (tmp_path / "ms.csv").write_text(text)
    series = read_series(tmp_path / "ms.csv")
    with open_stream(tmp_path / "ms.csv") as stream:
        assert stream.to_dict() == series.to_dict() and stream.describe() == series.describe()
        assert np.array_equal(stream.read(0, stream.n), series.v)
        folder = stream.folder
    assert not folder.exists()  # the temporary files go with the stream


def test_the_command_writes_the_chunked_model(series_file, tmp_path, capsys):
    assert main(["fit", str(series_file), "--chunk", "8192", "-o", str(tmp_path / "m.json"),
                 "-q"]) == 0
    with open_stream(series_file) as stream:
        want = estimate_stream(stream, chunk=8192).model.to_dict()
    got = json.loads((tmp_path / "m.json").read_text())
    assert {k: v for k, v in got.items() if k != "symfall_version"} == \
        {k: v for k, v in json.loads(json.dumps(want)).items() if k != "symfall_version"}


@pytest.mark.parametrize("text, words", [
    ("t,v,drop\n" + "".join(f"{i * 0.02},{math.sin(i)},{i // 200}\n" for i in range(600)),
     "reads one trajectory"),
    ("t v\n" + "".join(f"{i * 0.02} {math.sin(i)}\n" for i in range(600)), "whitespace"),
    ("t,v\n" + "".join(f"{i * 0.02 + (0.005 if i == 300 else 0)},{math.sin(i)}\n"
                       for i in range(600)), "does not resample"),
    ("t,v\n" + "".join(f"{i * 0.02},{'nan' if i == 5 else math.sin(i)}\n" for i in range(600)),
     "finite rows only"),
    ("t,v\n" + "".join(f"{0.02 * (i if i != 9 else 7)},{math.sin(i)}\n" for i in range(600)),
     "time is not increasing"),
])
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_what_the_stream_cannot_read_is_one_line(tmp_path, text, words):
    (tmp_path / "x.csv").write_text(text)
    with pytest.raises(SymfallError, match=words):
        open_stream(tmp_path / "x.csv")
    assert not list(tmp_path.glob("symfall-tmp-*"))


def test_options_the_stream_does_not_do_are_refused(series_file, capsys):
    for option in (["--position-col", "v"], ["--trim", "auto"], ["--split-gaps"],
                   ["--smooth", "5,2", "--tracking-noise", "none"]):
        assert main(["fit", str(series_file), "--chunk", "8192", "-o", "/tmp/never.json",
                     *option]) == 2
        err = capsys.readouterr().err
        assert err.startswith("symfall: error: ") and err.count("\n") == 1, err


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=3000), st.integers(1, 4))
def test_the_order_statistic_is_exact(tmp_path_factory, values, repeat):
    x = np.repeat(np.array(values), repeat)
    path = tmp_path_factory.mktemp("order") / "x.f64"
    x.tofile(path)
    for rank in sorted({0, x.size // 2, x.size - 1}):
        assert order_statistic(path, x.size, rank, limit=16) == np.partition(x, rank)[rank]


@pytest.mark.parametrize("n", [1, 7, 128, 129, 1000, 4097, 100_003])
def test_the_pairwise_sum_is_numpys_bit_for_bit(monkeypatch, n):
    monkeypatch.setattr(chunked_parts, "_LEAF", 64)
    x = np.random.default_rng(n).standard_normal(n) * 10.0 ** np.random.default_rng(1).integers(
        -8, 8, n)
    assert pairwise_sum(n, lambda lo, hi: float(x[lo:hi].sum())) == float(x.sum())
