"""Review of the tracked input: positions never taken for a velocity under --scale,
--fps refused on a time in seconds, units stated twice refused, a pandas Series' name never a
unit, fit_series given a DataFrame, and the likely group column named in the error."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import _tracking_fixtures as fx
import symfall
from symfall.errors import SymfallError
from symfall.series.frames import series_from_data
from symfall.series.reading import read_series

FIX = fx.fixtures()


def _quiet(fn, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kw)


def _columns(text: str, skip: int = 0) -> dict:
    """A CSV fixture's text as a mapping of float columns (what a DataFrame holds)."""
    lines = text.strip().splitlines()[skip:]
    names = lines[0].split(",")
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return {name: rows[:, j] for j, name in enumerate(names)}


# -- 1. positions taken for a velocity once --scale is given ---------------------------------
@pytest.mark.parametrize("name, extra", [("tracker-t-y.csv", {}),
                                         ("trackpy.csv", {"fps": fx.FPS})])
def test_scale_without_a_position_column_never_takes_positions_for_a_velocity(name, extra):
    with pytest.raises(SymfallError, match="as a position does.*--position-col y.*never "
                                           "positions"):
        _quiet(read_series, fx.DATA / name, scale="0.0125cm", **extra)
    with pytest.raises(SymfallError, match="never positions"):  # even when named explicitly
        _quiet(read_series, fx.DATA / name, velocity_col="y", scale="0.0125cm", **extra)


def test_scale_still_converts_a_velocity_in_pixels_per_second(tmp_path):
    rows = "\n".join(f"{i * 0.02:.2f},{100 + 10 * np.sin(i)}" for i in range(40))
    p = tmp_path / "v.csv"
    for header in ("t,v", "t,speed_px_s", "t,column2\n# units: column2 in px/s"):
        p.write_text(f"{header}\n{rows}\n")
        s = read_series(p, scale="0.0125cm")
        assert s.velocity_unit == "cm/s"
        assert s.v[1] == pytest.approx((100 + 10 * np.sin(1)) * 0.0125, rel=1e-12)


def test_a_dataframe_of_positions_is_refused_as_a_velocity():
    frame = _columns(FIX["tracker-t-y.csv"][0], skip=1)
    with pytest.raises(SymfallError, match="as a position does.*position_col="):
        _quiet(symfall.fit, frame)
    with pytest.raises(SymfallError, match="never positions"):
        _quiet(symfall.SoftLasso().fit, frame, time_col="t", velocity_col="y", scale="0.0125cm")
    with pytest.warns(UserWarning, match="as a position does"):  # named, no scale: a warning
        series_from_data(frame, t="t", v="y", sign="keep")
    s = _quiet(series_from_data, frame, t="t", v="y", position=True, scale="0.0125cm")
    assert s.velocity_unit == "cm/s"
    assert np.median(s.v) == pytest.approx(np.median(fx.central_truth(
        FIX["tracker-t-y.csv"][1]["v"])), rel=1e-3)


# -- 2. --fps on a time in seconds -----------------------------------------------------------
def test_fps_on_a_time_that_is_not_a_frame_count_is_refused():
    with pytest.raises(SymfallError, match=r"time column 't' holds 0\.02 .*not a whole number "
                                           r"of frames.*drop --fps"):
        _quiet(read_series, fx.DATA / "tracker-t-y.csv", position_col="y", scale="0.0125cm",
               fps=fx.FPS)
    frame = _columns(FIX["tracker-t-y.csv"][0], skip=1)
    with pytest.raises(SymfallError, match="not a whole number of frames"):
        _quiet(series_from_data, frame, t="t", v="y", position=True, scale="0.0125cm", fps=50)
    with pytest.raises(SymfallError, match="not a whole number of frames"):
        series_from_data(np.sin(np.arange(30.0)), np.arange(30) / 50, fps=50)
    s = _quiet(read_series, fx.DATA / "tracker-frame-y.csv", position_col="y", scale="0.0125cm",
               fps=fx.FPS)  # whole frames: read
    assert s.dt == pytest.approx(fx.DT, rel=1e-12)


# -- 3. a unit stated twice ------------------------------------------------------------------
def test_scale_on_positions_already_in_a_length_is_refused(tmp_path):
    rows = "\n".join(f"{i * 0.02:.2f},{-3.0 * i + np.sin(i)}" for i in range(40))
    p = tmp_path / "y.csv"
    p.write_text(f"t,y_mm\n{rows}\n")
    with pytest.raises(SymfallError, match="position 'y_mm' is in 'mm' already.*drop --scale"):
        read_series(p, position_col="y_mm", scale="0.0125cm")
    with pytest.raises(SymfallError, match="in 'mm' already"):
        series_from_data(_columns(p.read_text()), v="y_mm", position=True, scale="0.0125cm")
    assert _quiet(read_series, p, position_col="y_mm").velocity_unit == "mm/s"
    p.write_text(f"t,y_px\n{rows}\n")  # pixels: the scale is what they need
    assert _quiet(read_series, p, position_col="y_px", scale="0.0125cm").velocity_unit == "cm/s"


