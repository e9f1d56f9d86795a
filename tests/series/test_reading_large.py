"""A large table is read the same with and without pyarrow: the same Series, bit for bit, and
the same messages (the fast reader hands every irregular table to numpy's)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from symfall.errors import SymfallError
from symfall.series.reading import read_series

import pyarrow.csv  # noqa: E402,F401 - the large-file reader these tests exercise

N = 60_000  # > 1 MiB of text: large enough for the pyarrow reader


def _without_pyarrow(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.csv", None)


def _same(a, b):
    for name in ("t", "v", "group_index"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
    assert a.to_dict() == b.to_dict()


def _both(path, monkeypatch, **kw):
    fast = read_series(path, **kw)
    with monkeypatch.context() as m:
        _without_pyarrow(m)
        slow = read_series(path, **kw)
    _same(fast, slow)
    return fast


def _lines(rng, fmt):
    t = np.arange(N) * 0.01
    v = 2.0 + rng.normal(size=N) * 10.0 ** rng.integers(-8, 8, size=N)
    return [fmt(a, b) for a, b in zip(t.tolist(), v.tolist())]


@pytest.mark.parametrize("fmt,sep", [
    (lambda t, v: f"{t!r},{v!r}", ","),
    (lambda t, v: f"{t:.6f};{v:.9e}", ";"),
    (lambda t, v: f"{t:.4f}\t{v:.17g}", "\t"),
])
def test_numbers_are_read_to_the_same_doubles(tmp_path, monkeypatch, fmt, sep):
    rng = np.random.default_rng(len(sep))
    p = tmp_path / "big.csv"
    p.write_text("# units: t in ms, v in cm/s\n" + sep.join(["t", "v"]) + "\n"
                 + "\n".join(_lines(rng, fmt)) + "\n")
    s = _both(p, monkeypatch)
    assert s.n == N and s.velocity_unit == "cm/s"


def test_group_columns_and_integer_fields_match(tmp_path, monkeypatch):
    rng = np.random.default_rng(5)
    rows = [f"{k // 1000 + 1},{k % 1000}.5,{x!r},{k}" for k, x in enumerate(rng.normal(size=N).tolist())]
    p = tmp_path / "drops.csv"
    p.write_text("drop,t,v,k\n" + "\n".join(rows) + "\n")
    s = _both(p, monkeypatch, group_col="drop")
    assert len(s.groups) == N // 1000


@pytest.mark.parametrize("bad,message", [
    ("nan", r"row\(s\) with NaN or infinite"),
    ("", r"row\(s\) with NaN or infinite"),
    ("oops", "is not numeric"),
])
def test_irregular_values_give_the_numpy_readers_message(tmp_path, monkeypatch, bad, message):
    rng = np.random.default_rng(1)
    lines = _lines(rng, lambda t, v: f"{t!r},{v!r}")
    lines[N // 2] = lines[N // 2].split(",")[0] + "," + bad
    p = tmp_path / "bad.csv"
    p.write_text("t,v\n" + "\n".join(lines) + "\n")
    with pytest.raises(SymfallError, match=message) as fast:
        read_series(p)
    with monkeypatch.context() as m:
        _without_pyarrow(m)
        with pytest.raises(SymfallError) as slow:
            read_series(p)
    assert str(fast.value) == str(slow.value)


def test_comments_ragged_lines_and_negative_zero_fall_back(tmp_path, monkeypatch):
    rng = np.random.default_rng(2)
    lines = _lines(rng, lambda t, v: f"{t!r},{v!r}")
    p = tmp_path / "c.csv"
    p.write_text("t,v\n" + "\n".join(lines[:100] + ["# a comment"] + lines[100:]) + "\n")
    _both(p, monkeypatch)
    times = [line.split(",")[0] for line in lines]
    p.write_text("t,v\n" + "\n".join(f"{x},{i % 7 - 3 if i else '-0'}" for i, x in enumerate(times))
                 + "\n")  # an integer velocity column with "-0": numpy keeps the sign
    s = read_series(p, sign="keep")
    assert s.v[0] == 0 and np.signbit(s.v[0])
    p.write_text("t,v\n" + "\n".join(lines[:-1] + [lines[-1] + ",3"]) + "\n")
    with pytest.raises(SymfallError) as fast:
        read_series(p)
    with monkeypatch.context() as m:
        _without_pyarrow(m)
        with pytest.raises(SymfallError) as slow:
            read_series(p)
    assert str(fast.value) == str(slow.value)
