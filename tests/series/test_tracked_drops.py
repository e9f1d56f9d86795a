"""Drops kept apart, positions told from velocities by their trend, a calibrated Tracker export
on files made the way trackpy and Tracker write them."""

from __future__ import annotations

import math
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import _trackpy_video as tv
import _tracking_fixtures as fx
from symfall.cli import main
from symfall.errors import SymfallError
from symfall.series.frames import series_from_data
from symfall.series.positions import moves_like_a_position
from symfall.series.arrays import series_from_arrays
from symfall.series.reading import read_series
from symfall.series.synthetic import generate_benchmark

OWN_DATA = Path(__file__).resolve().parents[2] / "docs" / "own-data.md"
FIX = fx.fixtures()


def _read(path, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = read_series(path, **kw)
    return s, [str(w.message) for w in caught]


def _velocity_bound(csv_path) -> float:
    """3 × the velocity noise [cm/s] that trackpy's own position uncertainty (its ``ep``
    column, px) gives a central difference: ep · scale / (√2 dt)."""
    import pandas as pd

    ep = float(pd.read_csv(csv_path, index_col=0)["ep"].median())
    return 3.0 * ep * tv.SCALE_CM / (math.sqrt(2.0) * tv.DT)


def _check_drops(s, truths, bound):
    assert s.n_groups == len(truths)
    for seg, truth in zip(s.segments(), truths):
        v = np.asarray(s.v[seg])
        assert v.size == truth.size
        assert abs(v.mean() - truth.mean()) < 1e-3  # cm/s; the mean telescopes
        assert math.sqrt(np.mean((v - truth) ** 2)) <= bound


# ---------------------------------------------------------------------------------------------
# 1. The particle column is the group, whether or not the time goes back
# ---------------------------------------------------------------------------------------------
def test_trackpy_video_drops_one_after_another_are_kept_apart_without_group():
    s, caught = _read(tv.FILE, position_col="y", fps=tv.FPS, scale=f"{tv.SCALE_CM}cm")
    assert s.groups == ("0", "1", "2") and s.input["group_column"] == "particle"
    assert s.input["group_default"] and not s.resampled  # no gap filled between two drops
    assert any("taking column 'particle' as the group" in m and "0, 1, 2" in m for m in caught)
    _check_drops(s, tv.truth(), _velocity_bound(tv.FILE))
    # every drop starts on its own first frame: nothing interpolated across the 30-frame gaps
    starts = [round(float(s.t[seg][0]) * tv.FPS) for seg in s.segments()]
    assert starts == [f + 1 for f in tv.first_frames()]
    assert "group 'particle' (3 trajectories: 0, 1, 2; chosen by default)" in s.describe()


def test_the_docs_trackpy_example_reads_the_drops_apart(tmp_path, capsys):
    line = next(x for x in OWN_DATA.read_text().splitlines()
                if x.startswith("symfall fit tracks.csv"))
    words = line.split()
    shutil.copy(tv.FILE, tmp_path / "tracks.csv")
    words = [str(tmp_path / w) if w in ("tracks.csv", "model.json") else w for w in words[1:]]
    rc = main(words)  # three drops of 300 frames: the tracking noise is 90 % of E v''²; the
    err = capsys.readouterr().err  # default model, the likelihood's, is admissible all the same
    assert rc == 0, err
    read = next(x for x in err.splitlines() if x.startswith("symfall: read"))
    assert "group 'particle' (3 trajectories: 0, 1, 2" in read and "trim auto" in read
    import json

    model = json.loads((tmp_path / "model.json").read_text())
    data = model["data"]
    assert data["groups"] == ["0", "1", "2"] and data["input"]["scale"]["unit"] == "cm"
    cut = [g["dropped_samples"] for g in data["input"]["trim"]["groups"]]
    assert all(0 < c < 100 for c in cut)  # the release transients trimmed, drop by drop
    kept = np.concatenate([v[c:] for v, c in zip(tv.truth(), cut)])
    assert data["n"] == kept.size
    again = read_series(tmp_path / "tracks.csv", **data["input"]["read_options"])
    assert again.v.mean() == pytest.approx(kept.mean(), abs=1e-4)
    assert model["params"]["vbar"] == pytest.approx(kept.mean(), rel=0.01)  # (the fit's samples)


def test_a_dataframe_of_trackpy_drops_is_grouped_by_its_particle_column():
    import pandas as pd
    df = pd.read_csv(tv.FILE, index_col=0)
    with pytest.warns(UserWarning, match="taking column 'particle' as the group.*group_col='particle'"):
        s = series_from_data(df, "frame", v="y", position=True, fps=tv.FPS,
                             scale=f"{tv.SCALE_CM}cm")
    assert s.groups == ("0", "1", "2")
    _check_drops(s, tv.truth(), _velocity_bound(tv.FILE))


def test_resampling_fills_missing_frames_within_a_label_never_across_two():
    t = np.concatenate([np.arange(0, 50), np.arange(53, 100)]) * 0.02  # drop 'a', 2 frames lost
    v = 2.0 + np.sin(np.arange(t.size) * 0.3)
    t2 = np.arange(130, 200) * 0.02  # drop 'b' after a gap of 30 frames, the time counting on
    s = series_from_arrays(np.concatenate([t, t2]), np.concatenate([v, 3 + np.cos(t2)]),
                           group=["a"] * t.size + ["b"] * t2.size)
    a, b = s.segments()
    assert s.resampled and s.groups == ("a", "b")
    assert np.allclose(s.t[a], np.arange(100) * 0.02) and np.allclose(s.t[b], t2)
    assert np.allclose(s.v[b], 3 + np.cos(t2))  # b untouched: no sample between 'a' and 'b'
    assert s.input["trajectories"][0]["missing"] == 3 and s.input["trajectories"][1]["gaps"] == 0


def test_a_single_valued_or_row_numbering_group_like_column_is_not_a_group(tmp_path):
    rows = [f"{n * 0.02:.2f},{2 + math.sin(n):.5f},7,{n}" for n in range(60)]
    p = tmp_path / "one.csv"
    p.write_text("t,v,particle,id\n" + "\n".join(rows) + "\n")
    s, caught = _read(p)
    assert s.groups == () and s.input["group_column"] is None
    assert not any("taking column" in m for m in caught)


# ---------------------------------------------------------------------------------------------
# 1. A long gap inside one label: refused, or split with --split-gaps
# ---------------------------------------------------------------------------------------------
def _particle_with_a_gap(tmp_path, gap_frames=150):
    """trackpy's layout: particle 5 loses ``gap_frames`` frames from frame 300 on, then
    particle 6 falls (its frames counting on): (file, velocity of 5, of 6, gap)."""
    v, x = fx._fall(700, 9)
    v6, x6 = fx._fall(200, 10)
    keep = np.r_[0:300, 300 + gap_frames:700]
    lines = [",y,x,mass,frame,particle"]
    lines += [f"{i},{100 + x[n] / fx.SCALE_CM:.4f},200.0,1000.0,{n},5" for i, n in enumerate(keep)]
    lines += [f"{n + keep.size},{100 + x6[n] / fx.SCALE_CM:.4f},200.0,1000.0,{720 + n},6"
              for n in range(200)]
    p = tmp_path / "gap.csv"
    p.write_text("\n".join(lines) + "\n")
    return p, v, v6, gap_frames


def test_a_long_gap_in_one_particle_is_refused_naming_split_gaps(tmp_path, capsys):
    p, _, _, gap = _particle_with_a_gap(tmp_path)
    out = tmp_path / "m.json"
    assert main(["fit", str(p), "--position-col", "y", "--fps", "50", "--scale", "0.0125cm",
                 "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error: ")
    assert f"({gap + 1} steps" in err[0] and "--split-gaps" in err[0] and "--max-gap" in err[0]
    assert not out.exists()


def test_split_gaps_cuts_the_particle_in_two_and_the_read_line_says_so(tmp_path, capsys):
    p, v, v6, gap = _particle_with_a_gap(tmp_path)
    out = tmp_path / "m.json"
    assert main(["fit", str(p), "--position-col", "y", "--fps", "50", "--scale", "0.0125cm",
                 "--split-gaps", "-o", str(out), "-q"]) == 0
    s = read_series(p, position_col="y", fps=50, scale="0.0125cm", split_gaps=True)
    assert s.groups == ("5#1", "5#2", "6") and not s.resampled
    truth = fx.central_truth(v)
    first, second, third = s.segments()
    assert np.max(np.abs(s.v[first] - truth[:298])) < 1e-3
    assert np.max(np.abs(s.v[second] - truth[300 + gap:])) < 1e-3
    assert np.max(np.abs(s.v[third] - fx.central_truth(v6))) < 1e-3
    cut = s.input["gap_splits"][0]
    assert cut["group"] == "5" and cut["into"] == ["5#1", "5#2"]
    assert cut["gaps_steps"] == [pytest.approx(gap + 1)]
    line = s.describe()
    assert "'5' split at 1 gap(s) of 151 steps into 5#1, 5#2 (--split-gaps)" in line
    assert s.input["read_options"]["split_gaps"] is True
    again = read_series(p, **s.input["read_options"])
    np.testing.assert_array_equal(again.v, s.v)


def test_split_gaps_splits_a_series_without_groups_and_leaves_short_gaps_resampled():
    t = np.r_[0:100, 102:200, 500:600] * 0.02  # a missing frame pair, then a 300-step gap
    v = 2 + np.sin(t)
    with pytest.raises(SymfallError, match="--split-gaps"):
        series_from_arrays(t, v)
    s = series_from_arrays(t, v, split_gaps=True)
    assert s.groups == ("1", "2") and s.resampled
    assert s.input["gap_splits"][0]["group"] is None
    assert s.n == 200 + 100


# ---------------------------------------------------------------------------------------------
# 2. Positions read as a velocity: the trend against the noise
# ---------------------------------------------------------------------------------------------
def test_tracked_positions_with_a_backward_step_at_release_are_refused_as_a_velocity(tmp_path,
                                                                                    capsys):
    import pandas as pd

    df = pd.read_csv(tv.FILE, index_col=0)
    back = [int((np.diff(g.y.to_numpy()) < 0).sum()) for _, g in df.groupby("particle")]
    assert max(back) >= 1  # tracking noise at release: not monotone
    out = tmp_path / "never.json"
    assert main(["fit", str(tv.FILE), "--velocity-col", "y", "--fps", "50", "--scale",
                 "0.0125cm", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--position-col y" in err[0] and "drifts one way" in err[0]
    assert not out.exists()
    with pytest.raises(SymfallError, match="--position-col"):  # the API refuses it too
        series_from_data(df, "frame", v="y", fps=tv.FPS, scale="0.0125cm")


def test_the_trend_rule_spares_velocities_and_catches_noisy_positions():
    rng = np.random.default_rng(3)
    for seed in range(4):  # bursty velocities, whole and in short stretches
        v = generate_benchmark(samples=20000, seed=seed).v
        assert not moves_like_a_position(v)
        assert not any(moves_like_a_position(v[i:i + 40]) for i in range(0, 20000, 997))
    for seed in tv.SEEDS:  # the drops' velocity from rest, release transient included
        assert not moves_like_a_position(tv.velocity(seed, tv.FRAMES))
    walks = [np.cumsum(rng.standard_normal(500)) for _ in range(200)]
    assert sum(moves_like_a_position(w) for w in walks) == 0  # a random walk has no trend
    fall = tv.fall_px(tv.velocity(21, 3000))
    noisy = fall + rng.normal(0, 2.0, fall.size)  # noise 3x the step: ~60 % of steps forward
    steps = np.diff(noisy)
    assert 0.55 < np.mean(steps > 0) < 0.8
    assert moves_like_a_position(noisy)


def test_a_default_velocity_column_of_positions_is_refused(tmp_path):
    p = tmp_path / "frames.csv"
    y = tv.fall_px(tv.velocity(22, 300)) + np.random.default_rng(1).normal(0, 0.05, 300)
    p.write_text("frame,y\n" + "\n".join(f"{n},{yy:.4f}" for n, yy in enumerate(y)) + "\n")
    with pytest.raises(SymfallError, match=r"pass --position-col y .*--velocity-col y"):
        read_series(p, fps=50)


# ---------------------------------------------------------------------------------------------
# 3. Tracker's calibrated export: no unit anywhere
# ---------------------------------------------------------------------------------------------
def test_a_calibrated_tracker_export_is_refused_with_scale_1cm_in_the_message(tmp_path, capsys):
    path = fx.DATA / "tracker-cm.txt"
    assert main(["fit", str(path), "--position-col", "y", "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(r"--scale 1cm for positions already in cm", err[0])
    assert "calibrated Tracker export" in err[0]


def test_a_calibrated_tracker_export_with_scale_1cm_gives_the_known_velocity():
    s, caught = _read(fx.DATA / "tracker-cm.txt", position_col="y", scale="1cm")
    assert s.delimiter == "tab" and s.input["metadata_lines"] == 1
    assert s.velocity_unit == "cm/s" and s.sign == "flipped"
    truth = fx.central_truth(FIX["tracker-cm.txt"][1]["v"])
    rounding = 2 * 0.5 * 10.0 ** -fx.CM_DECIMALS / (2 * fx.DT) * (1 + 1e-9)
    assert s.n == truth.size and np.max(np.abs(s.v - truth)) <= rounding


# ---------------------------------------------------------------------------------------------
# The same, tracked live by trackpy (tp.batch, tp.link, to_csv): whatever trackpy version is in
# the test extra
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_a_video_tracked_live_by_trackpy_reads_as_its_drops(tmp_path, capsys):
    import trackpy  # noqa: F401  (in the test extra: tracked_csv runs it)
    drops, frames, gap = 2, 80, 30
    path = tmp_path / "tracks.csv"
    path.write_text(tv.tracked_csv(drops, frames, gap))
    out = tmp_path / "model.json"
    assert main(["fit", str(path), "--position-col", "y", "--fps", "50", "--scale",
                 f"{tv.SCALE_CM}cm", "--tracking-noise", "none", "-o", str(out), "-q"]) == 0
    s = read_series(path, position_col="y", fps=tv.FPS, scale=f"{tv.SCALE_CM}cm")
    assert s.groups == ("0", "1")
    _check_drops(s, tv.truth(drops, frames), _velocity_bound(path))


def test_the_tracking_noise_of_a_real_trackpy_video_is_estimated_on_its_positions():
    """The committed video's true positions are known: trackpy's actual localisation error has
    sd 0.080-0.089 px per drop (its own ``ep`` column says 0.056).  The estimate from the
    tracked positions alone holds the pooled truth within 3 standard errors."""
    import pandas as pd

    from symfall.series.noise import noise_model

    df = pd.read_csv(tv.FILE, index_col=0)
    errors = []
    for k, (_, g) in enumerate(df.groupby("particle")):
        y = g.sort_values("frame")["y"].to_numpy()
        true = 12.0 + tv.fall_px(tv.velocity(tv.SEEDS[k], tv.FRAMES))
        e = y - true[: y.size]
        errors.append(e - e.mean())
    sigma_true = float(np.std(np.concatenate(errors)))  # px
    s = read_series(tv.FILE, position_col="y", fps=tv.FPS, scale=f"{tv.SCALE_CM}cm")
    m = noise_model(s, "auto")
    assert m.observed == "position" and m.unit == "cm"
    sigma_px, se_px = m.sigma / tv.SCALE_CM, m.sigma_se / tv.SCALE_CM
    assert abs(sigma_px - sigma_true) < 3 * se_px, (sigma_px, se_px, sigma_true)



@pytest.mark.slow
def test_the_report_of_a_tracked_file_is_made_whatever_the_papers_estimator_says(tmp_path):
    """The issue's case: a tracker export of three drops, read as positions with the release
    transients trimmed, was refused (exit 3) when the paper's estimator was inadmissible.  The
    report is made: its headline says which estimator made the model and whether the paper's
    family holds the dynamics; the paper's estimator's section says if it is inadmissible."""
    shutil.copy(tv.FILE, tmp_path / "tracks.csv")
    out = tmp_path / "rep"
    rc = main(["report", "--data", str(tmp_path / "tracks.csv"), "--position-col", "y",
               "--fps", str(tv.FPS), "--scale", f"{tv.SCALE_CM}cm", "--trim", "auto",
               "--replicates", "20", "--stats-steps", "2000", "--stats-runs", "2",
               "--figures", "1,3", "-o", str(out), "--quiet"])
    assert rc == 0
    md = (out / "report.md").read_text()
    head = md.split("## The model the data determine")[1].split("## 1.")[0]
    assert "read as positions" in head and "Estimator: the recursion (newmain)" in head
    assert "The paper's estimator" in head and ("admissible" in head)
