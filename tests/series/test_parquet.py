"""Parquet files (``df.to_parquet``, as trackpy users save their tracks): the same table as a
CSV gives the same series and the same fit; the file's path and SHA-256 are recorded; what
cannot be read is one line, exit 2."""

from __future__ import annotations

import builtins
import json
import warnings

import numpy as np
import pandas as pd
import pytest

import _trackpy_video as tv
from symfall.cli import main
from symfall.errors import SymfallError
from symfall.inputs import file_sha256
from symfall.series.reading import read_series

READING = dict(position_col="y", fps=tv.FPS, scale=f"{tv.SCALE_CM}cm", group_col="particle")
ARGS = ["--position-col", "y", "--fps", str(tv.FPS), "--scale", f"{tv.SCALE_CM}cm",
        "--group", "particle"]


@pytest.fixture(scope="module")
def tracks(tmp_path_factory):
    """The trackpy video's tracks as a DataFrame, saved as CSV and as Parquet."""
    d = tmp_path_factory.mktemp("parquet")
    df = pd.read_csv(tv.FILE, index_col=0)
    df.to_csv(d / "tracks.csv", index=False)
    df.to_parquet(d / "tracks.parquet")
    return d, df


def test_a_parquet_file_reads_as_the_csv_of_the_same_table(tracks):
    d, _ = tracks
    a = read_series(d / "tracks.csv", **READING)
    b = read_series(d / "tracks.parquet", **READING)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.v, b.v)
    np.testing.assert_array_equal(a.position, b.position)
    assert a.groups == b.groups == ("0", "1", "2") and a.velocity_unit == b.velocity_unit
    assert b.path == str(d / "tracks.parquet") and b.sha256 == file_sha256(d / "tracks.parquet")
    assert b.input["format"] == "parquet"
    opts_a, opts_b = a.input["read_options"], b.input["read_options"]
    assert {k: v for k, v in opts_a.items() if k != "delimiter"} == \
        {k: v for k, v in opts_b.items() if k != "delimiter"}
    again = read_series(d / "tracks.parquet", **{k: v for k, v in opts_b.items()
                                                 if v is not None})
    np.testing.assert_array_equal(again.v, b.v)  # the recorded options read it again


def test_the_fit_of_a_parquet_file_is_the_fit_of_its_csv(tracks, tmp_path, capsys):
    d, _ = tracks
    for name in ("csv", "parquet"):
        assert main(["-q", "fit", str(d / f"tracks.{name}"), *ARGS, "--replicates", "20",
                     "-o", str(tmp_path / f"{name}.json")]) == 0
    a, b = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("csv", "parquet"))
    assert a["params"] == b["params"]
    assert b["data"]["sha256"] == file_sha256(d / "tracks.parquet")


def test_a_named_index_is_a_column_and_the_default_columns_are_a_files(tracks, tmp_path):
    _, df = tracks
    path = tmp_path / "indexed.parquet"
    df.set_index("frame").to_parquet(path)  # the frame as a named index
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = read_series(path, position_col="y", fps=tv.FPS, scale=f"{tv.SCALE_CM}cm")
    assert s.input["time_column"] == "frame" and s.input["group_column"] == "particle"
    said = " ".join(str(w.message) for w in caught)
    assert str(path) in said and "--group particle" in said  # named as a file, CLI wording


@pytest.mark.parametrize("extra, words", [
    (["--delimiter", ","], "--delimiter applies to a text table"),
    (["--chunk", "4096"], "reads text tables"),
])
def test_options_of_text_tables_are_refused_with_one_line(tracks, tmp_path, capsys, extra,
                                                          words):
    d, _ = tracks
    out = tmp_path / "m.json"
    assert main(["fit", str(d / "tracks.parquet"), *ARGS, "-o", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:") and words in err[0], err
    assert not out.exists()


def test_a_file_that_is_not_parquet_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "tracks.parquet"
    bad.write_text("frame,y\n0,1\n")
    assert main(["inspect", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"symfall: error: cannot read {bad} as a "
                                               "Parquet file"), err


def test_without_pyarrow_the_message_says_what_to_install(tracks, monkeypatch):
    d, _ = tracks
    real_import = builtins.__import__

    def no_pyarrow(name, *args, **kwargs):
        if name.startswith("pyarrow"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    with pytest.raises(SymfallError, match=r"needs pyarrow: pip install 'symfall\[parquet\]'"):
        read_series(d / "tracks.parquet", **READING)