@pytest.mark.parametrize("header", ["t,v_px", "t,v [mm]", "t,v\n# units: v in px"])
def test_a_velocity_stated_in_a_length_only_is_refused(tmp_path, header):
    rows = "\n".join(f"{i * 0.02:.2f},{100 + 10 * np.sin(i)}" for i in range(40))
    p = tmp_path / "v.csv"
    p.write_text(f"{header}\n{rows}\n")
    for scale in (None, "0.0125cm"):
        with pytest.raises(SymfallError, match="states a length only.*per second or per frame"
                                               ".*/s' line"):
            read_series(p, scale=scale)
    if "#" not in header:
        with pytest.raises(SymfallError, match="states a length only"):
            series_from_data(_columns(p.read_text()), scale="0.0125cm")
    p.write_text(f"t,v_px\n# units: v_px in px/s\n{rows}\n")  # stated: read
    assert read_series(p, scale="0.0125cm").velocity_unit == "cm/s"


# -- 4. a pandas Series' name is a label, never a unit ---------------------------------------
def test_a_pandas_series_name_never_sets_a_unit():
    import pandas as pd
    t = np.arange(200) * 0.02
    v = 1.0 + 0.1 * np.sin(np.arange(200))
    df = pd.DataFrame({"time_ms": t * 1000, "v_cm_s": v})
    s = series_from_data(df.v_cm_s, df.time_ms / 1000)
    assert s.dt == pytest.approx(0.02, rel=1e-9) and s.velocity_unit == "unknown"
    assert series_from_data(df.v_cm_s, df.time_ms / 1000, unit="cm/s").velocity_unit == "cm/s"
    table = series_from_data(df)  # columns of a DataFrame do state units
    assert table.dt == pytest.approx(0.02, rel=1e-9) and table.velocity_unit == "cm/s"
    y = pd.Series(np.cumsum(v) * 0.02, name="y_mm")
    with pytest.raises(SymfallError, match="no length unit is stated"):
        series_from_data(y, pd.Series(t, name="t"), position=True)


# -- 6. estimate given a DataFrame ------------------------------------------------------------
def test_estimate_given_a_table_points_to_fit():
    assert not hasattr(symfall, "fit_series")  # one core, one front door
    with pytest.raises(SymfallError, match="got ndarray"):
        symfall.estimate(np.arange(5.0))
    with pytest.raises(SymfallError, match="estimate takes a symfall Series.*got dict.*symfall.fit"):
        symfall.estimate({"t": np.arange(5.0), "v": np.arange(5.0)})


# -- 7. the likely group column named ---------------------------------------------------------
def test_a_group_column_of_another_name_is_named_not_used(tmp_path):
    text = FIX["drops-ms.csv"][0].replace("time_ms,v_cm_s,drop", "time_ms,v_cm_s,sphere")
    p = tmp_path / "sphere.csv"
    p.write_text(text)
    with pytest.raises(SymfallError, match="time is not increasing.*column 'sphere' is constant "
                                           "on each run.*pass --group sphere "
                                           r"\(group_col='sphere' in Python\)$"):
        read_series(p)
    with pytest.raises(SymfallError, match=r"--group sphere \(group_col='sphere' in Python\)$"):
        read_series(p, position_col="v_cm_s", scale="1cm")  # (positions: the same hint)
    with pytest.raises(SymfallError, match="pass group_col='sphere'$"):
        series_from_data(_columns(text))
    # what the message suggests works, in both spellings of the option
    assert series_from_data(_columns(text), group_col="sphere").n_groups == 3
    assert series_from_data(_columns(text), groups="sphere").n_groups == 3
    assert read_series(p, group="sphere").n_groups == 3
    # a column that also changes within a run of increasing time is not named
    lines = text.splitlines()
    lines[0] += ",n"
    lines[1:] = [f"{line},{k // 7}" for k, line in enumerate(lines[1:])]
    q = tmp_path / "runs.csv"
    q.write_text("\n".join(",".join(f for j, f in enumerate(line.split(",")) if j != 2)
                           for line in lines) + "\n")
    with pytest.raises(SymfallError, match="time is not increasing") as err:
        read_series(q)
    assert "--group" not in str(err.value)
