r"""The layout of a velocity table: delimiter, header, columns and their units.

The helpers of :func:`symfall.series.read_series` that read a table's text: the delimiter is
detected (comma, semicolon, tab, else whitespace), lines starting with ``#`` are comments, a
header line is recognised when its fields are not all numbers; the time and velocity columns are
chosen by name (or 1-based position), by default the columns named ``t`` and ``v``, else the first
two numeric columns (the group column excluded).  Units: a ``# units: t in ms, v in cm/s`` comment
or the column name (``t [ms]``, ``time_ms``, ``velocity_m_per_s``) states them; the time column is
converted to seconds, a stated time unit that is not a time unit is refused.
"""

from __future__ import annotations

import csv
import io
import math
import re
import warnings
from typing import Sequence

import numpy as np

from ..errors import SymfallError

__all__ = [
    "DELIMITER_NAMES",
    "TIME_UNITS",
    "split_fields",
    "NUMBER",
    "parses_as_number",
    "detect_delimiter",
    "table_lines",
    "table_delimiter",
    "table_header",
    "parse_table",
    "bracket_unit",
    "declared_units",
    "lookup_unit",
    "frame_name",
    "resolve_column",
    "choose_columns",
    "check_numeric",
    "group_advice",
]

#: Name of each delimiter (None: whitespace), as :attr:`symfall.series.Series.delimiter` says it.
DELIMITER_NAMES: dict[str | None, str] = {",": "comma", ";": "semicolon", "\t": "tab",
                                          None: "whitespace"}

#: ``--delimiter`` spellings → the delimiter (None: whitespace).
_DELIMITER_ALIASES = {",": ",", "comma": ",", ";": ";", "semicolon": ";", "\t": "\t", "\\t": "\t",
                      "tab": "\t", "whitespace": None, "space": None, " ": None}

#: Column names that usually label trajectories (suggested as ``--group`` when time goes back).
_GROUP_LIKE = ("drop", "drops", "particle", "group", "trajectory", "traj", "run", "trial", "id")

#: Time units understood, as (multiplier, divisor) to seconds (exact: t·m/d, no rounded 1e-3).
TIME_UNITS: dict[str, tuple[int, int]] = {
    **dict.fromkeys(("s", "sec", "secs", "second", "seconds"), (1, 1)),
    **dict.fromkeys(("ms", "msec", "millisecond", "milliseconds"), (1, 1000)),
    **dict.fromkeys(("us", "\u00b5s", "\u03bcs", "microsecond", "microseconds"), (1, 1_000_000)),
    **dict.fromkeys(("ns", "nanosecond", "nanoseconds"), (1, 1_000_000_000)),
    **dict.fromkeys(("min", "mins", "minute", "minutes"), (60, 1)),
    **dict.fromkeys(("h", "hr", "hrs", "hour", "hours"), (3600, 1)),
}

#: Names taken as the time column before other numeric columns (``time``, ``t (s)``, ``time_ms``).
_TIME_NAME = re.compile(r"^\s*(t|time)(\s*[\[(].*|_[A-Za-z]+)?\s*$", re.IGNORECASE)
_VELOCITY_NAME = re.compile(r"^\s*(v|vel|velocity|speed)([^A-Za-z]|$)", re.IGNORECASE)
_FRAME_NAME = re.compile(r"^\s*frames?(_?(number|no|index)|\s*#)?\s*$", re.IGNORECASE)


def frame_name(name: str) -> bool:
    """True for a column name that says it counts frames: ``frame``, ``frames``,
    ``frame_number``, ``frameno``, ``frame_index``, ``frame #`` (any case); the one rule every
    reader uses."""
    return bool(_FRAME_NAME.match(name))

_UNITS_COMMENT = re.compile(r"^\s*#+\s*units?\s*:\s*(?P<body>.*?)\s*$", re.IGNORECASE)
_UNIT_ITEM = re.compile(r"^\s*(?P<col>\S.*?)\s+in\s+(?P<unit>\S.*?)\s*$")


# --------------------------------------------------------------------------------------------
# Lines, delimiter and header
# --------------------------------------------------------------------------------------------
#: The longest CSV field read (the csv module's default, 131072 characters, would end a long
#: line of a file with ``_csv.Error``; a field this long is refused as not a number instead).
CSV_FIELD_LIMIT = (1 << 31) - 1


def split_fields(line: str, delimiter: str | None) -> list[str]:
    """The fields of one line (whitespace-split when ``delimiter`` is None, else csv-split)."""
    if delimiter is None:
        return line.split()
    if csv.field_size_limit() < CSV_FIELD_LIMIT:
        csv.field_size_limit(CSV_FIELD_LIMIT)
    return [f.strip() for f in next(csv.reader([line], delimiter=delimiter))]


