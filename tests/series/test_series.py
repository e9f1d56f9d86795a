"""Reading and validating velocity series (symfall.series) and their derivatives."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import symfall
from symfall.series.differences import central_differences, derivatives, parse_smooth
from symfall.errors import SymfallError
from symfall.series.arrays import series_from_arrays
from symfall.series.reading import read_series

SHARED = Path(__file__).resolve().parents[2].parent / "shared"
DROPS = SHARED / "data" / "ball-drops-air"
needs_drops = pytest.mark.skipif(not DROPS.is_dir(), reason="../shared/data/ball-drops-air absent")


def _write(tmp_path, text, name="data.csv", mode="w"):
    p = tmp_path / name
    if mode == "wb":
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def _table(n=20, dt=0.1, sep=",", header=True, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    v = 2.0 + np.sin(t) + 0.1 * rng.normal(size=n)
    lines = [sep.join(("t", "v"))] if header else []
    lines += [sep.join((repr(float(a)), repr(float(b)))) for a, b in zip(t, v)]
    return "\n".join(lines) + "\n", t, v


@pytest.mark.parametrize("sep, name", [(",", "comma"), (";", "semicolon"), ("\t", "tab"),
                                       (" ", "whitespace"), ("   ", "whitespace")])
def test_delimiter_is_detected_and_values_read_exactly(tmp_path, sep, name):
    text, t, v = _table(sep=sep)
    s = read_series(_write(tmp_path, text))
    assert s.delimiter == name
    np.testing.assert_array_equal(s.t, t)
    np.testing.assert_array_equal(s.v, v)
    assert not s.resampled and s.sign == "keep" and s.groups == ()


def test_comments_and_blank_lines_are_skipped_and_header_is_optional(tmp_path):
    text, t, v = _table(header=False)
    text = "# a comment\n\n# another\n" + text.replace("\n", "\n# inline comment line\n", 3)
    s = read_series(_write(tmp_path, text))
    assert s.columns["time"] == "column1" and s.columns["velocity"] == "column2"
    np.testing.assert_array_equal(s.t, t)


def test_default_columns_prefer_t_and_v_then_first_two_numeric(tmp_path):
    rng = np.random.default_rng(1)
    rows = ["name,x,v,t"] + [f"a,{rng.normal()},{1 + i % 3},{i * 0.5}" for i in range(10)]
    s = read_series(_write(tmp_path, "\n".join(rows)))
    assert s.columns == {"time": "t", "velocity": "v", "group": None}
    rows = ["label,time,speed,extra"] + [f"a,{i * 0.5},{1 + i % 3},{i}" for i in range(10)]
    s = read_series(_write(tmp_path, "\n".join(rows), "b.csv"))
    assert (s.columns["time"], s.columns["velocity"]) == ("time", "speed")


def test_columns_by_name_or_position_and_unknown_column_lists_the_columns(tmp_path):
    text, t, v = _table()
    p = _write(tmp_path, text)
    s = read_series(p, time_col="1", velocity_col="v")
    np.testing.assert_array_equal(s.t, t)
    with pytest.raises(SymfallError, match=r"no velocity column 'speed'; columns are 't', 'v'"):
        read_series(p, velocity_col="speed")


def test_groups_are_contiguous_in_order_of_first_appearance_with_string_labels(tmp_path):
    rows = ["g,t,v"]
    for i in range(12):  # interleaved rows of two trajectories
        rows.append(f"{'B' if i % 2 == 0 else 'A'},{i // 2},{(i // 2) ** 2 + (10 if i % 2 else 0)}")
    s = read_series(_write(tmp_path, "\n".join(rows)), group_col="g")
    assert s.groups == ("B", "A")
    assert [sl.stop - sl.start for sl in s.segments()] == [6, 6]
    np.testing.assert_array_equal(s.v[:6], np.arange(6) ** 2)
    d = derivatives(s)
    # v = n² (+10) in each trajectory: v'' = 2 exactly, never a jump across the two
    np.testing.assert_array_equal(d.ddv, np.full(8, 2.0))
    np.testing.assert_array_equal(d.dv, np.r_[np.arange(1, 5) * 2.0, np.arange(1, 5) * 2.0])


@pytest.mark.parametrize(
    "content, mode, message",
    [
        ("", "w", "is empty"),
        ("# only a comment\n\n", "w", "is empty"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "wb", "binary"),
        ("a,b\nx,y\nz,w\n", "w", "no numeric columns"),
        ("t\n1\n2\n3\n", "w", "only one numeric column"),
        ("t,v\n", "w", "no data rows"),
        ("t,v\n0,1\n1,2,3\n", "w", "line 3 has 3 fields"),
        ("t,v\n0,1\n1,nan\n2,3\n", "w", "NaN or infinite"),
        ("t,v\n0,1\n1,inf\n2,3\n", "w", "NaN or infinite"),
        ("t,v\n0,1\n2,2\n1,3\n", "w", "time is not increasing"),
        ("t,v\n0,1\n1,2\n1,3\n", "w", "time is not increasing"),
        ("t,v\n0,4\n1,4\n2,4\n", "w", "velocity is constant"),
        ("t,v\n0,1\n1,abc\n2,3\n", "w", "velocity column 'v' is not numeric"),
    ],
)
def test_bad_files_are_refused_with_one_line(tmp_path, content, mode, message):
    p = _write(tmp_path, content, mode=mode)
    with pytest.raises(SymfallError, match=message) as info:
        read_series(p)
    assert "\n" not in str(info.value)


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(SymfallError, match="no such file"):
        read_series(tmp_path / "nope.csv")


def test_drop_nonfinite_drops_the_rows(tmp_path):
    text = "t,v\n0,1\n0.1,nan\n0.2,3\n0.3,4\n0.4,-inf\n0.5,6\n"
    with pytest.warns(UserWarning, match="resampled"):  # the dropped rows leave gaps
        s = read_series(_write(tmp_path, text), drop_nonfinite=True)
    assert s.n_dropped == 2 and s.n_raw == 6 and s.resampled
    assert np.all(np.isfinite(s.v))


def test_jitter_above_one_percent_is_resampled_onto_the_median_step(tmp_path):
    t = np.arange(30) * 0.1
    t[10:] += 0.005  # one step 5 % long
    v = 3.0 + 2.0 * t  # linear: linear interpolation reproduces it exactly
    text = "t,v\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, v))
    p = _write(tmp_path, text)
    with pytest.warns(UserWarning, match="not uniform.*resampled"):
        s = read_series(p)
    assert s.resampled and s.jitter == pytest.approx(0.05, rel=1e-6)
    assert s.dt == pytest.approx(0.1)
    np.testing.assert_allclose(np.diff(s.t), 0.1, rtol=1e-12)
    np.testing.assert_allclose(s.v, 3.0 + 2.0 * s.t, rtol=1e-12)
    with pytest.raises(SymfallError, match="not uniform"):
        read_series(p, resample=False)


def test_missing_frames_are_called_missing_frames_not_jitter_and_counted_as_filled(tmp_path):
    """Four frames missing in one gap: the warning and ``inspect`` say 4 frames missing (not a
    jitter of 400 %) and count the samples filled in, not a total beside the table's."""
    import symfall

    t = np.delete(np.arange(60) * 0.02, [20, 21, 22, 23])
    text = "t,v\n" + "\n".join(f"{a:.2f},{3.0 + b:.3f}" for a, b in zip(t, np.sin(t)))
    p = _write(tmp_path, text)
    with pytest.warns(UserWarning, match=r"4 frame\(s\) missing in 1 gap\(s\) \(the longest 5 "
                                         r"steps.*resampled.*\(4 sample\(s\) filled in\)") as rec:
        info = symfall.inspect_series(str(p))
    assert not any("jitter" in str(w.message) or "400" in str(w.message) for w in rec)
    assert any("(4 missing frame(s) filled)" in n for n in info.notes), info.notes
    assert info.series.n == 60 and "jitter" not in info.as_text()


