r"""What tracking software puts around the table: metadata lines, index columns, group columns.

* Leading metadata.  Tracker (Open Source Physics) writes a line such as ``mass A`` before the
  header; other tools write a title or a date.  Content lines (not blank, not ``#``) before the
  first data line that are not the header are skipped, with one warning saying how many.  A data
  line is one whose fields, split at a comma, semicolon, tab or whitespace, are at least two and
  all numbers (or empty); the header is the line just before it when it has as many fields.
* Index columns.  ``DataFrame.to_csv`` writes the row index as a first column with an empty name
  (``Unnamed: 0`` once read back by pandas and written again); such a column is never taken as a
  default column (time, velocity).
* Groups.  Columns named like trajectory labels (:data:`GROUP_NAMES`: ``particle``, ``drop``,
  ``track``, …) are never default time or velocity columns; when no group is given, the first
  such column with more than one value is taken as the group, with a warning naming it, whether
  or not the time goes back (one drop after another restarting the time, trackpy's interleaved
  particles, or trackpy's drops one after another in one video, the frames counting on).
"""

from __future__ import annotations

import math
import re
import warnings
from typing import Sequence

import numpy as np

from .columns import content_lines, detect_delimiter, parses_as_number, split_fields

__all__ = ["GROUP_NAMES", "leading_metadata", "content_after", "index_columns", "group_like",
           "default_group", "label_text", "likely_group", "group_hint"]

#: Column names that label trajectories (suggested, and used as the group when they hold more
#: than one value).
GROUP_NAMES: tuple[str, ...] = ("drop", "drops", "particle", "particles", "group", "trajectory",
                                "traj", "track", "track_id", "run", "trial", "id")
_INDEX_NAME = re.compile(r"^(unnamed: ?\d+|index)?$", re.IGNORECASE)
_PROBE_LINES = 50


def _numeric_row(line: str) -> bool:
    for d in (",", ";", "\t", None):
        fields = split_fields(line, d)
        if (len(fields) >= 2 and any(f != "" for f in fields)
                and all(f == "" or parses_as_number(f) for f in fields)):
            return True
    return False


def leading_metadata(lines: Sequence[str], delimiter: str | None = None,
                     forced: bool = False) -> int:
    """How many content lines before the header (or the first data line) are metadata.

    ``delimiter`` with ``forced`` is the ``--delimiter`` given; else it is detected on the
    data lines.  0 when no data line is found among the first lines (the caller's messages).
    """
    content = content_lines(lines)[:_PROBE_LINES]
    first = next((k for k, i in enumerate(content) if _numeric_row(lines[i])), None)
    if not first:
        return 0
    d = delimiter if forced else detect_delimiter([lines[i] for i in content[first:first + 6]])
    ncols = len(split_fields(lines[content[first]], d))
    header = len(split_fields(lines[content[first - 1]], d)) == ncols
    return first - 1 if header else first


def content_after(lines: Sequence[str], skip: int, path: str) -> list[int]:
    """The first six content lines after ``skip`` metadata lines (warned once when > 0)."""
    content = content_lines(lines)
    if skip:
        shown = lines[content[0]].strip()
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        warnings.warn(f"{path}: skipped {skip} leading line(s) that are neither a header nor data "
                      f"(metadata such as {shown!r})", stacklevel=4)
    return content[skip:skip + 6]


def index_columns(header_line: str | None, delim: str | None) -> set[int]:
    """Indices of the header's unnamed (or ``Unnamed: 0``/``index``) columns: a saved row index."""
    if header_line is None:
        return set()
    fields = [f.strip().strip('"').strip("'") for f in split_fields(header_line, delim)]
    return {j for j, f in enumerate(fields) if _INDEX_NAME.match(f)}


def group_like(names: Sequence[str]) -> list[int]:
    """Indices of the columns whose name labels trajectories (:data:`GROUP_NAMES`)."""
    return [j for j, n in enumerate(names) if n.strip().lower() in GROUP_NAMES]


def label_text(x) -> str:
    """A group label as text (a float that is an integer without its ``.0``)."""
    if isinstance(x, (float, np.floating)) and math.isfinite(x) and float(x).is_integer():
        return str(int(x))
    return str(x)


def _labels_in_order(col: np.ndarray) -> list[str]:
    """The distinct labels of a column, as text, in order of first appearance."""
    try:
        values, first = np.unique(col, return_index=True)
    except TypeError:  # mixed objects that do not sort
        return list(dict.fromkeys(label_text(x) for x in col))
    return list(dict.fromkeys(label_text(values[k]) for k in np.argsort(first, kind="stable")))


def default_group(names: Sequence[str], columns: Sequence, candidates: Sequence[int], path: str,
                  values: int = 6, option: str | None = None) -> int | None:
    """The group column to use when none was given (warned), or None: the first group-like
    column of ``candidates`` (:func:`group_like`) with more than one value, whether or not the
    time goes back (trackpy counts frames on across a video: drops one after another never
    restart the time).  A column with a distinct value on every row numbers the rows, it does
    not label trajectories, and is passed over.  The warning names up to ``values`` labels, and
    the option as ``option`` spells it (``"group_col="``; default ``--group`` with its
    Python name, a file being read by both doors)."""
    for j in candidates:
        col = np.asarray(columns[j]).ravel()
        seen = _labels_in_order(col)
        count = len(seen)
        if count < 2 or count == col.size:
            continue
        name = names[j]
        shown = ", ".join(seen[:values]) + (f", … ({count} in all)" if count > values else "")
        how = (f"--group {name} (group_col={name!r} in Python)" if option is None else
               f"{option}{name!r}")
        warnings.warn(f"{path}: taking column {name!r} as the group, one trajectory per value "
                      f"({shown}; pass {how} to say so)", stacklevel=4)
        return j
    return None


def likely_group(names: Sequence[str], columns: Sequence, t: np.ndarray,
                 candidates: Sequence[int]) -> str | None:
    """The name of the first column of ``candidates`` that looks like a group although its name
    is not group-like: when the time goes back, one that is constant on each run of increasing
    time and changes exactly where the time restarts; else None.  Never used silently: only
    named in the error (:func:`group_hint`)."""
    t = np.asarray(t, dtype=float)
    if t.size < 3:
        return None
    back = np.diff(t) <= 0
    if not back.any():
        return None
    for j in candidates:
        col = np.asarray(columns[j], dtype=object)
        if col.size != t.size:
            continue
        labels = np.array([str(x) for x in col], dtype=object)
        changes = labels[1:] != labels[:-1]
        if np.array_equal(changes, back):
            return str(names[j])
    return None


def group_hint(name: str | None, option: str | None = None) -> str:
    """``; column NAME … pass --group NAME`` for :func:`likely_group`'s column ('' for None);
    ``option`` (``"group_col="``) names the option as Python does (default: both names, a
    file being read by both doors)."""
    if name is None:
        return ""
    how = (f"--group {name} (group_col={name!r} in Python)" if option is None else
           f"{option}{name!r}")
    return (f"; column {name!r} is constant on each run of increasing time and changes where "
            f"the time restarts: if it labels the trajectories (drops, runs), pass {how}")
