"""Tracked input: positions, frames, scale, units from names, Tracker and
trackpy files, groups by default, and trimming the release transient."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

import _tracking_fixtures as fx
from symfall.cli import main
from symfall.errors import SymfallError
from symfall.learning.stationarity import stationarity
from symfall.series.arrays import series_from_arrays
from symfall.series.reading import read_series
from symfall.series.trimming import TRIM_BAND, steady_start, trim_series
from symfall.series.units import parse_scale

FIX = fx.fixtures()
#: Largest velocity error [cm/s] from positions printed to 10^-Y_DECIMALS px: two positions, each
#: within half a unit of the last digit, over 2 dt, times the scale.
V_ROUNDING = 2 * 0.5 * 10.0 ** -fx.Y_DECIMALS / (2 * fx.DT) * fx.SCALE_CM * (1 + 1e-9)


def _read(name, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = read_series(fx.DATA / name, **kw)
    return s, [str(w.message) for w in caught]


def test_fixture_files_are_what_the_generator_writes():
    for name, (text, _) in FIX.items():
        assert (fx.DATA / name).read_text() == text, f"regenerate: python {fx.__file__}"


@pytest.mark.parametrize("name, extra", [("tracker-t-y.csv", {}),
                                         ("tracker-frame-y.csv", {"fps": fx.FPS})])
def test_tracker_export_positions_give_the_known_velocity(name, extra):
    s, caught = _read(name, position_col="y", scale="0.0125cm", **extra)
    assert sum("skipped 1 leading line" in m and "mass A" in m for m in caught) == 1
    assert any("fitting the speed -v" in m for m in caught)  # y up: the fall is negative
    truth = fx.central_truth(FIX[name][1]["v"])
    assert s.sign == "flipped" and s.velocity_unit == "cm/s"
    assert s.dt == pytest.approx(fx.DT, rel=1e-12) and s.n == truth.size
    assert np.max(np.abs(s.v - truth)) <= V_ROUNDING
    rec = s.input
    assert rec["metadata_lines"] == 1 and rec["position_column"] == "y"
    assert rec["scale"] == {"value": 0.0125, "unit": "cm"}
    assert rec["time_unit"] == ("frames" if extra else "s")
    assert s.to_dict()["input"]["read_options"]["position_col"] == "y"


@pytest.mark.filterwarnings("ignore:.*skipped 1 leading line")
def test_frames_without_fps_are_refused_not_read_as_seconds():
    with pytest.raises(SymfallError, match="counts frames.*--fps"):
        read_series(fx.DATA / "tracker-frame-y.csv", position_col="y", scale="0.0125cm")


def test_trackpy_csv_index_ignored_particle_grouped_missing_frames_resampled():
    s, caught = _read("trackpy.csv", position_col="y", scale="0.0125cm", fps=fx.FPS)
    assert any("taking column 'particle' as the group" in m for m in caught)
    assert any("resampled" in m for m in caught)
    assert s.groups == ("0", "1") and s.input["group_default"] and s.input["index_columns"] == [1]
    assert s.sign == "keep" and s.input["time_column"] == "frame"  # y down: positive fall
    assert s.dt == pytest.approx(fx.DT, rel=1e-12) and s.resampled
    gap = FIX["trackpy.csv"][1]["missing"]
    for k, seg in enumerate(s.segments()):
        truth = fx.central_truth(FIX["trackpy.csv"][1]["v"][k])
        frames = np.round(s.t[seg] * fx.FPS).astype(int)
        assert np.array_equal(frames, np.arange(1, truth.size + 1))
        away = np.abs(frames[:, None] - np.asarray(gap)[None, :]).min(axis=1) > 1 if k == 0 else \
            np.ones(frames.size, dtype=bool)
        assert np.max(np.abs(s.v[seg][away] - truth[away])) <= V_ROUNDING


def test_drops_in_ms_units_from_names_group_by_default_and_trim_auto():
    s, caught = _read("drops-ms.csv", trim="auto")
    assert any("taking column 'drop' as the group" in m for m in caught)
    assert s.velocity_unit == "cm/s" and s.input["time_unit"] == "ms" and s.dt == pytest.approx(0.02)
    trims = s.input["trim"]["groups"]
    assert [g["group"] for g in trims] == ["1", "2", "3"]
    for g, v in zip(trims, FIX["drops-ms.csv"][1]["v"]):
        # the transient left at the cut is within the band of the drop's own fluctuations
        tail = v[v.size // 2:]
        spread = 1.4826 * np.median(np.abs(tail - np.median(tail)))
        assert 0 <= g["dropped_samples"] < v.size // 2  # (a drop may start inside its band)
        assert fx.TRANSIENT_A * math.exp(-g["dropped_s"] / fx.TRANSIENT_TAU) <= 2 * TRIM_BAND * spread
    assert sum(g["dropped_samples"] > 0 for g in trims) >= 2
    assert s.n == 3 * 750 - sum(g["dropped_samples"] for g in trims)
    named, caught = _read("drops-ms.csv", group="drop", trim="auto")  # group= as --group
    assert not named.input["group_default"] and not any("taking column" in m for m in caught)
    np.testing.assert_array_equal(named.v, s.v)


def test_auto_trim_finds_a_known_exponential_transient():
    """White noise σ around 2 cm/s and a release transient A e^{-n/τ}: the cut d is where the
    running median (W = 51, standard error 1.2533 σ/√51) enters the ±σ band; with four
    standard errors (of the median, and of the tail's level and spread) the transient left at the
    cut lies in [0.1 σ, 1.9 σ]."""
    rng = np.random.default_rng(7)
    m, sigma, amp, tau = 5000, 0.2, 2.0, 25.0
    n = np.arange(m)
    v = 2.0 + sigma * rng.standard_normal(m) - amp * np.exp(-n / tau)
    d = steady_start(v)
    assert tau * math.log(amp / (1.9 * sigma)) <= d <= tau * math.log(amp / (0.1 * sigma))
    # no transient: (almost) nothing dropped, and a trajectory that never settles is kept whole
    assert steady_start(2.0 + sigma * rng.standard_normal(m)) <= 51
    with pytest.warns(UserWarning, match="does not settle"):
        s = trim_series(series_from_arrays(n * 0.02, n * 0.01 + 1.0), "auto")
    assert s.n == m and not s.input["trim"]["groups"][0]["settled"]


def test_trim_seconds_drops_the_start_of_each_group_and_stationarity_runs_on_the_rest():
    t = np.tile(np.arange(100) * 0.1, 2)
    v = 2 + np.sin(np.arange(200) * 0.7)
    s = series_from_arrays(t, v, group=np.repeat(["a", "b"], 100))
    cut = trim_series(s, 1.0)
    assert [g["dropped_samples"] for g in cut.input["trim"]["groups"]] == [10, 10]
    assert cut.n == 180 and np.all(cut.t >= 1.0 - 1e-12) and cut.groups == ("a", "b")
    assert stationarity(cut) != stationarity(s)  # computed on the 180 samples left
    with pytest.raises(SymfallError, match="not shorter than group 'a'"):
        trim_series(s, 9.9)


@pytest.mark.parametrize("text, want", [("0.0125cm", (0.0125, "cm")), ("1 mm", (1.0, "mm")),
                                        ("2.5e-4m", (2.5e-4, "m")), ("12.5um/px", (12.5, "um")),
                                        ((0.5, "mm"), (0.5, "mm"))])
def test_scale_values(text, want):
    assert parse_scale(text) == want


@pytest.mark.parametrize("text, words", [("0.0125", "give the unit"), ("3 furlong", "unknown length"),
                                         ("-1cm", "length > 0"), ("cm", "length > 0")])
def test_bad_scales_are_refused(text, words):
    with pytest.raises(SymfallError, match=words):
        parse_scale(text)


def _positions(tmp_path, header, comment="", name="p.csv"):
    y = 5.0 * np.arange(50) ** 1.1
    rows = [f"{i * 0.02:.2f},{yy:.6f}" for i, yy in enumerate(y)]
    p = tmp_path / name
    p.write_text(comment + header + "\n" + "\n".join(rows) + "\n")
    return p


def test_position_units_from_names_and_comments(tmp_path):
    for header, comment, unit in (("t,y_mm", "", "mm/s"), ("t (s),y [cm]", "", "cm/s"),
                                  ("t,y", "# units: t in s, y in m\n", "m/s")):
        s = read_series(_positions(tmp_path, header, comment), position_col=header.split(",")[1])
        assert s.velocity_unit == unit
    with pytest.warns(UserWarning, match="in pixels and no --scale"):
        s = read_series(_positions(tmp_path, "t,y_px"), position_col="y_px")
    assert s.velocity_unit == "px/s"  # never cm/s
    with pytest.raises(SymfallError, match="no length unit is stated"):
        read_series(_positions(tmp_path, "t,y"), position_col="y")
    s = read_series(_positions(tmp_path, "t,y_px"), position_col="y_px", scale="0.1mm")
    assert s.velocity_unit == "mm/s"


def test_velocity_units_from_names(tmp_path):
    rows = "\n".join(f"{i * 20},{1 + (i % 3) * 0.5}" for i in range(8))
    for header, unit in (("time_ms,v_cm_s", "cm/s"), ("t,v [mm/s]", "mm/s"), ("t,v_m_s", "m/s")):
        p = tmp_path / "v.csv"
        p.write_text(f"{header}\n{rows}\n")
        assert read_series(p).velocity_unit == unit
    p.write_text(f"frame,v_px_frame\n{rows}\n")
    with pytest.warns(UserWarning, match="no --scale"):
        s = read_series(p, fps=50)
    assert s.velocity_unit == "px/s" and s.v[0] == pytest.approx(50.0)
    s = read_series(p, fps=50, scale="0.01cm")
    assert s.velocity_unit == "cm/s" and s.v[0] == pytest.approx(0.5)


def test_read_options_read_the_file_again_the_same_way():
    s, _ = _read("trackpy.csv", position_col="y", scale="0.0125cm", fps=fx.FPS, trim="auto")
    again, _ = _read("trackpy.csv", **s.input["read_options"])
    np.testing.assert_array_equal(again.v, s.v)
    assert again.input["trim"] == s.input["trim"]


def test_fit_command_records_the_input_and_prints_it(tmp_path, capsys):
    out = tmp_path / "m.json"
    status = main(["fit", str(fx.DATA / "tracker-frame-y.csv"), "--position-col", "y", "--fps", "50",
                   "--scale", "0.0125cm", "--trim", "auto", "--terms", "paper", "-o", str(out)])
    assert status in (0, 3)
    err = capsys.readouterr().err
    assert "symfall: read " in err and "frames at 50 fps" in err and "trim auto" in err
    data = json.loads(out.read_text())["data"]
    assert data["units"]["velocity"] == "cm/s" and data["input"]["fps"] == 50
    assert data["n"] == 598 - data["input"]["trim"]["groups"][0]["dropped_samples"]
    assert data["input"]["trim"]["rule"] == "auto"


def test_positions_read_as_a_velocity_are_caught(tmp_path):
    """Pixel positions against frames, the header commented out: never fitted as a
    velocity without a word."""
    text = FIX["tracker-frame-y.csv"][0].replace("frame,y", "#frame,y")
    p = tmp_path / "nohead.csv"
    p.write_text(text)
    with pytest.raises(SymfallError, match="as a position does.*--position-col column2"):
        _read(p)
    s, caught = _read(p, velocity_col="column2")  # the user says it is a velocity: a warning
    assert any("as a position does" in m for m in caught) and s.velocity_unit == "unknown"


@pytest.mark.parametrize("name, frames", [
    ("frame", True), ("Frames", True), ("frame_number", True), ("frameno", True),
    ("frame_index", True), ("frame #", True), ("t", False), ("framerate", False),
    ("time_ms", False), ("frame_s", False)])
def test_one_rule_says_a_column_counts_frames(name, frames):
    """The time-column chooser and the unit reader agree on which names count frames (they
    were a regex and a tuple that accepted different names)."""
    from symfall.series.columns import frame_name
    from symfall.series.units import frame_like

    assert frame_name(name) == frames and frame_like(name) == frames


def test_one_door_turns_a_time_column_into_seconds():
    """Frames over fps, milliseconds by their factor, seconds as they are, from one place."""
    from symfall.series.units import time_column

    t = np.array([0.0, 20.0, 40.0])
    assert time_column("time_ms", {}, None, "x").seconds(t, "time_ms", "x").tolist() == \
        [0.0, 0.02, 0.04]
    frames = time_column("frame", {}, 50.0, "x")
    assert frames.unit == "frames" and frames.seconds(np.array([0.0, 1.0, 2.0]), "frame",
                                                      "x").tolist() == [0.0, 0.02, 0.04]
    assert time_column("t", {"t": "s"}, None, "x").scale == (1, 1)
    with pytest.raises(SymfallError, match="not a time unit"):
        time_column("t", {"t": "kg"}, None, "x")