def test_jitter_below_one_percent_is_not_resampled():
    t = np.arange(50) * 0.1
    t[20:] += 0.0005  # 0.5 %
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = series_from_arrays(t, np.sin(t))
    assert not s.resampled
    np.testing.assert_array_equal(s.t, t)


def test_mostly_negative_velocities_are_flipped_unless_kept():
    t = np.arange(20.0)
    v = -1.0 - 0.1 * t
    with pytest.warns(UserWarning, match="speed -v"):
        s = series_from_arrays(t, v)
    assert s.sign == "flipped"
    np.testing.assert_array_equal(s.v, -v)
    s = series_from_arrays(t, v, sign="keep")
    assert s.sign == "keep"
    np.testing.assert_array_equal(s.v, v)
    assert series_from_arrays(t, -v).sign == "keep"


@settings(max_examples=40, deadline=None)
@given(a=st.floats(-100, 100), b=st.floats(-10, 10), c=st.floats(-1, 1), n=st.integers(3, 60))
def test_central_differences_are_exact_on_quadratics(a, b, c, n):
    k = np.arange(n, dtype=float)
    v = a + b * k + c * k**2
    dv, ddv = central_differences(v)
    tol = 1e-9 * (abs(a) + abs(b) * n + abs(c) * n * n + 1)
    np.testing.assert_allclose(dv, b + 2 * c * k[1:-1], atol=tol)
    np.testing.assert_allclose(ddv, 2 * c, atol=tol)