#: A number as a data file may write it (docs/input-format.md, "Numbers"): an optional sign,
#: ASCII digits with an optional decimal point and exponent, or nan / inf / infinity; what
#: numpy's and pyarrow's readers take, and nothing more of Python's float() (no ``1_000``, no
#: other scripts' digits, no surrounding space inside a field).
NUMBER = re.compile(r"[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|nan|inf(?:inity)?)",
                    re.ASCII | re.IGNORECASE)


def parses_as_number(text: str) -> bool:
    """True when the field is a number of the data files' format (:data:`NUMBER`)."""
    return NUMBER.fullmatch(text) is not None


def _number(text: str) -> float:
    """A field of a numeric column: a number of :data:`NUMBER`, or empty (NaN)."""
    if text == "":
        return math.nan
    if NUMBER.fullmatch(text) is None:
        raise ValueError(text)
    return float(text)


def detect_delimiter(sample: Sequence[str]) -> str | None:
    """Comma, semicolon or tab if it occurs in every sample line (preferring one that splits
    every line into the same number of fields), else whitespace (None)."""
    present = [d for d in (",", ";", "\t") if all(d in line for line in sample)]
    for d in present:
        if len({len(split_fields(line, d)) for line in sample}) == 1:
            return d
    return present[0] if present else None


def content_lines(lines: Sequence[str]) -> list[int]:
    """Indices of the lines that are neither blank nor ``#`` comments."""
    return [i for i, line in enumerate(lines)
            if line.strip() and not line.lstrip().startswith("#")]


def _content_lines(lines: Sequence[str]) -> list[int]:
    """Indices of the first six lines that are neither blank nor ``#`` comments."""
    return content_lines(lines)[:6]


def table_lines(text: str, path: str) -> tuple[list[str], list[int]]:
    """(lines of the head of ``text``, indices of its first six content lines).

    Only the head of the file is split here (a 10⁶-row file is parsed by pyarrow's or numpy's
    C reader, :func:`parse_table`).
    """
    head = text[:65536]
    lines = head.splitlines()
    if len(head) < len(text):
        lines = lines[:-1]  # the last line of the head may be cut
    content = _content_lines(lines)
    if len(content) < 2 and len(head) < len(text):
        lines = text.splitlines()
        content = _content_lines(lines)
    if not content:
        raise SymfallError(f"{path} is empty (only comments)")
    return lines, content


def table_delimiter(lines: Sequence[str], content: Sequence[int],
                    delimiter: str | None) -> str | None:
    """The delimiter: ``delimiter`` by name (``--delimiter``), else detected on the content."""
    if delimiter is None:
        return detect_delimiter([lines[i] for i in content])
    if delimiter not in _DELIMITER_ALIASES:
        raise SymfallError(f"unknown delimiter {delimiter!r}; use comma, semicolon, tab or whitespace")
    return _DELIMITER_ALIASES[delimiter]


def table_header(lines: Sequence[str], content: Sequence[int], delim: str | None,
                 path: str) -> tuple[list[str], int]:
    """(column names, index of the first data line); ``column1``, … without a header line."""
    first = split_fields(lines[content[0]], delim)
    has_header = not all(parses_as_number(f) for f in first if f != "") or all(f == "" for f in first)
    ncols = len(first)
    if has_header:
        names = [f.strip().strip('"').strip("'") or f"column{j + 1}" for j, f in enumerate(first)]
        if len(content) < 2:
            raise SymfallError(f"{path}: no data rows (only a header and comments)")
        return names, content[0] + 1
    return [f"column{j + 1}" for j in range(ncols)], content[0]


def parse_table(text: str, delimiter: str | None, first_data_line: int, ncols: int, path: str):
    """All columns as lists: numeric columns as float arrays, others as str arrays.

    Fast paths: pyarrow's CSV reader (when installed) on a large, plain block of
    finite numbers, else numpy's C parser on the whole numeric block; both read every decimal
    number to the nearest double, so the columns are the same bit for bit.  Slow path (quoted or
    non-numeric fields, empty fields): the csv module, empty fields read as NaN.
    """
    block = _arrow_block(text, delimiter, first_data_line, ncols)
    if block is not None:
        return block, [True] * ncols
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            block = np.loadtxt(
                io.StringIO(text), delimiter=delimiter, comments="#", skiprows=first_data_line,
                ndmin=2, dtype=float,
            )
        if block.shape[1] == ncols:
            return [block[:, j] for j in range(ncols)], [True] * ncols
    except (ValueError, UserWarning):
        pass
    return _parse_rows(_table_rows(text, delimiter, first_data_line, ncols, path), ncols)


_ARROW_MIN_CHARS = 1 << 20  # below this, importing pyarrow costs more than it saves


