r"""Reading and validating a velocity series: the first stage of symfall's pipeline.

A velocity series is a text table (CSV and friends) with a time column (seconds) and a velocity
column, optionally a group column when one file holds several trajectories (one per drop, say).
:func:`read_series` turns such a file into a validated, frozen :class:`Series`; the checks are
made here, at the door, so every later stage may trust its input:

* the file exists, is not empty and is text (a binary file is refused);
* the delimiter is detected (comma, semicolon, tab, else whitespace), lines starting with ``#``
  are comments, a header line is recognised when its fields are not all numbers;
* the columns: ``--time-col`` / ``--velocity-col`` by name (or 1-based position), by default the
  columns named ``t`` and ``v``, else the first two numeric columns (the group column excluded);
* NaN or infinite values are refused, or dropped with ``drop_nonfinite=True``;
* time strictly increases within each trajectory;
* the velocity is not constant;
* sampling that is not uniform (a step more than 1 % away from the median step) is resampled
  linearly onto the median step, with a warning (``resample=False`` refuses instead); a gap
  longer than ``max_gap`` median steps (default :data:`MAX_GAP_STEPS`) is refused rather than
  filled with interpolated samples, and so is a resampled series too large for the memory, both
  before anything is allocated;
* a series whose velocities are mostly negative is a fall recorded with an up-positive
  convention: the speed −v is used, with a warning (``sign="keep"`` keeps v as it is).

Units.  Time in seconds; :attr:`Series.dt` is the time step in seconds per sample.  A time column
that says it is in another unit (ms, us, ns, min, h), by a comment line ``# units: t in ms`` or by
its name (``t [ms]``, ``time_ms``), is converted to seconds; a stated unit that is not a time unit
is refused.  Velocities are in the data's unit (:attr:`Series.velocity_unit`): the one a comment
line ``# units: t in s, v in cm/s (downward positive)`` gives for the velocity column (a trailing
parenthesised note is dropped), else the one its name says (``velocity_m_per_s``, ``v [m/s]``),
else ``"unknown"``.  Later stages measure time in samples (one step = one sample, as in the
paper's recursions).

Every problem raises :class:`~symfall.errors.SymfallError` with a one-line message.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import SymfallError
from ..io import note_input

__all__ = [
    "Series",
    "read_series",
    "series_from_arrays",
    "JITTER_TOLERANCE",
    "MAX_GAP_STEPS",
    "wide_text_encoding",
    "SIGN_MODES",
]

#: Largest relative deviation of a time step from the median step still taken as uniform (1 %).
JITTER_TOLERANCE: float = 0.01

#: Longest gap between two samples (in median time steps) the resampler fills by default; a
#: longer one is refused (``max_gap`` / ``--max-gap STEPS`` allows it).
MAX_GAP_STEPS: float = 100

#: Bytes the resampler holds per resampled sample (t, v, group index; the parts and the whole).
_RESAMPLE_BYTES_PER_SAMPLE = 48

#: Column names that usually label trajectories (suggested as ``--group`` when time goes back).
_GROUP_LIKE = ("drop", "drops", "particle", "group", "trajectory", "traj", "run", "trial", "id")

#: Sign handling: ``auto`` flips a mostly negative series, ``keep`` never flips, ``flip`` always.
SIGN_MODES: tuple[str, ...] = ("auto", "keep", "flip")

_DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab", None: "whitespace"}
_BINARY_PROBE = 8192


def wide_text_encoding(raw: bytes) -> str | None:
    """``"UTF-16"`` or ``"UTF-32"`` when ``raw`` starts like text in one of those encodings: a
    byte-order mark, or ASCII with a NUL byte after (or before) every character; else None."""
    if raw[:4] in (b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff"):
        return "UTF-32"
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return "UTF-16"
    probe = raw[:_BINARY_PROBE]
    probe = probe[: len(probe) - len(probe) % 2]
    if len(probe) < 8:
        return None
    text_bytes = set(range(0x20, 0x7F)) | {0x09, 0x0A, 0x0D}
    for chars, nuls in ((probe[0::2], probe[1::2]), (probe[1::2], probe[0::2])):
        if not nuls.strip(b"\x00") and all(b in text_bytes for b in chars):
            return "UTF-16"
    return None


def _group_advice(names: Sequence[str]) -> str:
    """``; … pass --group NAME …`` for the first column whose name labels trajectories."""
    for name in names:
        if name.strip().lower() in _GROUP_LIKE:
            return (f"; if column {name!r} labels separate trajectories (drops, runs), pass "
                    f"--group {name}")
    return ""


@dataclass(frozen=True, eq=False)
class Series:
    """A validated, uniformly sampled velocity series, possibly of several trajectories.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], strictly increasing within each trajectory, uniform step :attr:`dt`.
    v : numpy.ndarray
        Velocity [data unit] at each sample, after the sign handling (the speed −v if flipped).
    group_index : numpy.ndarray
        Integer trajectory index of each sample (0 … len(groups)−1; all 0 without groups).
        Samples of one trajectory are contiguous and in time order.
    groups : tuple of str
        Group labels in order of first appearance; empty when the file has no group column.
    dt : float
        Time step [s per sample] (the median step of the raw data).
    path : str or None
        The file read, or None for arrays.
    sha256 : str or None
        SHA-256 of the file's bytes, or None for arrays.
    columns : dict
        ``{"time": name, "velocity": name, "group": name or None}``.
    velocity_unit : str
        Unit of v, from a ``# units: … v in cm/s`` comment or the column name (``"unknown"``
        when neither says).
    resampled : bool
        True when the raw steps jittered by more than 1 % and the series was resampled.
    jitter : float
        Largest relative deviation of a raw time step from the median step (dimensionless).
    sign : str
        ``"keep"`` or ``"flipped"`` (the speed −v is stored in :attr:`v`).
    n_raw : int
        Rows read from the file (before dropping non-finite rows and resampling).
    n_dropped : int
        Rows dropped because of NaN or infinite values (``drop_nonfinite``).
    delimiter : str
        ``"comma"``, ``"semicolon"``, ``"tab"``, ``"whitespace"`` (``"arrays"`` for arrays).
    """

    t: np.ndarray
    v: np.ndarray
    group_index: np.ndarray
    groups: tuple[str, ...]
    dt: float
    path: str | None = None
    sha256: str | None = None
    columns: dict = field(default_factory=lambda: {"time": "t", "velocity": "v", "group": None})
    velocity_unit: str = "unknown"
    resampled: bool = False
    jitter: float = 0.0
    sign: str = "keep"
    n_raw: int = 0
    n_dropped: int = 0
    delimiter: str = "arrays"

    @property
    def n(self) -> int:
        """Number of samples (after resampling)."""
        return int(self.v.size)

    @property
    def n_groups(self) -> int:
        """Number of trajectories (1 when the series has no group column)."""
        return max(1, len(self.groups))

    def segments(self) -> list[slice]:
        """One slice per trajectory into :attr:`t` / :attr:`v` (contiguous, in time order)."""
        if self.v.size == 0:
            return []
        edges = np.flatnonzero(np.diff(self.group_index)) + 1
        bounds = [0, *edges.tolist(), self.v.size]
        return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]

    def to_dict(self) -> dict:
        """The model file's ``data`` object, without ``smooth`` (set by the fit)."""
        return {
            "path": self.path,
            "sha256": self.sha256,
            "n": self.n,
            "dt": self.dt,
            "units": {"time": "s", "velocity": self.velocity_unit},
            "resampled": self.resampled,
            "jitter": self.jitter,
            "sign": self.sign,
            "groups": list(self.groups),
            "columns": dict(self.columns),
            "delimiter": self.delimiter,
            "n_raw": self.n_raw,
            "n_dropped": self.n_dropped,
        }


