"""A data file's numbers are read by one format (docs/input-format.md, "Numbers"), whichever of
the three readers (pyarrow's, numpy's, the csv module's for quoted or mixed fields) reads the
file: what numpy's C reader takes, and nothing more of Python's ``float()``, which took ``1_000``
as 1000, and ``١٢٣`` or ``１２３`` as 123."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symfall.cli import main
from symfall.errors import SymfallError
from symfall.series.columns import parses_as_number
from symfall.series.reading import read_series

#: Fields Python's float() reads that are not numbers of the format.
NOT_NUMBERS = ["1_000", "1_0.5", "0.0_2", "１２３", "١٢٣", "1_000e1", "\u0661.5"]


def _numpy_reads(text: str) -> bool:
    try:
        np.loadtxt(io.StringIO(f"0,{text}\n"), delimiter=",", ndmin=2)
    except ValueError:
        return False
    return True


def _file(tmp_path, column: str, value: str, quoted: bool = False):
    rows = [f"{0.02 * i:.2f},{1 + 0.1 * (i % 7):.2f}" for i in range(60)]
    t, v = rows[30].split(",")
    field = f'"{value}"' if quoted else value
    rows[30] = f"{field},{v}" if column == "time" else f"{t},{field}"
    path = tmp_path / "d.csv"
    path.write_text("t,v\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("quoted", [False, True])
@pytest.mark.parametrize("column", ["time", "velocity"])
@pytest.mark.parametrize("value", NOT_NUMBERS)
def test_a_field_python_would_read_but_the_format_does_not_is_refused(tmp_path, value, column,
                                                                       quoted):
    path = _file(tmp_path, column, value, quoted)
    with pytest.raises(SymfallError, match=f"{column} column '.' is not numeric") as info:
        read_series(path)
    assert repr(value) in str(info.value) or value in str(info.value)


def test_symfall_fit_refuses_1_000_in_one_line(tmp_path, capsys):
    path = _file(tmp_path, "velocity", "1_000")
    assert main(["fit", str(path), "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'1_000'" in err and not (tmp_path / "m.json").exists()


@settings(max_examples=400, deadline=None)
@given(st.text(alphabet="0123456789_.eE+-naifNIFty\u0661\uff11 x", min_size=1, max_size=8))
def test_the_format_is_what_numpys_reader_takes(text):
    """The header's and the slow path's test of a number agrees with numpy's C reader."""
    if text != text.strip() or "," in text:
        return  # (fields are stripped and split before they are read)
    assert parses_as_number(text) == _numpy_reads(text), text


@pytest.mark.parametrize("value", ["1e3", "-.5", "+2", "5.", "1E+05", "0.000"])
def test_every_form_of_the_format_is_read(tmp_path, value):
    series = read_series(_file(tmp_path, "velocity", value, quoted=True))
    assert series.n == 60


@pytest.mark.parametrize("option", ["trim", "fps", "max_gap"])
def test_an_integer_beyond_the_doubles_as_an_option_is_one_line(tmp_path, option):
    with pytest.raises(SymfallError, match=option.replace("_", "")[:3]):
        read_series(_file(tmp_path, "velocity", "1.5"), **{option: 10**400})
