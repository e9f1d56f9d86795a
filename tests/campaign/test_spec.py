"""A campaign's spec: runs, defaults, conditions, keys, and what a bad spec gets (one line, exit
status 2, nothing written)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from _campaigns import spec_text
from symfall.campaign.spec import campaign_from_table, load_spec
from symfall.cli import main
from symfall.errors import SymfallError

FILES = ["ball3.5mm-40mM.csv", "ball2.5mm-60mM.csv"]


@pytest.fixture
def folder(example, tmp_path) -> Path:
    """A copy of two of the example's series, with a spec over them."""
    for f in FILES:
        shutil.copy(example / f, tmp_path / f)
    (tmp_path / "c.toml").write_text(spec_text(FILES))
    return tmp_path


def _keys(folder: Path, text: str) -> list[str]:
    (folder / "k.toml").write_text(text)
    return [r.key for r in load_spec(folder / "k.toml").runs]


def test_runs_take_the_defaults_their_own_keys_and_free_conditions(folder):
    spec = load_spec(folder / "c.toml")
    assert [r.name for r in spec.runs] == ["ball3.5mm-40mM", "ball2.5mm-60mM"]
    assert dict(spec.runs[0].conditions) == {"fluid": "CPyCl", "ball_mm": 3.5,
                                            "concentration_mM": 40}
    assert spec.runs[1].setting("steps") == 20_000 and spec.runs[1].setting("family") == "uniform"
    assert Path(spec.runs[0].path) == folder / FILES[0] and spec.title == "test campaign"


def test_the_key_is_the_data_and_how_it_is_read_not_its_name_or_conditions(folder):
    base = _keys(folder, spec_text(FILES))
    relabelled = spec_text(FILES).replace('fluid = "CPyCl"', 'fluid = "CTAB"').replace(
        'data = "ball2.5mm-60mM.csv"', 'name = "drop 7"\ndata = "ball2.5mm-60mM.csv"')
    assert _keys(folder, relabelled) == base
    shutil.copy(folder / FILES[0], folder / "copy.csv")  # the content, not the path
    assert _keys(folder, spec_text(FILES).replace(FILES[0], "copy.csv"))[0] == base[0]
    for change in ({"steps": 30_000}, {"seed": 8}, {"family": "wigner"}, {"burst_runs": 3},
                   {"replicates": 40}, {"trim": 1.0}, {"tracking_noise": "0.08cm/s"}):
        assert _keys(folder, spec_text(FILES, change)) != base, change
    with open(folder / FILES[1], "a") as fh:
        fh.write("120.0,2.1\n")
    assert _keys(folder, spec_text(FILES))[1] != base[1]


def test_a_table_of_files_and_conditions_is_a_campaign(folder):
    import pandas as pd

    df = pd.DataFrame({"data": FILES, "ball_mm": [3.5, 2.5], "concentration_mM": [40, 60],
                       "note": ["first", None]})
    spec = campaign_from_table(df, base=folder, defaults={"fluid": "CPyCl", "steps": 20_000,
                                                          "burst_steps": 5_000, "burst_runs": 2,
                                                          "replicates": 20, "seed": 7})
    assert [r.key for r in spec.runs] == [r.key for r in load_spec(folder / "c.toml").runs]
    assert dict(spec.runs[1].conditions) == {"fluid": "CPyCl", "ball_mm": 2.5,
                                            "concentration_mM": 60}
    assert type(dict(spec.runs[0].conditions)["concentration_mM"]) is int


BAD = {
    "no data": ("[[run]]\nball_mm = 3\n", "run 1: no data file"),
    "missing file": ('[[run]]\ndata = "nope.csv"\n', "no such data file: run 1: data nope.csv"),
    "no runs": ("[defaults]\nfps = 50\n", "no runs"),
    "top-level key": ('colour = "red"\n[[run]]\ndata = "ball3.5mm-40mM.csv"\n',
                      "unknown top-level key 'colour'"),
    "bad fps": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\nfps = -2\n', "run 1: fps must be"),
    "bad scale": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\nscale = "3 parsecs"\n', "scale"),
    "bad trim": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\ntrim = "soon"\n', "trim"),
    "an option's misspelling": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\nposition_column = "y"\n',
                                "did you mean 'position_col'"),
    "a table as a condition": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\nball = { d = 3 }\n',
                               "condition ball must be a string, a number or a boolean"),
    "bad family": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\nfamily = "gaussian"\n',
                   "family must be one of"),
    "few replicates": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\nreplicates = 5\n',
                       "replicates must be 0 or at least 20"),
    "bad noise": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\ntracking_noise = "loud"\n',
                  "--tracking-noise"),
    "twice the same run": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\nball_mm = 3\n[[run]]\n'
                           'data = "ball3.5mm-40mM.csv"\nball_mm = 4\n', "run 2 is run 1 again"),
    "one name twice": ('[[run]]\ndata = "ball3.5mm-40mM.csv"\nname = "a"\n[[run]]\n'
                       'data = "ball2.5mm-60mM.csv"\nname = "a"\n', "run 2 has the name 'a'"),
    "data in defaults": ('[defaults]\ndata = "x.csv"\n[[run]]\ndata = "ball3.5mm-40mM.csv"\n',
                         "[defaults] may not give data"),
    "not toml": ("[[run]\n", "is not valid TOML"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_a_bad_spec_is_one_line_exit_2_and_nothing_written(folder, capsys, name):
    text, words = BAD[name]
    (folder / "bad.toml").write_text(text)
    assert main(["campaign", str(folder / "bad.toml"), "-o", str(folder / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("symfall: error: ") and err.count("\n") == 1, err
    assert words in err, err
    assert not (folder / "out").exists()


def test_a_bad_flag_is_one_line_exit_2(folder, capsys):
    assert main(["campaign", str(folder / "c.toml"), "-o", str(folder / "out"),
                 "--workers", "0"]) == 2
    assert capsys.readouterr().err.startswith("symfall: error: --workers must be >= 1")
    assert main(["campaign", str(folder / "c.toml"), "-o", str(folder / "out"),
                 "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "with --scheduler" in capsys.readouterr().err
    assert not (folder / "out").exists()


def test_a_table_without_files_is_refused():
    with pytest.raises(SymfallError, match="no data file"):
        campaign_from_table([{"ball_mm": 3}])