def test_savgol_smoothing_preserves_a_quadratic_and_per_second_values():
    t = np.arange(40) * 0.5
    v = 1.0 + 0.3 * t + 0.02 * t**2
    s = series_from_arrays(t, v)
    raw, smooth = derivatives(s), derivatives(s, parse_smooth("7,2"))
    np.testing.assert_allclose(smooth.ddv, raw.ddv, atol=1e-10)
    np.testing.assert_allclose(smooth.ddv_per_s2, 0.04, atol=1e-9)  # d²v/dt² = 2·0.02 m/s³
    np.testing.assert_allclose(smooth.dv_per_s, 0.3 + 0.04 * t[1:-1], atol=1e-9)
    for bad in ("6,2", "5,5", "x", "5"):
        with pytest.raises(SymfallError):
            parse_smooth(bad)
    with pytest.raises(SymfallError, match="fewer than the smoothing window"):
        derivatives(series_from_arrays(t[:5], v[:5]), (7, 2))


def test_velocity_unit_is_taken_from_the_column_name(tmp_path):
    rows = ["time_s,velocity_m_per_s"] + [f"{i},{i * i}" for i in range(5)]
    assert read_series(_write(tmp_path, "\n".join(rows))).velocity_unit == "m/s"
    rows = ["t [s];v [mm/s]"] + [f"{i};{i * i}" for i in range(5)]
    assert read_series(_write(tmp_path, "\n".join(rows), "b.csv")).velocity_unit == "mm/s"


@needs_drops
def test_real_ball_drops_are_read_flipped_and_resampled():
    files = sorted(DROPS.glob("*.csv"))
    assert len(files) >= 10
    for f in files:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            s = read_series(f, time_col="t_s", velocity_col="velocity_m_per_s", group_col="drop")
        assert s.groups == ("1", "2"), f.name
        assert s.sign == "flipped" and s.resampled, f.name
        assert np.mean(s.v > 0) > 0.9
        assert {str(w.message).split(": ", 1)[1][:8] for w in caught} >= {"sampling"}