def _data_offset(text: str, first_data_line: int) -> int | None:
    """Index in ``text`` of line ``first_data_line`` (lines ending in ``\\n``), or None when
    :meth:`str.splitlines` would count the lines before it differently."""
    pos = 0
    for _ in range(first_data_line):
        pos = text.find("\n", pos) + 1
        if pos == 0:
            return None
    return pos if len(text[:pos].splitlines()) == first_data_line else None


def _arrow_block(text: str, delimiter: str | None, first_data_line: int, ncols: int):
    """The columns of a large block of finite numbers read by pyarrow, or None (then numpy).

    Only a plain block qualifies: ASCII, a single-character delimiter, no ``#`` (comments), no
    carriage return, quote or empty field, ``ncols`` fields on every line, every value finite;
    anything else is left to numpy's reader, which gives the messages.
    """
    if delimiter is None or len(text) < _ARROW_MIN_CHARS:
        return None
    try:
        import pyarrow as pa
        import pyarrow.csv as pacsv
    except ImportError:
        return None
    pos = _data_offset(text, first_data_line)
    if pos is None:
        return None
    if any(text.find(c, pos) >= 0 for c in ('#', '\r', '"', "'")):
        return None
    try:
        body = text[pos:].encode("ascii")
        table = pacsv.read_csv(
            pa.py_buffer(body),
            read_options=pacsv.ReadOptions(autogenerate_column_names=True, use_threads=False),
            parse_options=pacsv.ParseOptions(delimiter=delimiter, quote_char=False),
            convert_options=pacsv.ConvertOptions(null_values=[], strings_can_be_null=False,
                                                 quoted_strings_can_be_null=False),
        )
    except (UnicodeEncodeError, pa.ArrowException):
        return None
    if table.num_columns != ncols or table.num_rows == 0:
        return None
    columns = []
    for col in table.columns:
        if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)) or col.null_count:
            return None
        values = np.array(col.to_numpy(), dtype=float)  # an own, writable copy
        if not np.isfinite(values).all() or (pa.types.is_integer(col.type) and (values == 0).any()):
            return None  # (an integer "-0" would lose the sign numpy keeps)
        columns.append(values)
    return columns


def _table_rows(text: str, delimiter: str | None, first_data_line: int, ncols: int,
                path: str) -> list[list[str]]:
    """The data lines' fields (the slow path of :func:`parse_table`), ``ncols`` on every line."""
    lines = text.splitlines()
    rows: list[list[str]] = []
    for lineno in range(first_data_line, len(lines)):
        line = lines[lineno]
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = split_fields(line, delimiter)
        if len(fields) != ncols:
            raise SymfallError(
                f"{path}: line {lineno + 1} has {len(fields)} fields, expected {ncols}"
            )
        rows.append(fields)
    if not rows:
        raise SymfallError(f"{path}: no data rows (only a header and comments)")
    return rows


def _parse_rows(rows: list[list[str]], ncols: int):
    """Columns of ``rows``: float arrays (empty fields NaN) where every field is a number."""
    columns, numeric = [], []
    for j in range(ncols):
        raw = [r[j] for r in rows]
        try:
            columns.append(np.array([_number(x) for x in raw], dtype=float))
            numeric.append(True)
        except ValueError:
            columns.append(np.array(raw, dtype=object))
            numeric.append(False)
    return columns, numeric


# --------------------------------------------------------------------------------------------
# Units
# --------------------------------------------------------------------------------------------
def bracket_unit(name: str) -> str | None:
    """The unit a column name states in brackets at its end (``v [m/s]``, ``t (ms)``)."""
    m = re.search(r"[\[(]\s*([^\])]+?)\s*[\])]\s*$", name)
    return m.group(1) if m else None


def _split_top_level(text: str) -> list[str]:
    """Split at commas and semicolons that are not inside parentheses or brackets."""
    items, depth, cur = [], 0, []
    for ch in text:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth = max(0, depth - 1)
        if ch in ",;" and depth == 0:
            items.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    items.append("".join(cur))
    return items


def declared_units(lines: Sequence[str]) -> dict[str, str]:
    """Column units stated by comment lines of the form ``# units: t in s, v in cm/s (note)``.

    Returns ``{column name: unit}``; a trailing parenthesised note after a unit (``(downward
    positive)``) is dropped.  The first statement of a column wins.
    """
    out: dict[str, str] = {}
    for line in lines:
        m = _UNITS_COMMENT.match(line)
        if not m:
            continue
        for item in _split_top_level(m.group("body")):
            mi = _UNIT_ITEM.match(item)
            if not mi:
                continue
            unit = re.sub(r"\s*\([^()]*\)\s*$", "", mi.group("unit")).strip()
            if unit:
                out.setdefault(mi.group("col").strip(), unit)
    return out


def lookup_unit(declared: dict[str, str], name: str) -> str | None:
    """The declared unit of column ``name`` (exact name first, then case-insensitively)."""
    if name in declared:
        return declared[name]
    lowered = {k.lower(): u for k, u in declared.items()}
    return lowered.get(name.lower())