# --------------------------------------------------------------------------------------------
# Reading the table
# --------------------------------------------------------------------------------------------
def _split_fields(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return [f.strip() for f in next(csv.reader([line], delimiter=delimiter))]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _detect_delimiter(sample: Sequence[str]) -> str | None:
    """Comma, semicolon or tab if it occurs in every sample line (preferring one that splits
    every line into the same number of fields), else whitespace (None)."""
    present = [d for d in (",", ";", "\t") if all(d in line for line in sample)]
    for d in present:
        if len({len(_split_fields(line, d)) for line in sample}) == 1:
            return d
    return present[0] if present else None


def _bracket_unit(name: str) -> str | None:
    """The unit a column name states in brackets at its end (``v [m/s]``, ``t (ms)``)."""
    m = re.search(r"[\[(]\s*([^\])]+?)\s*[\])]\s*$", name)
    return m.group(1) if m else None


def _velocity_unit(name: str, declared: dict[str, str] | None = None) -> str:
    """Unit of the velocity column: a ``# units:`` comment naming the column, else the column
    name (``v [m/s]``, ``velocity_m_per_s``), else ``"unknown"``."""
    unit = _lookup_unit(declared or {}, name)
    if unit is not None:
        return unit
    unit = _bracket_unit(name)
    if unit is not None:
        return unit
    m = re.search(r"_([A-Za-z]+)_per_([A-Za-z]+)$", name)
    if m:
        return f"{m.group(1)}/{m.group(2)}"
    return "unknown"


#: Time units understood, as (multiplier, divisor) to seconds (exact: t·m/d, no rounded 1e-3).
_TIME_UNITS: dict[str, tuple[int, int]] = {
    **dict.fromkeys(("s", "sec", "secs", "second", "seconds"), (1, 1)),
    **dict.fromkeys(("ms", "msec", "millisecond", "milliseconds"), (1, 1000)),
    **dict.fromkeys(("us", "\u00b5s", "\u03bcs", "microsecond", "microseconds"), (1, 1_000_000)),
    **dict.fromkeys(("ns", "nanosecond", "nanoseconds"), (1, 1_000_000_000)),
    **dict.fromkeys(("min", "mins", "minute", "minutes"), (60, 1)),
    **dict.fromkeys(("h", "hr", "hrs", "hour", "hours"), (3600, 1)),
}

_UNITS_COMMENT = re.compile(r"^\s*#+\s*units?\s*:\s*(?P<body>.*?)\s*$", re.IGNORECASE)
_UNIT_ITEM = re.compile(r"^\s*(?P<col>\S.*?)\s+in\s+(?P<unit>\S.*?)\s*$")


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


def _declared_units(lines: Sequence[str]) -> dict[str, str]:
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


def _lookup_unit(declared: dict[str, str], name: str) -> str | None:
    if name in declared:
        return declared[name]
    lowered = {k.lower(): u for k, u in declared.items()}
    return lowered.get(name.lower())


def _time_scale(name: str, declared: dict[str, str], path: str) -> tuple[int, int]:
    """(multiplier, divisor) turning the time column into seconds.

    The unit is the ``# units:`` comment's for the column, else the one in brackets at the end of
    its name (``t [ms]``), else a recognised suffix (``t_s``, ``time_ms``), else seconds.  A unit
    stated in the comment or in brackets that is not a time unit is refused.
    """
    for unit, source in ((_lookup_unit(declared, name), "the '# units:' comment"),
                         (_bracket_unit(name), "the column name")):
        if unit is None:
            continue
        key = unit.strip()
        key = key if key in _TIME_UNITS else key.lower()
        if key in _TIME_UNITS:
            return _TIME_UNITS[key]
        raise SymfallError(
            f"{path}: time column {name!r} is in {unit!r} ({source}), not a time unit symfall "
            f"knows ({', '.join(('s', 'ms', 'us', 'ns', 'min', 'h'))}); convert it to seconds"
        )
    m = re.search(r"_([A-Za-z]+)$", name)
    if m and m.group(1).lower() in _TIME_UNITS:
        return _TIME_UNITS[m.group(1).lower()]
    return (1, 1)


def _resolve(name: str, names: list[str], what: str, path: str) -> int:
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


def _parse_table(text: str, delimiter: str | None, first_data_line: int, ncols: int, path: str):
    """All columns as lists: numeric columns as float arrays, others as str arrays.

    Fast path: numpy's C parser on the whole numeric block.  Slow path (quoted or non-numeric
    fields, empty fields): the csv module, empty fields read as NaN.
    """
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
    lines = text.splitlines()
    rows: list[list[str]] = []
    for lineno in range(first_data_line, len(lines)):
        line = lines[lineno]
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = _split_fields(line, delimiter)
        if len(fields) != ncols:
            raise SymfallError(
                f"{path}: line {lineno + 1} has {len(fields)} fields, expected {ncols}"
            )
        rows.append(fields)
    if not rows:
        raise SymfallError(f"{path}: no data rows (only a header and comments)")
    columns, numeric = [], []
    for j in range(ncols):
        raw = [r[j] for r in rows]
        try:
            columns.append(np.array([float(x) if x != "" else math.nan for x in raw]))
            numeric.append(True)
        except ValueError:
            columns.append(np.array(raw, dtype=object))
            numeric.append(False)
    return columns, numeric


def _label(x) -> str:
    if isinstance(x, (float, np.floating)) and math.isfinite(x) and float(x).is_integer():
        return str(int(x))
    return str(x)


def read_series(
    path: str | os.PathLike,
    *,
    time_col: str | None = None,
    velocity_col: str | None = None,
    group_col: str | None = None,
    delimiter: str | None = None,
    drop_nonfinite: bool = False,
    resample: bool = True,
    sign: str = "auto",
    max_gap: float | None = None,
) -> Series:
    """Read a velocity series from a text table and validate it.

    Parameters
    ----------
    path : str or path-like
        The table: CSV, semicolon- or tab-separated, or whitespace-separated; ``#`` lines are
        comments; an optional header line names the columns.
    time_col, velocity_col : str, optional
        Column names (or 1-based positions).  Default: the columns named ``t`` and ``v``, else the
        first two numeric columns (not counting the group column).  Time is in seconds.
    group_col : str, optional
        Column that labels the trajectory of each row (for example one per drop).  Derivatives
        are later taken within a trajectory, never across two.
    delimiter : str, optional
        Force ``","``, ``";"``, ``"\\t"`` or ``"whitespace"`` instead of detecting it.
    drop_nonfinite : bool
        Drop rows whose time or velocity is NaN or infinite instead of refusing the file.
    resample : bool
        Resample a jittered series (> 1 % step deviation) linearly onto the median step (with a
        warning); False refuses such a series.
    sign : {"auto", "keep", "flip"}
        ``auto`` fits the speed −v of a mostly negative series (a fall recorded up-positive).
    max_gap : float, optional
        Longest gap between two samples, in median time steps, that the resampler fills
        (default :data:`MAX_GAP_STEPS`; ``--max-gap STEPS``).  A longer gap is refused.

    Returns
    -------
    Series

    Raises
    ------
    SymfallError
        For every problem with the file or its content (one-line message).
    """
    spath = str(path)
    p = Path(path)
    if not p.exists():
        raise SymfallError(f"no such file: {spath}")
    if not p.is_file():
        raise SymfallError(f"not a file: {spath}")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise SymfallError(f"cannot read {spath}: {exc.strerror or exc}") from None
    note_input(p)  # an output of this command may not replace it (symfall.io)
    if not raw or raw.isspace():  # (no copy of a large file, unlike raw.strip())
        raise SymfallError(f"{spath} is empty")
    wide = wide_text_encoding(raw)
    if wide is not None:
        raise SymfallError(f"{spath} looks like {wide} text; save it as UTF-8 (for example "
                           "'CSV UTF-8' in a spreadsheet, or iconv -t UTF-8) and read that")
    if b"\x00" in raw[:_BINARY_PROBE]:
        raise SymfallError(f"{spath} is not a text table (binary data)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        try:
            text = raw.decode("latin-1")
        except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes every byte
            raise SymfallError(f"{spath} is not a text table (binary data)") from None
        printable = sum(ch.isprintable() or ch in "\r\n\t" for ch in text[:_BINARY_PROBE])
        if printable < 0.95 * min(len(text), _BINARY_PROBE):
            raise SymfallError(f"{spath} is not a text table (binary data)")
    sha256 = hashlib.sha256(raw).hexdigest()

    # Only the head of the file is split here (a 10⁶-row file is parsed by numpy's C reader).
    head = text[:65536]
    lines = head.splitlines()
    if len(head) < len(text):
        lines = lines[:-1]  # the last line of the head may be cut
    content = [i for i, line in enumerate(lines)
               if line.strip() and not line.lstrip().startswith("#")][:6]
    if len(content) < 2 and len(head) < len(text):
        lines = text.splitlines()
        content = [i for i, line in enumerate(lines)
                   if line.strip() and not line.lstrip().startswith("#")][:6]
    if not content:
        raise SymfallError(f"{spath} is empty (only comments)")
    if delimiter is None:
        delim = _detect_delimiter([lines[i] for i in content])
    else:
        aliases = {",": ",", "comma": ",", ";": ";", "semicolon": ";", "\t": "\t", "\\t": "\t",
                   "tab": "\t", "whitespace": None, "space": None, " ": None}
        if delimiter not in aliases:
            raise SymfallError(f"unknown delimiter {delimiter!r}; use comma, semicolon, tab or whitespace")
        delim = aliases[delimiter]
    first = _split_fields(lines[content[0]], delim)
    has_header = not all(_is_number(f) for f in first if f != "") or all(f == "" for f in first)
    ncols = len(first)
    if has_header:
        names = [f.strip().strip('"').strip("'") or f"column{j + 1}" for j, f in enumerate(first)]
        if len(content) < 2:
            raise SymfallError(f"{spath}: no data rows (only a header and comments)")
        first_data = content[0] + 1
    else:
        names = [f"column{j + 1}" for j in range(ncols)]
        first_data = content[0]
    columns, numeric = _parse_table(text, delim, first_data, ncols, spath)
    n_raw = int(columns[0].size)

    g_idx = _resolve(group_col, names, "group", spath) if group_col is not None else None
    if time_col is not None:
        t_idx = _resolve(time_col, names, "time", spath)
    if velocity_col is not None:
        v_idx = _resolve(velocity_col, names, "velocity", spath)
    time_default = time_col is None and "t" not in names
    if time_col is None or velocity_col is None:
        taken = {g_idx} | ({t_idx} if time_col is not None else set()) | (
            {v_idx} if velocity_col is not None else set())
        if time_col is None and velocity_col is None and "t" in names and "v" in names:
            t_idx, v_idx = names.index("t"), names.index("v")
        else:
            candidates = [j for j in range(ncols) if numeric[j] and j not in taken]
            if not any(numeric):
                raise SymfallError(f"{spath}: no numeric columns")
            if time_col is None and "t" in names and names.index("t") not in taken:
                t_idx = names.index("t")
                taken.add(t_idx)
                candidates = [j for j in candidates if j != t_idx]
            elif time_col is None:
                if not candidates:
                    raise SymfallError(f"{spath}: no numeric column left for the time (--time-col)")
                t_idx = candidates.pop(0)
            if velocity_col is None and "v" in names and names.index("v") not in taken | {t_idx}:
                v_idx = names.index("v")
            elif velocity_col is None:
                candidates = [j for j in candidates if j != t_idx]
                if not candidates:
                    raise SymfallError(
                        f"{spath}: only one numeric column ({names[t_idx]!r}); a time and a "
                        "velocity column are needed (--time-col, --velocity-col)"
                    )
                v_idx = candidates[0]
    if t_idx == v_idx:
        raise SymfallError(f"{spath}: the time and velocity columns are the same ({names[t_idx]!r})")
    for idx, what in ((t_idx, "time"), (v_idx, "velocity")):
        if not numeric[idx]:
            bad = next(x for x in columns[idx] if not _is_number(x or "nan"))
            raise SymfallError(f"{spath}: {what} column {names[idx]!r} is not numeric (value {bad!r})")
    declared = _declared_units([line for line in lines if line.lstrip().startswith("#")])
    mul, div = _time_scale(names[t_idx], declared, spath)
    t_col = columns[t_idx]
    if (mul, div) != (1, 1):
        t_col = t_col * mul if div == 1 else t_col / div
    labels = None
    if g_idx is not None:
        if g_idx in (t_idx, v_idx):
            raise SymfallError(f"{spath}: the group column {names[g_idx]!r} is also the time or velocity column")
        labels = columns[g_idx]
    return series_from_arrays(
        t_col, columns[v_idx], group=labels, drop_nonfinite=drop_nonfinite,
        resample=resample, sign=sign, path=spath, sha256=sha256,
        columns={"time": names[t_idx], "velocity": names[v_idx],
                 "group": names[g_idx] if g_idx is not None else None},
        velocity_unit=_velocity_unit(names[v_idx], declared), delimiter=_DELIMITERS[delim], n_raw=n_raw,
        max_gap=max_gap,
        _advice={"time_default": time_default,
                 "other_columns": [n for j, n in enumerate(names)
                                   if j != v_idx and (j != t_idx or time_default)]},
    )


# --------------------------------------------------------------------------------------------
# Validation (shared by files and arrays)
# --------------------------------------------------------------------------------------------
def series_from_arrays(
    t,
    v,
    *,
    group=None,
    drop_nonfinite: bool = False,
    resample: bool = True,
    sign: str = "auto",
    path: str | None = None,
    sha256: str | None = None,
    columns: dict | None = None,
    velocity_unit: str = "unknown",
    delimiter: str = "arrays",
    n_raw: int | None = None,
    max_gap: float | None = None,
    _advice: dict | None = None,
) -> Series:
    """Validate time [s] and velocity arrays (and optional group labels) into a :class:`Series`.

    The same checks as :func:`read_series` (which calls this): finite values, time strictly
    increasing within each trajectory, non-constant velocity, resampling of a jittered series,
    sign handling.  ``where`` in messages is ``path`` (or ``"series"``).  ``max_gap`` is the
    longest gap (in median time steps) the resampler fills (default :data:`MAX_GAP_STEPS`).
    ``_advice`` (from :func:`read_series`, messages only): ``time_default`` (the time column was
    chosen by default) and ``other_columns`` (the file's other column names).
    """
    where = path or "series"
    if sign not in SIGN_MODES:
        raise SymfallError(f"unknown sign mode {sign!r}; choose one of {', '.join(SIGN_MODES)}")
    max_gap = _check_max_gap(max_gap)
    advice = dict(_advice or {})
    tname = (columns or {}).get("time") or "t"
    t = np.asarray(t, dtype=float).ravel()
    v = np.asarray(v, dtype=float).ravel()
    if t.shape != v.shape:
        raise SymfallError(f"{where}: time and velocity have different lengths ({t.size}, {v.size})")
    if t.size == 0:
        raise SymfallError(f"{where}: no samples")
    n_raw = int(t.size) if n_raw is None else int(n_raw)
    if group is not None:
        group = np.asarray(group, dtype=object).ravel()
        if group.shape != t.shape:
            raise SymfallError(f"{where}: the group column has {group.size} rows, expected {t.size}")
        group = np.array([_label(g) for g in group], dtype=object)
    rows = np.arange(t.size)  # data row (0-based) of each sample, for messages

    bad = ~(np.isfinite(t) & np.isfinite(v))
    n_dropped = 0
    if bad.any():
        nbad = int(bad.sum())
        if not drop_nonfinite:
            first = int(np.flatnonzero(bad)[0])
            raise SymfallError(
                f"{where}: {nbad} row(s) with NaN or infinite time or velocity (first at data row "
                f"{first + 1}); use --drop-nonfinite to drop them"
            )
        keep = ~bad
        t, v, rows = t[keep], v[keep], rows[keep]
        if group is not None:
            group = group[keep]
        n_dropped = nbad
        if t.size == 0:
            raise SymfallError(f"{where}: no finite samples left after dropping {nbad} row(s)")

    if group is not None:
        labels, first_seen, codes = np.unique(group.astype(str), return_index=True, return_inverse=True)
        order_of_label = np.argsort(first_seen, kind="stable")
        rank = np.empty_like(order_of_label)
        rank[order_of_label] = np.arange(order_of_label.size)
        gidx = rank[codes.ravel()]
        groups = tuple(str(labels[i]) for i in order_of_label)
        perm = np.argsort(gidx, kind="stable")
        t, v, gidx, rows = t[perm], v[perm], gidx[perm], rows[perm]
    else:
        gidx = np.zeros(t.size, dtype=np.int64)
        groups = ()

    edges = np.flatnonzero(np.diff(gidx)) + 1
    bounds = [0, *edges.tolist(), t.size]
    segs = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    steps = []
    for k, s in enumerate(segs):
        d = np.diff(t[s])
        if d.size and (d <= 0).any():
            i = int(np.flatnonzero(d <= 0)[0])
            g = f" in group {groups[k]!r}" if groups else ""
            row = int(rows[s][i + 1]) + 1
            chosen = (" (taken as the time by default; pick another with --time-col)"
                      if advice.get("time_default") else "")
            hint = "" if groups else _group_advice(advice.get("other_columns", ()))
            raise SymfallError(
                f"{where}: time is not increasing{g}: column {tname!r}{chosen} goes from "
                f"{t[s][i]:g} s to {t[s][i + 1]:g} s at data row {row}{hint}"
            )
        steps.append(d)
    all_steps = np.concatenate(steps)
    if all_steps.size == 0:
        raise SymfallError(f"{where}: every trajectory has a single sample; no time step")
    if np.ptp(v) == 0:
        raise SymfallError(f"{where}: the velocity is constant (v = {v[0]:g}); there is nothing to fit")
    dt = float(np.median(all_steps))
    jitter = float(np.max(np.abs(all_steps - dt)) / dt)
    resampled = False
    if jitter > JITTER_TOLERANCE:
        if not resample:
            raise SymfallError(
                f"{where}: sampling is not uniform (a step deviates {100 * jitter:.3g}% from the "
                f"median step {dt:g} s, more than {100 * JITTER_TOLERANCE:g}%); drop --no-resample "
                "to resample it"
            )
        _check_gaps(where, steps, rows, segs, groups, dt, max_gap, tname)
        spans = [float(np.floor((t[s][-1] - t[s][0]) / dt * (1 + 1e-12))) + 1 for s in segs]
        from ..io import check_memory

        total = sum(spans)
        check_memory(_RESAMPLE_BYTES_PER_SAMPLE * total,
                     f"{where}: resampling onto the median step {dt:g} s ({total:.4g} samples)")
        lengths = [int(m) for m in spans]
        new_t, new_v, new_g = [], [], []
        for k, s in enumerate(segs):
            ts, vs = t[s], v[s]
            m = lengths[k]
            grid = ts[0] + dt * np.arange(m)
            new_t.append(grid)
            new_v.append(np.interp(grid, ts, vs))
            new_g.append(np.full(m, k, dtype=np.int64))
        t, v, gidx = np.concatenate(new_t), np.concatenate(new_v), np.concatenate(new_g)
        resampled = True
        warnings.warn(
            f"{where}: sampling is not uniform (a step deviates {100 * jitter:.3g}% from the median "
            f"step {dt:g} s, more than {100 * JITTER_TOLERANCE:g}%): resampled linearly onto the "
            f"median step ({t.size} samples)",
            stacklevel=2,
        )

    flipped = False
    if sign == "flip":
        flipped = True
    elif sign == "auto":
        share = float(np.mean(v < 0))
        if share > 0.5:
            flipped = True
            warnings.warn(
                f"{where}: {100 * share:.0f}% of the velocities are negative (a fall recorded "
                "up-positive): fitting the speed -v (use --sign keep to keep the sign)",
                stacklevel=2,
            )
    if flipped:
        v = -v
    t.setflags(write=False)
    v.setflags(write=False)
    gidx.setflags(write=False)
    return Series(
        t=t, v=v, group_index=gidx, groups=groups, dt=dt, path=path, sha256=sha256,
        columns=dict(columns or {"time": "t", "velocity": "v", "group": None}),
        velocity_unit=velocity_unit, resampled=resampled, jitter=jitter,
        sign="flipped" if flipped else "keep", n_raw=n_raw, n_dropped=n_dropped,
        delimiter=delimiter,
    )


def _check_max_gap(max_gap) -> float:
    """``max_gap`` as a float > 0 (inf allowed), default :data:`MAX_GAP_STEPS`."""
    if max_gap is None:
        return float(MAX_GAP_STEPS)
    try:
        value = float(max_gap)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(max_gap, bool) or not value > 0:
        raise SymfallError(f"max_gap (--max-gap) must be a number of time steps > 0, got {max_gap!r}")
    return value


def _check_gaps(where, steps, rows, segs, groups, dt, max_gap, tname) -> None:
    """Refuse the first time step longer than ``max_gap`` median steps ``dt`` (``steps``: the
    time steps of each trajectory, already computed)."""
    for k, (s, d) in enumerate(zip(segs, steps)):
        long = np.flatnonzero(d > max_gap * dt)
        if not long.size:
            continue
        i = int(long[0])
        gap = float(d[i])
        n_steps = gap / dt
        more = f" (and {long.size - 1} more)" if long.size > 1 else ""
        g = f" in group {groups[k]!r}" if groups else ""
        row = int(rows[s][i + 1]) + 1
        least = math.ceil(n_steps) if math.isfinite(n_steps) else n_steps
        raise SymfallError(
            f"{where}: a gap of {gap:g} s ({n_steps:.3g} steps of {dt:g} s) in the time column "
            f"{tname!r}{g} before data row {row}{more}, longer than the {max_gap:g} steps the "
            f"resampler fills; pass --max-gap STEPS (at least {least}) to resample "
            "over it with interpolated samples, or split the file into trajectories at the gap "
            "(a group column, --group NAME)"
        )
