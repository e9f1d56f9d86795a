"""Fault tests of symfall's input doors: each bad input is refused with one line, exit status 2.

Every test runs the command line as a user would (``python -m symfall …`` in a subprocess) and
checks the exit status, that stderr's first line starts with ``symfall: error:``, that no
traceback leaked, that the message says what is wrong and what to do, and that the input files
are byte-identical afterwards (nothing rewrites them).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

from _sim_models import make_model  # noqa: E402

from symfall.series.synthetic import benchmark_path  # noqa: E402
from symfall.errors import SymfallError  # noqa: E402
from symfall.series.arrays import series_from_arrays  # noqa: E402
from symfall.series.reading import read_series  # noqa: E402
from symfall.sweep.values import MAX_STEPS  # noqa: E402


def _symfall(*args, cwd=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "symfall", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=timeout)


def _snapshot(*paths):
    return {Path(p): Path(p).read_bytes() for p in paths}


def _refused(proc, snapshot, *words, status=2):
    """Exit status, one error line first, no traceback, the words in it, inputs untouched."""
    assert proc.returncode == status, (proc.returncode, proc.stderr)
    lines = proc.stderr.splitlines()
    assert lines and lines[0].startswith("symfall: error:"), proc.stderr
    assert "Traceback" not in proc.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])
    for path, content in snapshot.items():
        assert path.read_bytes() == content, f"{path} was changed"
    return lines[0]


# --------------------------------------------------------------------------------------------
# 1. A gap in the time column is refused before anything is allocated
# --------------------------------------------------------------------------------------------
GAP_ROW = 20_000  # the first data row (0-based) after the gap
GAP_S = 1e6


def _with_gap(src: Path, dst: Path, gap: float = GAP_S, at: int = GAP_ROW) -> Path:
    """The shipped series (its comments, header and units kept) with t jumping by ``gap`` s."""
    out, row = [], 0
    for line in src.read_text().splitlines():
        if line.startswith("#") or not line[:1].isdigit():
            out.append(line)
            continue
        t, v = line.split(",")
        if row >= at:
            t = f"{float(t) + gap:.6f}"
        out.append(f"{t},{v}")
        row += 1
    dst.write_text("\n".join(out) + "\n")
    return dst


@pytest.fixture(scope="module")
def gap_file(tmp_path_factory):
    shipped = Path(_symfall("data", "path").stdout.strip())
    assert shipped == benchmark_path()
    return _with_gap(shipped, tmp_path_factory.mktemp("gap") / "gap.csv")


def test_fit_refuses_a_long_gap_quickly_with_the_row_and_the_remedy(gap_file, tmp_path):
    snap = _snapshot(gap_file)
    out = tmp_path / "m.json"
    start = time.perf_counter()
    proc = _symfall("fit", gap_file, "-o", out)
    elapsed = time.perf_counter() - start
    line = _refused(proc, snap, "gap", "1e+06 s", "5e+07 steps", f"data row {GAP_ROW + 1}",
                    "--max-gap STEPS", "--split-gaps")
    assert elapsed < 60, elapsed
    assert not out.exists()
    assert "'t'" in line  # the column


def test_report_refuses_a_long_gap_too(gap_file, tmp_path):
    snap = _snapshot(gap_file)
    proc = _symfall("report", "--data", gap_file, "-o", tmp_path / "rep", "--quiet")
    _refused(proc, snap, "gap", "--max-gap STEPS")
    assert not (tmp_path / "rep").exists()


def test_the_gap_is_refused_before_allocating():
    t = np.r_[np.arange(1000) * 0.02, 1e6 + np.arange(1000) * 0.02]
    v = np.sin(np.arange(2000.0)) + 2
    tracemalloc.start()
    try:
        with pytest.raises(SymfallError, match="gap"):
            series_from_arrays(t, v)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 10 * 2**20, peak  # not the 400 MB of a resampled column


def test_a_huge_resampled_length_is_refused_up_front_even_with_max_gap(tmp_path):
    data = tmp_path / "huge.csv"
    data.write_text("t,v\n" + "".join(f"{i * 0.02:.2f},{2 + (i % 7) / 3}\n" for i in range(50))
                    + "".join(f"{1e12 + i * 0.02:.2f},{2 + (i % 5) / 3}\n" for i in range(50)))
    snap = _snapshot(data)
    proc = _symfall("fit", data, "-o", tmp_path / "m.json", "--max-gap", "1e20")
    _refused(proc, snap, "GiB of memory")
    t = np.r_[np.arange(50) * 0.02, 1e12 + np.arange(50) * 0.02]
    with pytest.raises(SymfallError, match="memory"):
        series_from_arrays(t, np.sin(t) + 2, max_gap=float("inf"))


def test_max_gap_allows_a_gap_and_the_default_is_one_hundred_steps(tmp_path):
    from symfall.vocabulary import MAX_GAP_STEPS

    assert MAX_GAP_STEPS == 100
    v = 3 + np.sin(np.arange(400) / 7.0)
    t = np.arange(400) * 0.5
    t[200:] += 0.5 * 150  # a gap of 151 steps
    with pytest.raises(SymfallError, match="--max-gap"):
        series_from_arrays(t, v)
    with pytest.warns(UserWarning, match="resampled"):
        s = series_from_arrays(t, v, max_gap=200)
    assert s.resampled and s.n == 400 + 150
    t2 = np.arange(400) * 0.5
    t2[200:] += 0.5 * 50  # 51 steps: under the default, resampled as before
    with pytest.warns(UserWarning, match="resampled"):
        assert series_from_arrays(t2, v).n == 450
    data = tmp_path / "g.csv"
    data.write_text("t,v\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, v)))
    snap = _snapshot(data)
    _refused(_symfall("fit", data, "-o", tmp_path / "m.json"), snap, "151 steps", "--max-gap")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert read_series(data, max_gap=151).n == 550
    for bad in ("0", "-3", "nan", "abc"):
        _refused(_symfall("fit", data, "-o", tmp_path / "m.json", "--max-gap", bad), snap,
                 "--max-gap")
    proc = _symfall("fit", data, "-o", tmp_path / "m.json", "--max-gap", "151", "-q")
    assert proc.returncode in (0, 3), proc.stderr
    assert "Traceback" not in proc.stderr and "a gap of" not in proc.stderr


# --------------------------------------------------------------------------------------------
# 2. simulate: caps on --burn-in and --steps x --trajectories (the sweep's)
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "model.json"
    path.write_text(json.dumps(make_model("uniform"), indent=2))
    return path


@pytest.mark.parametrize("extra, words", [
    (["--burn-in", str(MAX_STEPS + 1)], ["--burn-in", f"{MAX_STEPS:.0e}"]),
    (["--burn-in", "10" * 30], ["--burn-in"]),
    (["--steps", "100000", "--trajectories", "1000000"], ["--steps", "--trajectories",
                                                           f"{MAX_STEPS:.0e}"]),
    (["--steps", "100000", "--trajectories", "1000000", "--model", "newton"],
     [f"{MAX_STEPS:.0e}"]),
])
def test_simulate_caps_burn_in_and_steps_times_trajectories(model_file, tmp_path, extra, words):
    snap = _snapshot(model_file)
    args = ["simulate", model_file, "--seed", "1", *extra]
    if "--steps" not in extra:
        args += ["--steps", "10"]
    start = time.perf_counter()
    _refused(_symfall(*args, "-o", tmp_path / "o.npy"), snap, *words)
    assert time.perf_counter() - start < 60
    assert not (tmp_path / "o.npy").exists()


def test_simulate_within_the_caps_still_runs(model_file):
    proc = _symfall("simulate", model_file, "--steps", "3", "--seed", "1", "--burn-in", "5")
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.splitlines()) == 3


# --------------------------------------------------------------------------------------------
# 3. Messages that say what is wrong and what to do
# --------------------------------------------------------------------------------------------
def test_default_columns_on_a_file_with_drops_say_which_column_and_suggest_group(tmp_path):
    rows = ["t,v,drop"]
    for drop in (1, 2):
        rows += [f"{i * 0.02:.2f},{2 + np.sin(i):.6f},{drop}" for i in range(50)]
    data = tmp_path / "drops.csv"
    data.write_text("\n".join(rows) + "\n")
    # a 'drop' column with several values is taken as the group, with a warning
    with pytest.warns(UserWarning, match=r"taking column 'drop' as the group, one trajectory per "
                      r"value \(1, 2; pass --group drop"):
        assert read_series(data).groups == ("1", "2")
    # with --group drop the same file reads
    assert read_series(data, group_col="drop").groups == ("1", "2")


def test_a_time_column_chosen_by_default_is_named_with_the_remedy(tmp_path):
    data = tmp_path / "ball.csv"  # the ball-drops layout: no column named t
    rows = ["drop,t_s,height_m,velocity_m_per_s"]
    for drop in (1, 2):
        rows += [f"{drop},{i / 15:.6f},{40 - i / 10:.4f},{-i / 3:.4f}" for i in range(30)]
    data.write_text("\n".join(rows) + "\n")
    # tracker files: never 'drop' as the time; t_s and velocity_m_per_s by name, 'drop' the group
    s = read_series(data)
    assert s.columns == {"time": "t_s", "velocity": "velocity_m_per_s", "group": "drop"}
    assert s.input["group_default"] and s.groups == ("1", "2")


def test_a_plain_non_increasing_time_still_says_so(tmp_path):
    data = tmp_path / "back.csv"
    data.write_text("t,v\n0,1\n2,2\n1,3\n3,4\n")
    snap = _snapshot(data)
    line = _refused(_symfall("fit", data, "-o", tmp_path / "m.json"), snap,
                    "time is not increasing", "data row 3")
    assert "--group" not in line  # no group-like column: no such advice


@pytest.mark.parametrize("name, content", [
    ("notes.npy", b"hello world\nthis is text\n"),
    ("notes.csv", b"hello world\nthis is text\n"),
    ("table.npy", b"name,colour\nball,red\n"),
])
def test_patterns_on_a_text_file_says_it_is_neither_npy_nor_csv_of_numbers(tmp_path, name,
                                                                             content):
    path = tmp_path / name
    path.write_bytes(content)
    snap = _snapshot(path)
    line = _refused(_symfall("patterns", path), snap, "neither a .npy array nor a CSV of numbers")
    assert "pickle" not in line


def test_patterns_on_a_pickled_npy_says_so_without_numpy_advice(tmp_path):
    path = tmp_path / "obj.npy"
    np.save(path, np.array([{"a": 1}, None], dtype=object), allow_pickle=True)
    snap = _snapshot(path)
    line = _refused(_symfall("patterns", path), snap, "objects")
    assert "allow_pickle" not in line and "pickle.load" not in line


@pytest.mark.parametrize("shape, words", [
    ((0, 100), ["0 trajectories", "(0, 100)"]),
    ((3, 0), ["0 samples", "(3, 0)"]),
    ((0,), ["0 samples", "(0,)"]),
])
def test_patterns_on_an_empty_array_gives_its_shape(tmp_path, shape, words):
    path = tmp_path / "empty.npy"
    np.save(path, np.zeros(shape))
    snap = _snapshot(path)
    line = _refused(_symfall("patterns", path), snap, *words)
    assert "got 100" not in line


def test_a_model_file_with_a_utf8_bom_is_read(model_file, tmp_path):
    bom = tmp_path / "bom.json"
    bom.write_bytes(b"\xef\xbb\xbf" + model_file.read_bytes())
    snap = _snapshot(bom, model_file)
    plain = _symfall("simulate", model_file, "--steps", "4", "--seed", "3")
    with_bom = _symfall("simulate", bom, "--steps", "4", "--seed", "3")
    assert plain.returncode == 0 and with_bom.returncode == 0, with_bom.stderr
    assert with_bom.stdout == plain.stdout
    assert _snapshot(bom, model_file) == snap


def test_a_csv_with_a_utf8_bom_is_read_by_fit_and_patterns(tmp_path):
    rng = np.random.default_rng(0)
    x = 3 + rng.standard_normal((2, 64))
    text = "step,traj_0,traj_1\n" + "".join(f"{i},{float(a)!r},{float(b)!r}\n"
                                           for i, (a, b) in enumerate(x.T))
    plain, bom = tmp_path / "plain.csv", tmp_path / "bom.csv"
    plain.write_text(text)
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())
    snap = _snapshot(plain, bom)
    a = _symfall("patterns", plain, "--json")
    b = _symfall("patterns", bom, "--json")
    assert a.returncode == 0 and b.returncode == 0, b.stderr
    da, db = json.loads(a.stdout), json.loads(b.stdout)
    assert db["runs"] == 2 and {k: v for k, v in db.items() if k != "source"} == {
        k: v for k, v in da.items() if k != "source"}
    series = "t,v\n" + "".join(f"{i * 0.02:.2f},{float(v)!r}\n" for i, v in enumerate(x[0]))
    (tmp_path / "s.csv").write_text(series)
    (tmp_path / "sb.csv").write_bytes(b"\xef\xbb\xbf" + series.encode())
    assert np.array_equal(read_series(tmp_path / "s.csv").v, read_series(tmp_path / "sb.csv").v)
    assert read_series(tmp_path / "sb.csv").columns["time"] == "t"
    assert _snapshot(plain, bom) == snap


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-16-be"])
@pytest.mark.parametrize("command", ["fit", "patterns", "report"])
def test_a_utf16_csv_is_named_as_such(tmp_path, encoding, command):
    text = "t,v\n" + "".join(f"{i * 0.02:.2f},{2 + np.sin(i):.6f}\n" for i in range(200))
    data = tmp_path / "u16.csv"
    data.write_bytes(text.encode(encoding))
    snap = _snapshot(data)
    args = {"fit": ["fit", data, "-o", tmp_path / "m.json"],
            "patterns": ["patterns", data],
            "report": ["report", "--data", data, "-o", tmp_path / "rep", "--quiet"]}[command]
    line = _refused(_symfall(*args), snap, "looks like UTF-16 text", "save it as UTF-8")
    assert "binary" not in line