def test_units_comment_gives_the_velocity_unit_and_converts_the_time(tmp_path):
    rows = [f"{i * 20},{1 + (i % 3) * 0.5}" for i in range(8)]
    text = "# units: t in ms, v in cm/s (downward positive)\nt,v\n" + "\n".join(rows) + "\n"
    s = read_series(_write(tmp_path, text))
    assert s.velocity_unit == "cm/s"
    np.testing.assert_array_equal(s.t, np.arange(8) * 20 / 1000)  # ms → s, exactly t/1000
    assert s.dt == pytest.approx(0.02, rel=1e-12) and s.to_dict()["units"]["time"] == "s"
    # "Units:" or "units:", items split at commas or semicolons, columns named case-insensitively
    text = "# Units: Time in min; Speed in m/s\ntime,speed\n" + "\n".join(rows) + "\n"
    s = read_series(_write(tmp_path, text, "b.csv"))
    assert s.velocity_unit == "m/s"
    np.testing.assert_array_equal(s.t, np.arange(8) * 20 * 60.0)
    # a time column in brackets or with a unit suffix is converted too; no statement: seconds
    for header, scale in (("t [ms],v", 1e-3), ("time_ms,v", 1e-3), ("t_s,v", 1.0), ("t,v", 1.0)):
        s = read_series(_write(tmp_path, header + "\n" + "\n".join(rows) + "\n", "c.csv"))
        np.testing.assert_allclose(s.t, np.arange(8) * 20 * scale, rtol=1e-15)
        assert s.velocity_unit == "unknown"


def test_a_stated_time_unit_that_is_not_a_time_is_refused(tmp_path):
    rows = "\n".join(f"{i},{1 + (i % 3) * 0.5}" for i in range(8))
    for text in (f"# units: t in frames, v in px/frame\nt,v\n{rows}\n", f"t [m],v\n{rows}\n"):
        with pytest.raises(SymfallError, match="not a time unit"):
            read_series(_write(tmp_path, text))


def test_shipped_benchmark_declares_cm_per_s():
    from symfall.series.synthetic import benchmark_path

    s = read_series(benchmark_path())
    assert s.velocity_unit == "cm/s" and s.to_dict()["units"] == {"time": "s", "velocity": "cm/s"}


@pytest.mark.parametrize("thing", [np.arange(3.0), {"t": [0.0, 0.1], "v": [1.0, 2.0]}, 3.5, None])
def test_read_series_given_no_path_says_where_a_table_goes(thing):
    """read_series reads files: anything else is one SymfallError naming the doors that take
    a table (a DataFrame was a TypeError from deep inside pathlib)."""
    with pytest.raises(SymfallError, match="reads a file .*series_from_data.*symfall.fit"):
        read_series(thing)


def test_series_from_data_takes_the_fits_names_for_the_columns_and_refuses_others():
    """time_col/velocity_col/position_col/group_col are the fit's names of t/v/position/groups
    (one vocabulary); a misspelt keyword is a SymfallError naming the nearest option, not a
    TypeError from inside."""
    import pandas as pd

    rng = np.random.default_rng(0)
    df = pd.DataFrame({"time": np.arange(200) * 0.02, "vel": rng.normal(size=200),
                       "y": np.cumsum(rng.normal(size=200)), "drop": np.repeat([0, 1], 100)})
    a = symfall.series_from_data(df, "time", v="vel", groups="drop")
    b = symfall.series_from_data(df, time_col="time", velocity_col="vel", group_col="drop")
    np.testing.assert_array_equal(a.v, b.v)
    np.testing.assert_array_equal(a.group_index, b.group_index)
    p = symfall.series_from_data(df, time_col="time", position_col="y", unit="px")
    q = symfall.series_from_data(df, "time", v="y", position=True, unit="px")
    np.testing.assert_array_equal(p.v, q.v)
    with pytest.raises(SymfallError, match="did you mean 'velocity_col'"):
        symfall.series_from_data(df, time_col="time", velocty_col="vel")
    with pytest.raises(SymfallError, match="not both"):
        symfall.series_from_data(df, "t", time_col="time", v="vel")
    with pytest.raises(SymfallError, match="give t= or time_col="):  # arrays beside a name
        symfall.series_from_data(df["vel"].to_numpy(), df["time"].to_numpy(), time_col="time")
    with pytest.raises(SymfallError, match="give groups= or group_col="):
        symfall.series_from_data(df, "time", v="vel", groups="x", group_col="drop")