# --------------------------------------------------------------------------------------------
# Choosing the columns
# --------------------------------------------------------------------------------------------
def resolve_column(name: str, names: list[str], what: str, path: str) -> int:
    """Index of column ``name`` (exact, case-insensitive, or a 1-based position) in ``names``."""
    if name in names:
        return names.index(name)
    lowered = [n.lower() for n in names]
    if name.lower() in lowered:
        return lowered.index(name.lower())
    if name.isdigit() and 1 <= int(name) <= len(names):
        return int(name) - 1
    raise SymfallError(
        f"{path}: no {what} column {name!r}; columns are {', '.join(repr(n) for n in names)}"
    )


def _default_columns(names: list[str], numeric: list[bool], taken: set, t_idx, v_idx,
                     time_given: bool, velocity_given: bool, path: str) -> tuple[int, int]:
    """(time, velocity) column not given: ``t`` and ``v`` by name, else the first free numeric
    (for the time: a time-like name such as ``time_ms`` or ``t (s)`` first, then a frame column;
    for the velocity: a velocity-like name such as ``velocity_m_per_s`` or ``v_cm_s`` first)."""
    if not time_given and not velocity_given and "t" in names and "v" in names:
        return names.index("t"), names.index("v")
    candidates = [j for j in range(len(names)) if numeric[j] and j not in taken]
    if not any(numeric):
        raise SymfallError(f"{path}: no numeric columns")
    timeish = [j for j in candidates if _TIME_NAME.match(names[j])] + [
        j for j in candidates if frame_name(names[j])]
    if not time_given and "t" in names and names.index("t") not in taken:
        t_idx = names.index("t")
        taken.add(t_idx)
        candidates = [j for j in candidates if j != t_idx]
    elif not time_given and timeish:
        t_idx = timeish[0]
        candidates = [j for j in candidates if j != t_idx]
    elif not time_given:
        if not candidates:
            raise SymfallError(f"{path}: no numeric column left for the time (--time-col)")
        t_idx = candidates.pop(0)
    if not velocity_given and "v" in names and names.index("v") not in taken | {t_idx}:
        v_idx = names.index("v")
    elif not velocity_given:
        candidates = [j for j in candidates if j != t_idx]
        candidates.sort(key=lambda j: not _VELOCITY_NAME.match(names[j]))  # velocity-like first
        if not candidates:
            raise SymfallError(
                f"{path}: only one numeric column ({names[t_idx]!r}); a time and a "
                "velocity column are needed (--time-col, --velocity-col)"
            )
        v_idx = candidates[0]
    return t_idx, v_idx


def choose_columns(names: list[str], numeric: list[bool], time_col: str | None,
                   velocity_col: str | None, group_col: str | None,
                   path: str, avoid=frozenset(), what: str = "velocity") -> tuple[int, int, int | None]:
    """(time, velocity, group or None) column indices: the given ones, else the defaults (never
    a column of ``avoid``, such as an unnamed index or a group-like column).  ``what`` names the
    second column in messages (``"position"`` for ``--position-col``)."""
    g_idx = resolve_column(group_col, names, "group", path) if group_col is not None else None
    t_idx = v_idx = None
    if time_col is not None:
        t_idx = resolve_column(time_col, names, "time", path)
    if velocity_col is not None:
        v_idx = resolve_column(velocity_col, names, what, path)
    if time_col is None or velocity_col is None:
        taken = {g_idx} | set(avoid) | ({t_idx} if time_col is not None else set()) | (
            {v_idx} if velocity_col is not None else set())
        t_idx, v_idx = _default_columns(names, numeric, taken, t_idx, v_idx,
                                        time_col is not None, velocity_col is not None, path)
    if t_idx == v_idx:
        raise SymfallError(f"{path}: the time and velocity columns are the same ({names[t_idx]!r})")
    return t_idx, v_idx, g_idx


def check_numeric(columns: list, numeric: list[bool], names: list[str], t_idx: int, v_idx: int,
                  path: str) -> None:
    """Refuse a time or velocity column that holds a field that is not a number."""
    for idx, what in ((t_idx, "time"), (v_idx, "velocity")):
        if not numeric[idx]:
            bad = next(x for x in columns[idx] if not parses_as_number(x or "nan"))
            raise SymfallError(f"{path}: {what} column {names[idx]!r} is not numeric (value {bad!r})")


def group_advice(names: Sequence[str]) -> str:
    """``; … pass --group NAME …`` for the first column whose name labels trajectories."""
    for name in names:
        if name.strip().lower() in _GROUP_LIKE:
            return (f"; if column {name!r} labels separate trajectories (drops, runs), pass "
                    f"--group {name}")
    return ""
