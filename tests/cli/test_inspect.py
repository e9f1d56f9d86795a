"""``symfall.inspect_series`` and ``symfall.inspect``: what would be read, without a fit, on the
trackpy video and the Tracker export of tests/series."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import symfall
from symfall.cli import main
from symfall.errors import SymfallError

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "series"))
import _trackpy_video as tv  # noqa: E402
import _tracking_fixtures as fx  # noqa: E402

VIDEO = ["--position-col", "y", "--fps", "50", "--scale", f"{tv.SCALE_CM}cm"]


def _run(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def _table(out: str) -> list[list[str]]:
    lines = out.splitlines()
    start = next(i for i, x in enumerate(lines) if x.startswith("trajectory"))
    rows = []
    for x in lines[start + 1:]:
        if not x.strip():
            break
        rows.append(x.split())
    return rows


def test_inspect_shows_the_three_drops_of_the_trackpy_video_without_a_fit(capsys, tmp_path):
    status, out, err = _run(capsys, "inspect", tv.FILE, *VIDEO)
    assert status == 0 and "error" not in err
    assert "group      'particle' (chosen by default" in out
    assert "'x', 'mass', 'size', 'ecc', 'signal', 'raw_mass', 'ep'" in out  # the others
    assert "unnamed index column 1 ignored" in out and "velocity its central difference in cm/s" \
        in out
    rows = _table(out)
    assert [r[0] for r in rows] == ["0", "1", "2"]
    with pytest.warns(UserWarning):
        read = symfall.read_series(tv.FILE, position_col="y", fps=tv.FPS,
                                   scale=f"{tv.SCALE_CM}cm")
    for r, first, truth, seg in zip(rows, tv.first_frames(), tv.truth(), read.segments()):
        assert r[1:3] == [str(tv.FRAMES), str(tv.FRAMES - 2)]  # rows read, velocities
        assert float(r[3]) == pytest.approx((first + 1) * tv.DT, abs=1e-9)
        assert r[5:7] == ["0", "0"]  # no gap inside a drop
        assert float(r[10]) == pytest.approx(truth.mean(), abs=1e-3)  # the known velocity
        v = np.asarray(read.v[seg])
        assert [float(r[9]), float(r[11])] == pytest.approx([v.min(), v.max()], rel=1e-3)
    assert "group 'particle' (3 trajectories: 0, 1, 2; chosen by default)" in out  # read line
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_inspect_plot_draws_one_colour_and_legend_entry_per_drop(capsys, tmp_path):
    out_png = tmp_path / "tracks.png"
    status, out, _ = _run(capsys, "inspect", tv.FILE, *VIDEO, "--plot", out_png)
    assert status == 0 and f"plot       {out_png}" in out
    data = out_png.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    from matplotlib import image

    pixels = image.imread(out_png)
    assert pixels.shape[0] > 200 and pixels.shape[1] > 600 and pixels.std() > 0.05
    fig = symfall.inspect_series(tv.FILE, position_col="y", fps=tv.FPS,
                          scale=f"{tv.SCALE_CM}cm").figure()
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == \
        ["particle 0", "particle 1", "particle 2"]
    from matplotlib.colors import to_rgba

    colours = {tuple(np.round(to_rgba(line.get_color()), 3)) for line in ax.get_lines()}
    assert len(ax.get_lines()) == 3 and len(colours) == 3


def test_inspect_json_is_the_api_inspection(capsys):
    status, out, _ = _run(capsys, "inspect", tv.FILE, *VIDEO, "--json")
    assert status == 0
    info = symfall.inspect_series(tv.FILE, position_col="y", fps=tv.FPS, scale=f"{tv.SCALE_CM}cm")
    assert json.loads(out) == json.loads(json.dumps(info.to_dict()))
    assert info.n_groups == 3 and info.series.groups == ("0", "1", "2")


def test_inspect_of_a_dataframe_names_the_same_drops():
    import pandas as pd
    df = pd.read_csv(tv.FILE, index_col=0)
    with pytest.warns(UserWarning, match="group_col='particle'"):
        info = symfall.inspect_series(df, time_col="frame", position_col="y", fps=tv.FPS,
                               scale=f"{tv.SCALE_CM}cm")
    assert [r["group"] for r in info.trajectories] == ["0", "1", "2"]
    assert [r["samples"] for r in info.trajectories] == [tv.FRAMES - 2] * 3
    # what the warning suggests works: the same drops, and trackpy's mpp= is the same scale
    said = symfall.inspect_series(df, time_col="frame", position_col="y", fps=tv.FPS,
                           group_col="particle", mpp=tv.SCALE_CM * 1e4)
    assert [r["samples"] for r in said.trajectories] == [tv.FRAMES - 2] * 3
    assert said.series.velocity_unit == "um/s"
    np.testing.assert_allclose(said.series.v, info.series.v * 1e4, rtol=1e-12)


def test_mpp_is_one_option_in_the_cli_python_and_a_campaign_spec(tmp_path, capsys):
    """--mpp on the command line, mpp= in Python and mpp in a campaign spec: the same scale
    (microns per pixel), positions from y; with --scale too it is refused in one line."""
    import json

    from symfall.campaign.spec import load_spec
    from symfall.series.reading import read_series

    csv = tmp_path / "tracks.csv"
    csv.write_text(tv.FILE.read_text())
    out = tmp_path / "inspect.json"
    assert main(["--quiet", "inspect", str(csv), "--fps", "50", "--mpp", "125", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    py = symfall.inspect_series(str(csv), fps=50, mpp=125)
    assert cli["trajectories"] == py.to_dict()["trajectories"]
    assert py.series.velocity_unit == "um/s" and py.series.input["position_column"] == "y"
    assert read_series(csv, fps=50, mpp=125).v.tolist() == py.series.v.tolist()
    assert main(["inspect", str(csv), "--fps", "50", "--mpp", "125", "--scale", "1cm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not both" in err[0], err
    spec = tmp_path / "campaign.toml"
    spec.write_text('[[run]]\ndata = "tracks.csv"\nfps = 50\nmpp = 125\nball_mm = 3\n')
    run, = load_spec(spec).runs
    assert run.read_options() == {"fps": 50.0, "mpp": 125.0}  # an option, not a condition
    assert dict(run.conditions) == {"ball_mm": 3}
    spec.write_text('[[run]]\ndata = "tracks.csv"\nfsp = 50\n')
    with pytest.raises(SymfallError, match="did you mean 'fps'"):
        load_spec(spec)


def test_inspect_shows_gaps_missing_frames_and_the_tracker_file(capsys):
    status, out, _ = _run(capsys, "inspect", fx.DATA / "trackpy.csv", "--position-col", "y",
                          "--fps", "50", "--scale", "0.0125cm")
    assert status == 0
    rows = _table(out)
    assert rows[0][5:8] == ["1", "2", "3"]  # particle 0: one gap, two frames missing
    assert "note       resampled linearly onto the median step" in out
    status, out, _ = _run(capsys, "inspect", fx.DATA / "tracker-cm.txt", "--position-col", "y",
                          "--scale", "1cm")
    assert status == 0 and "1 metadata line(s) skipped" in out and "sign is flipped" in out
    assert _table(out)[0][:3] == ["(all)", "600", "598"]


def test_inspect_refuses_what_the_fit_refuses_in_one_line(capsys, tmp_path):
    status, out, err = _run(capsys, "inspect", fx.DATA / "tracker-cm.txt", "--position-col", "y")
    assert status == 2 and out == ""
    assert err.strip().count("\n") == 0 and "--scale 1cm" in err


@pytest.mark.parametrize("name, words", [("plot.txt", "written as .png, .svg, .pdf"),
                                         ("nodir/plot.png", "does not exist")])
def test_a_plot_that_cannot_be_written_is_refused_and_nothing_is_written(capsys, tmp_path, name,
                                                                         words):
    status, out, err = _run(capsys, "inspect", tv.FILE, *VIDEO, "--plot", tmp_path / name)
    assert status == 2 and out == ""
    assert err.startswith("symfall: error:") and err.strip().count("\n") == 0 and words in err
    assert list(tmp_path.iterdir()) == []


def test_the_plot_never_replaces_the_data_it_reads(capsys, tmp_path):
    data = tmp_path / "tracks.png"  # a CSV that happens to be named .png
    shutil.copy(tv.FILE, data)
    before = data.read_bytes()
    status, _, err = _run(capsys, "inspect", data, *VIDEO, "--plot", data)
    assert status == 2 and "this command's input" in err
    assert data.read_bytes() == before


def test_the_old_name_symfall_inspect_warns_and_a_star_import_keeps_the_standard_inspect():
    with pytest.warns(FutureWarning, match=r"symfall\.inspect is deprecated.*inspect_series"):
        old = symfall.inspect
    assert old is symfall.inspect_series
    assert "inspect" not in symfall.__all__ and "inspect_series" in symfall.__all__
    space: dict = {}
    exec("import inspect\nfrom symfall import *", space)
    import inspect as stdlib_inspect
    assert space["inspect"] is stdlib_inspect


def test_group_col_is_the_command_lines_name_for_group_too(capsys):
    outs = []
    for flag in ("--group", "--group-col"):
        assert main(["inspect", str(tv.FILE), "--position-col", "y", "--fps", str(tv.FPS),
                     "--scale", f"{tv.SCALE_CM}cm", flag, "particle", "--json"]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    assert outs[0] == outs[1] and outs[0]["columns"]["group"] == "particle"
