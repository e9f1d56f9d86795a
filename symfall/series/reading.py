r"""Reading a velocity series from a file: the first stage of symfall's pipeline.

:func:`read_series` reads a text table (CSV and friends: the delimiter detected, ``#``
comments, an optional header), or a file of another format by its own reader (:data:`FORMATS`:
Parquet, :mod:`~symfall.series.parquet`), with a time column, a velocity (or position) column and
optionally a group column, one trajectory per drop.  The table's layout comes from
:mod:`~symfall.series.tables`, the units from :mod:`~symfall.series.units`, and the values'
checks (finite, time increasing within each trajectory, jitter resampled, gaps refused or
split, the sign rule) from :func:`~symfall.series.arrays.series_from_arrays`, the same for
every door.  The rules, with examples: docs/input-format.md.  Time in seconds (a stated ms, us, ns, min or h,
or frames with ``fps``, is converted); velocities in the data's unit.  Every problem raises
:class:`~symfall.errors.SymfallError` with a one-line message.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from pathlib import Path

from ..errors import SymfallError
from .arrays import Series, series_from_arrays
from .positions import series_from_positions, warn_if_position_like
from .tables import table_columns
from .text import decoded_text, file_bytes
from .trimming import parse_trim, trim_series
from .units import mpp_scale, parse_fps, parse_scale

__all__ = ["read_series", "FORMATS", "read_options_record"]

#: The formats read by a module of their own, by file suffix (lower case): the module's
#: ``read_<name>(spath, path, options, sign, trim)`` returns the Series.  Any other file is a
#: text table (CSV and friends).  Adding a format is a module, a line here, its test and its
#: page in docs/input-format.md.
FORMATS: dict[str, tuple[str, str]] = {
    ".parquet": ("symfall.series.parquet", "read_parquet"),
    ".pq": ("symfall.series.parquet", "read_parquet"),
}


def read_series(path: str | os.PathLike, *, time_col: str | None = None,
                velocity_col: str | None = None, group_col: str | None = None,
                delimiter: str | None = None, drop_nonfinite: bool = False,
                resample: bool = True, sign: str = "auto", max_gap: float | None = None,
                position_col: str | None = None, fps: float | None = None, scale=None,
                trim=None, group: str | None = None, split_gaps: bool = False,
                mpp: float | None = None) -> Series:
    """Read a velocity (or position) series from a text table and validate it.

    The rules (columns, units, groups, frames, positions, metadata lines, gaps, trimming) are in
    docs/input-format.md; every keyword is the command-line option of that name.

    Parameters
    ----------
    path : str or path-like
        The table (comma, semicolon, tab or whitespace, or ``delimiter`` forced to ``","``,
        ``";"``, ``"\\t"`` or ``"whitespace"``; ``#`` comments; optional header).
    time_col, velocity_col, position_col : str, optional
        Column names or 1-based positions.  Time in seconds or the unit its name or a
        ``# units:`` line states.  ``position_col`` reads positions instead of a velocity: the
        velocity is their central difference per trajectory (:mod:`symfall.series.positions`).
    group_col, group : str, optional
        Column labelling each row's trajectory (synonyms); default a ``particle``/``drop``-like
        column with several values (warned).  Derivatives never cross two trajectories.
    drop_nonfinite, resample, max_gap
        Drop NaN/inf rows instead of refusing; resample jitter or missing frames (> 1 %) onto
        the median step (False: refuse); longest gap filled, in median steps (default
        :data:`symfall.vocabulary.MAX_GAP_STEPS`).
    split_gaps : bool
        A gap longer than ``max_gap`` cuts its trajectory (``L#1``, ``L#2``), not refused.
    sign : {"auto", "keep", "flip"}
        ``auto`` fits the speed −v of a mostly negative series (image y pointing up).
    fps : float, optional
        Frames per second [1/s]: the time column counts frames (t = frame / fps).
    scale, mpp : str or (float, str); float, optional
        Length of one position unit (``"0.0125cm"``, ``"1mm"``, ``(2.5e-4, "m")``), the velocity
        then in that unit per second (:mod:`symfall.series.units`); or trackpy's microns per
        pixel ``mpp`` (``scale`` in µm, the positions from ``y`` unless a column is named).
    trim : ``"auto"`` or float, optional
        Drop the start of each trajectory: that many seconds, or the release transient.

    Returns
    -------
    Series
        With :attr:`Series.input` recording the columns, units and trim chosen; any problem
        raises :class:`SymfallError` (one line).
    """
    _check_arguments(path, group, group_col, position_col, velocity_col)
    if mpp is not None:  # (positions from y unless a column is named)
        scale, position_col = mpp_scale(mpp, scale), position_col or (None if velocity_col else "y")
    options = {"delimiter": delimiter, "time_col": time_col, "velocity_col": velocity_col,
               "position_col": position_col, "group_col": group_col or group,
               "fps": parse_fps(fps), "scale": parse_scale(scale),
               "drop_nonfinite": drop_nonfinite, "resample": resample, "max_gap": max_gap,
               "split_gaps": bool(split_gaps)}
    reader = _format_reader(Path(path))
    if reader is not None:
        return reader(str(path), Path(path), options, sign, trim)
    return _read_file(str(path), Path(path), options, sign, trim)


def _format_reader(path: Path):
    """The reader of ``path``'s format (:data:`FORMATS`), or None for a text table."""
    entry = FORMATS.get(path.suffix.lower())
    if entry is None:
        return None
    import importlib

    module, name = entry
    return getattr(importlib.import_module(module), name)


def _check_arguments(path, group, group_col, position_col, velocity_col) -> None:
    """A path (else one line naming the doors that take a table in memory), one group column,
    a velocity or a position column."""
    if not isinstance(path, (str, os.PathLike)):
        raise SymfallError(
            f"read_series reads a file (a path), got a {type(path).__name__}: give a table of "
            "rows (a DataFrame, a dict of columns, arrays) to symfall.series_from_data(data, "
            "'t', v='v'), or to symfall.fit(data, time_col='t', velocity_col='v')")
    if group is not None and group_col is not None and group != group_col:
        raise SymfallError(f"group={group!r} and group_col={group_col!r} disagree; give one")
    if position_col is not None and velocity_col is not None:
        raise SymfallError("give a velocity column (--velocity-col) or a position column "
                           "(--position-col), not both")


def _read_file(spath: str, p: Path, options: dict, sign: str, trim) -> Series:
    """:func:`read_series` once its options are checked."""
    parse_trim(trim)  # (refused before the file is read)
    raw = file_bytes(p, spath)
    t, values, table, record = table_columns(decoded_text(raw, spath), spath, options)
    common = dict(drop_nonfinite=options["drop_nonfinite"], resample=options["resample"],
                  sign=sign, path=spath, max_gap=options["max_gap"],
                  split_gaps=options["split_gaps"])
    table["sha256"] = hashlib.sha256(raw).hexdigest()
    col = record.pop("_readers")["value"]
    if options["position_col"] is not None:
        labels = table.pop("group")
        series = series_from_positions(t, values, group=labels, _table={
            **table, "_factor": col.factor}, **common)
    else:
        series = series_from_arrays(t, values, **common, **table)
        warn_if_position_like(series, record["velocity_column"], options["velocity_col"] is None,
                              stated_unit=col.unit, scaled=options["scale"] is not None)
    record["read_options"] = read_options_record(series, record, options, trim)
    series = dataclasses.replace(series, input={**series.input, **record})
    return trim_series(series, trim)


def read_options_record(series: Series, record: dict, options: dict, trim) -> dict:
    """The keywords of :func:`read_series` that read the file again as it was read (``record``:
    the Series' ``input`` as read; ``options``: :func:`read_series`'s, checked)."""
    scale = options["scale"]
    return {"time_col": record["time_column"], "velocity_col": record["velocity_column"],
            "position_col": record["position_column"], "group_col": record["group_column"],
            "delimiter": options["delimiter"], "fps": options["fps"],
            "scale": None if scale is None else f"{scale[0]!r}{scale[1]}",
            "sign": "flip" if series.sign == "flipped" else "keep", "trim": parse_trim(trim),
            "drop_nonfinite": options["drop_nonfinite"], "resample": options["resample"],
            "max_gap": _json_gap(options["max_gap"]), "split_gaps": options["split_gaps"]}


def _json_gap(max_gap):
    """``max_gap`` as the model file can hold it (``"inf"`` for an infinite one)."""
    return "inf" if max_gap is not None and float(max_gap) == math.inf else max_gap
