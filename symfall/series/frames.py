r"""A series from data in memory: numpy arrays, pandas Series, a DataFrame (or a mapping of
columns), or a file path: the one door of :func:`symfall.fit` and :class:`symfall.SoftLasso`.

:func:`series_from_data` turns what a notebook holds into a validated
:class:`~symfall.series.Series` by the rules of a file (:func:`~symfall.series.read_series`,
docs/input-format.md), with the same one-line :class:`~symfall.errors.SymfallError`\ s:

* a path: :func:`~symfall.series.read_series`; ``t``, ``v`` and ``groups`` name its columns;
* a DataFrame (anything with ``.columns``; pandas is never imported) or a mapping of columns:
  ``t``, ``v`` and ``groups`` are column names, chosen by default as a file's are (``t`` and
  ``v``, else a time-like name such as ``time_ms`` or ``frame``, else the first numeric columns;
  never an unnamed index (a named one, as ``df.set_index("t")`` makes, counts as a column),
  never a group-like column such as ``particle`` or ``drop``, which is taken as the group when
  it holds more than one value); units follow the names (``time_ms``, ``t (s)``,
  ``v_cm_s``, ``y_px``) as in a file (:mod:`symfall.series.units`);
* arrays: ``(v, t=t)`` or ``(v, dt=…)``, time in seconds; ``groups`` one label per sample.
  Loose arrays and pandas Series (not columns of a table) state no unit: a Series' ``name`` is
  only a label (``df.time_ms / 1000`` keeps the name ``time_ms`` but is in seconds), so the time
  is in seconds (frames with ``fps``) and the velocity unit is ``"unknown"`` unless ``unit=``
  states it (``unit="cm/s"``; for positions the length, ``unit="px"``).

``fps``: the time counts frames (t = frame / fps), or without a time dt = 1/fps.  Positions
(``position=True``): the velocity is their central difference per trajectory
(:func:`symfall.series.positions.series_from_positions`), in the unit of ``scale``
(``"0.0125cm"``: one pixel is 0.0125 cm) per second, or of the length the name or ``unit``
states; positions of no stated unit are refused, so pixels per frame are never fitted as cm/s.
``trim``: ``"auto"`` or seconds dropped at the start of each trajectory
(:func:`symfall.series.trimming.trim_series`).
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any, Mapping

import numpy as np

from ..checks import is_finite_number
from ..errors import SymfallError
from .columns import choose_columns, resolve_column
from .layout import default_group, group_like, likely_group
from .positions import series_from_positions, warn_if_position_like
from .arrays import Series, series_from_arrays
from .reading import read_series
from .trimming import trim_series
from .units import (
    TimeColumn,
    frame_like,
    mpp_scale,
    parse_fps,
    parse_scale,
    time_column,
    value_column,
)

__all__ = ["series_from_columns", "series_from_data", "series_for_fit", "describe_data"]


def describe_data(data: Any) -> str:
    """What ``data`` is, in a word or two, for messages."""
    if isinstance(data, (str, os.PathLike)):
        return f"file {os.fspath(data)}"
    return "DataFrame" if hasattr(data, "columns") else type(data).__name__


def _flat(values, what: str) -> np.ndarray:
    """One-dimensional float samples (a pandas Series' values), refused otherwise."""
    if hasattr(values, "to_numpy"):
        values = values.to_numpy()
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SymfallError(f"the {what} must be numbers (an array or a pandas Series), got "
                           f"{type(values).__name__}") from None
    if arr.ndim != 1:
        raise SymfallError(f"the {what} must be one-dimensional, got shape {arr.shape}")
    return arr


def _labels(groups, n: int):
    """Group labels (one per sample) from an array or a pandas Series, or None."""
    if groups is None:
        return None
    if hasattr(groups, "to_numpy"):
        groups = groups.to_numpy()
    labels = np.asarray(groups, dtype=object).ravel()
    if labels.size != n:
        raise SymfallError(f"groups has {labels.size} labels, expected one per sample ({n})")
    return labels


def _is_numeric(column) -> bool:
    kind = getattr(getattr(column, "dtype", None), "kind", None)
    if kind is not None:
        return kind in "biuf"
    try:
        np.asarray(column, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _step_axis(n: int, dt, fps) -> np.ndarray:
    """n · dt [s] (dt = 1/fps without dt)."""
    if dt is not None and fps is not None:
        raise SymfallError("give dt or fps, not both")
    step = 1.0 / fps if dt is None else dt
    if isinstance(step, bool) or not (is_finite_number(step) and step > 0):
        raise SymfallError(f"dt must be a positive number of seconds, got {dt!r}")
    return np.arange(n, dtype=float) * float(step)


def _seconds(times: np.ndarray, name: str | None, fps, where: str) -> tuple[np.ndarray, str]:
    """(time [s], unit as read) of a named (or unnamed) time: frames / fps, or its unit."""
    conv = (time_column(name, {}, fps, where) if name is not None
            else TimeColumn("s" if fps is None else "frames", fps, (1, 1)))
    return conv.seconds(times, name or "t", where), conv.unit


def _velocity_only(names, numeric, v, groups, where) -> tuple[int, int | None]:
    """(velocity, group) column of a table without a time column (the time is n · dt)."""
    g_idx = None if groups is None else resolve_column(groups, names, "group", where)
    if v is not None:
        return resolve_column(v, names, "velocity", where), g_idx
    if "v" in names:
        return names.index("v"), g_idx
    avoid = set(group_like(names)) | {g_idx}
    free = [j for j, ok in enumerate(numeric) if ok and j not in avoid]
    if not free:
        raise SymfallError(f"{where}: no numeric column for the velocity (v=…)")
    return free[0], g_idx


def _choose(names, numeric, t, v, groups, dt, fps, position: bool, where: str,
            groupish) -> tuple[int | None, int, int | None]:
    """(time, value, group) column indices of a table: without a time column when ``dt``, or
    ``fps`` with neither ``t`` nor a frame-like column, is given; else by a file's rules."""
    frames_named = any(frame_like(n) for n in names)  # trackpy's 'frame': the time, in frames
    if t is None and (dt is not None or (fps is not None and "t" not in names
                                         and not frames_named)):
        v_idx, g_idx = _velocity_only(names, numeric, v, groups, where)
        return None, v_idx, g_idx
    try:
        return choose_columns(names, numeric, t, v, groups, where, avoid=set(groupish),
                              what="position" if position else "velocity")
    except SymfallError as exc:  # in the words of fit(): t=, v=, and dt= for no time
        text = str(exc).replace("--time-col", "t=…").replace("--velocity-col", "v=…")
        raise SymfallError(text + ("; without a time column give dt=… (seconds)"
                                   if "time" in text and t is None else "")) from None


def _table(frame, t, v, groups, dt, fps, position: bool, where: str | None = None) -> dict:
    """Time [s], values, labels and names of a DataFrame (duck-typed) or mapping of columns;
    ``where`` (a file's path, read by its format's reader) names it in messages, which then
    name the command line's options as a text file's do."""
    keys = list(frame.columns) if hasattr(frame, "columns") else list(frame)
    names = [str(k) for k in keys]
    given = None
    if groups is not None and not isinstance(groups, str):  # labels, not a column's name
        given, groups = groups, None
    for what, name in (("t", t), ("v", v), ("groups", groups)):
        if name is not None and not isinstance(name, str):
            raise SymfallError(f"with a DataFrame, {what} names a column (a string), got "
                               f"{type(name).__name__}")
    cols = [frame[k] for k in keys]
    index = getattr(frame, "index", None)
    if getattr(index, "name", None) is not None and str(index.name) not in names:
        names.insert(0, str(index.name))  # a named index (df.set_index("t")) is a column too
        cols.insert(0, index)
    numeric = [_is_numeric(c) for c in cols]
    option = "group_col=" if where is None else None
    where, groupish = where or describe_data(frame), group_like(names)
    t_idx, v_idx, g_idx = _choose(names, numeric, t, v, groups, dt, fps, position, where,
                                  groupish)
    for idx, what in ((t_idx, "time"), (v_idx, "position" if position else "velocity")):
        if idx is not None and not numeric[idx]:
            raise SymfallError(f"{where}: {what} column {names[idx]!r} is not numeric")
    values = _flat(cols[v_idx], "positions" if position else "velocity")
    if t_idx is None:
        times, tunit = _step_axis(values.size, dt, fps), "s"
    else:
        times, tunit = _seconds(_flat(cols[t_idx], "time"), names[t_idx], fps, where)
    by_default = False
    if given is not None:
        labels = _labels(given, values.size)
        return {"t": times, "values": values, "time_unit": tunit, "where": where,
                "labels": labels, "group_default": False, "named": True, "v_default": v is None,
                "names": {"time": None if t_idx is None else names[t_idx],
                          "value": names[v_idx], "group": getattr(given, "name", None)}}
    if g_idx is None and t_idx is not None:
        g_idx = default_group(names, cols, [j for j in groupish if j not in (t_idx, v_idx)],
                              where, option=option)
        by_default = g_idx is not None
    likely = None if g_idx is not None or t_idx is None else likely_group(
        names, cols, times, [j for j in range(len(names)) if j not in (t_idx, v_idx)])
    return {"t": times, "values": values, "time_unit": tunit, "where": where,
            "named": True, "v_default": v is None, "likely_group": likely,
            "labels": None if g_idx is None else _labels(cols[g_idx], values.size),
            "names": {"time": None if t_idx is None else names[t_idx], "value": names[v_idx],
                      "group": None if g_idx is None else names[g_idx]},
            "group_default": by_default}


def _arrays(data, t, v, dt, groups, fps, position: bool) -> dict:
    """Time [s], values, labels and names of arrays (a pandas Series' name is a label only,
    never a unit: module docstring)."""
    if isinstance(t, str) or v is not None:
        raise SymfallError("with arrays pass the values first and the time as t=… (the column "
                           "names t=, v= apply to a DataFrame or a file)")
    values = _flat(data, "positions" if position else "velocity")
    tname, vname = getattr(t, "name", None), getattr(data, "name", None)
    if t is None:
        if dt is None and fps is None:
            raise SymfallError("give the time (t=…) or the time step (dt=… seconds, or fps=…)")
        times, tunit = _step_axis(values.size, dt, fps), "s"
    else:
        if dt is not None:
            raise SymfallError("give the time t or the time step dt, not both")
        times, tunit = _seconds(_flat(t, "time"), None, fps, "arrays")
    if times.size != values.size:
        raise SymfallError(f"time and values have different lengths ({times.size}, "
                           f"{values.size})")
    return {"t": times, "values": values, "time_unit": tunit, "where": "arrays",
            "named": False, "v_default": False, "labels": _labels(groups, values.size),
            "names": {"time": None if tname is None else str(tname),
                      "value": None if vname is None else str(vname),
                      "group": getattr(groups, "name", None)},
            "group_default": False}


#: How the messages of :func:`~symfall.series.positions.warn_if_position_like` name the options.
_PYTHON_OPTIONS = {"position": "position_col=... with scale=... (position=True for arrays; "
                               "--position-col on the command line)",
                   "velocity": "velocity_col=...", "scale": "scale=", "state": "unit='px/s'"}


def _to_series(tab: dict, position: bool, scale, fps, unit, reading: dict) -> Series:
    """The validated Series of a table's or arrays' columns (positions differentiated)."""
    where, names = tab["where"], tab["names"]
    vname = names["value"] or ("y" if position else "v")
    columns = {"time": names["time"] or "t", "group": names["group"],
               "velocity": f"d({vname})/dt" if position else vname}
    advice = {"likely_group": tab.get("likely_group"), "group_option": "group_col="}
    col = value_column(vname, {}, position=position, scale=scale, fps=fps, path=where,
                       unit=unit, named=tab["named"])
    if position:
        series = series_from_positions(tab["t"], tab["values"], group=tab["labels"], _table={
            "_advice": advice, "_factor": col.factor, "velocity_unit": col.velocity_unit},
            **reading)
        series = dataclasses.replace(series, columns=columns)
        record = {"velocity_column": None, "position_column": vname, "position_unit": col.unit}
    else:
        series = series_from_arrays(tab["t"], tab["values"] * col.factor, group=tab["labels"],
                                    columns=columns, velocity_unit=col.velocity_unit,
                                    delimiter="arrays", _advice=advice, **reading)
        if tab["named"] or scale is not None:
            warn_if_position_like(series, vname if tab["named"] else "values", tab["v_default"],
                                  stated_unit=col.unit, scaled=scale is not None,
                                  options=_PYTHON_OPTIONS)
        record = {"velocity_column": vname, "position_column": None, "position_unit": None}
    record.update(time_column=columns["time"], time_unit=tab["time_unit"], fps=fps,
                  scale=None if scale is None else {"value": scale[0], "unit": scale[1]},
                  velocity_unit=col.velocity_unit, group_column=names["group"],
                  group_default=tab["group_default"], metadata_lines=0, index_columns=[],
                  source=where)
    return dataclasses.replace(series, input={**series.input, **record})


#: The reading options :func:`series_from_data` passes on (beside its own keywords).
_READING = ("drop_nonfinite", "resample", "sign", "max_gap", "split_gaps", "delimiter")
#: The fit's names of :func:`series_from_data`'s column options (name → its own keyword).
_FIT_NAMES = {"time_col": "t", "velocity_col": "v", "position_col": "v", "group_col": "groups"}


def _fit_names(reading: dict, given: dict) -> dict:
    """``given`` (t, v, groups, position) with the fit's names for the columns taken from
    ``reading`` (``time_col`` is ``t``, ``velocity_col`` ``v``, ``position_col`` ``v`` with
    ``position=True``, ``group_col`` ``groups``; each with its twin only when they name the
    same column); any other keyword that is not a reading option is refused, with the nearest
    name."""
    import difflib
    import inspect

    out = dict(given)
    for name, own in _FIT_NAMES.items():
        if name not in reading:
            continue
        value = reading.pop(name)
        if out[own] is not None and not (isinstance(out[own], str) and out[own] == value):
            raise SymfallError(f"give {own}= or {name}= (the same column), not both")
        out[own] = value
        out["position"] = out["position"] or name == "position_col"
    unknown = sorted(set(reading) - set(_READING))
    if unknown:
        own = inspect.signature(series_from_data).parameters.values()
        names = [q.name for q in own if q.kind is not q.VAR_KEYWORD] + [*_FIT_NAMES, *_READING]
        near = difflib.get_close_matches(unknown[0], names, n=1)
        raise SymfallError(f"series_from_data has no option {unknown[0]!r}"
                           + (f"; did you mean {near[0]!r}?" if near else ""))
    return out


def series_from_data(data, t=None, *, v=None, dt=None, groups=None, position: bool = False,
                     scale=None, fps=None, unit: str | None = None, trim=None,
                     **reading) -> Series:
    """A validated :class:`~symfall.series.Series` from arrays, a DataFrame or a path.

    Parameters
    ----------
    data : array-like, pandas Series, DataFrame, mapping of columns, str or path-like
        The velocities [velocity unit] (positions with ``position=True``); a table; a file.
    t : array-like or str, optional
        Sample times [s] (arrays), or the time column's name (a table, a file).
    v : str, optional
        The velocity (or position) column's name (a table, a file).
    dt : float, optional
        Time step [s per sample] when there is no time (arrays, or a table without ``t``).
    groups : array-like or str, optional
        A trajectory label per sample (arrays), or the group column's name (``group_col=``,
        the fit's name for it, is the same).
    position : bool
        The values are positions; the velocity is their central difference (module docstring).
    scale : str or (float, str), optional
        Length of one position unit with its unit (``"0.0125cm"``, ``"1mm"``).
    fps : float, optional
        Frames per second: the time counts frames (without a time, dt = 1/fps).
    unit : str, optional
        The velocity unit (``"cm/s"``), or for positions the length unit (``"px"``, ``"mm"``):
        where a table's names do not state it, and always for arrays and pandas Series, whose
        names never state a unit (the time of arrays is in seconds, or frames with ``fps``).
    trim : "auto" or float, optional
        The start of every trajectory dropped: the release transient, or that many seconds.
    **reading
        ``drop_nonfinite``, ``resample``, ``sign``, ``max_gap``, ``split_gaps`` (and for a file
        ``delimiter``) as for :func:`~symfall.series.read_series`; the fit's names for the
        columns, ``time_col`` (``t``), ``velocity_col`` (``v``), ``position_col`` (``v`` with
        ``position=True``) and ``group_col`` (``groups``), are the same options.  Another
        keyword is refused (SymfallError, with the nearest name).
    """
    named = _fit_names(reading, {"t": t, "v": v, "groups": groups, "position": position})
    t, v, groups, position = named["t"], named["v"], named["groups"], named["position"]
    if data is None or isinstance(data, (bool, int, float, complex, bytes)):
        raise SymfallError(f"fit takes a file path, arrays ((t, v) or v with dt=…) or a "
                           f"DataFrame, got {type(data).__name__}")
    if isinstance(data, (str, os.PathLike)):
        return _read_path(data, t, v, dt, groups, position, scale, fps, unit, trim, reading)
    scale, fps = parse_scale(scale), parse_fps(fps)
    if hasattr(data, "columns") or isinstance(data, Mapping):
        tab = _table(data, t, v, groups, dt, fps, position)
    else:
        tab = _arrays(data, t, v, dt, groups, fps, position)
    return trim_series(_to_series(tab, position, scale, fps, unit, reading), trim)


def series_from_columns(columns: Mapping, source: str, t=None, *, v=None, groups=None,
                        position: bool = False, scale=None, fps=None, **reading) -> Series:
    """The Series of a file's columns (``columns``: name → array) read by its format's reader
    (:data:`symfall.series.reading.FORMATS`), by the rules of a table (:func:`series_from_data`);
    ``source``, the file's path, names it in messages.  ``t``, ``v``, ``groups`` name columns;
    ``reading``: ``drop_nonfinite``, ``resample``, ``sign``, ``max_gap``, ``split_gaps``."""
    scale, fps = parse_scale(scale), parse_fps(fps)
    tab = _table(columns, t, v, groups, None, fps, position, where=source)
    return _to_series(tab, position, scale, fps, None, reading)


def series_for_fit(data, v=None, *, dt=None, groups=None, position: bool = False, time_col=None,
                   velocity_col=None, group_col=None, position_col=None, delimiter=None,
                   **options) -> Series:
    """The one reading door of :func:`symfall.fit` and :meth:`symfall.SoftLasso.fit`: ``(path)``
    or ``(df)`` with the command line's column options (``time_col``, ``velocity_col`` or
    ``position_col``, ``group_col``; ``delimiter`` for a file), ``(t, v)`` or ``(v, dt=…)``
    arrays (``groups`` a label per sample, ``position=True`` for arrays of positions);
    ``options`` (``fps``, ``scale``, ``unit``, ``trim``, ``drop_nonfinite``, ``resample``,
    ``sign``, ``max_gap``, ``split_gaps``) as for :func:`series_from_data`.  A
    :class:`~symfall.series.Series` (:func:`~symfall.series.read_series`'s) is fitted as it
    was read, ``trim`` the one option that still applies.  ``mpp`` (trackpy's microns per
    pixel) is ``scale`` in µm, the positions read from column ``y`` unless a column is named."""
    mpp = options.pop("mpp", None)
    if mpp is not None and isinstance(data, Series):
        options["mpp"] = mpp  # refused as every reading option of a series read already
    elif mpp is not None:
        options["scale"] = mpp_scale(mpp, options.get("scale"))
        table = isinstance(data, (str, os.PathLike, Mapping)) or hasattr(data, "columns")
        if table and position_col is None and velocity_col is None:
            position_col = "y"
    if isinstance(data, Series):
        return _read_already(data, v=v, dt=dt, groups=groups, position=position,
                             time_col=time_col, velocity_col=velocity_col, group_col=group_col,
                             position_col=position_col, delimiter=delimiter, **options)
    if isinstance(data, (str, os.PathLike, Mapping)) or hasattr(data, "columns"):
        if v is not None or dt is not None or groups is not None or position:
            raise SymfallError("with a file or a DataFrame, name the columns (time_col=, "
                               "velocity_col= or position_col=, group_col=); v, dt, groups and "
                               "position are for arrays")
        if position_col is not None and velocity_col is not None:
            raise SymfallError("give velocity_col or position_col, not both")
        if isinstance(data, (str, os.PathLike)):
            options["delimiter"] = delimiter
        elif delimiter is not None:
            raise SymfallError("delimiter applies to a file")
        return series_from_data(data, time_col, v=position_col or velocity_col,
                                groups=group_col, position=position_col is not None, **options)
    if time_col or velocity_col or group_col or position_col or delimiter:
        raise SymfallError("time_col, velocity_col, position_col, group_col and delimiter name "
                           "a file's or a DataFrame's columns; with arrays call fit(t, v) or "
                           "fit(v, dt=…)")
    t, values = (None, data) if v is None else (data, v)
    return series_from_data(values, t, dt=dt, groups=groups, position=position, **options)


def _read_already(series: Series, trim=None, **options) -> Series:
    """A Series as it was read (``trim`` applied); the reading options are refused with it."""
    given = sorted(k for k, x in options.items() if x is not None and x is not False)
    if given:
        raise SymfallError(f"the series is read already (a symfall Series): {', '.join(given)} "
                           "apply when reading a file, a DataFrame or arrays; pass those instead, "
                           "or read the series with these options")
    return trim_series(series, trim)


def _read_path(path, t, v, dt, groups, position, scale, fps, unit, trim, reading) -> Series:
    """:func:`read_series` of a file; ``t``, ``v`` and ``groups`` name its columns."""
    for what, name in (("t", t), ("v", v), ("groups", groups)):
        if name is not None and not isinstance(name, str):
            raise SymfallError(f"with a file, {what} names a column (a string), got "
                               f"{type(name).__name__}")
    if position and v is None:
        raise SymfallError("with position=True name the position column (v=…)")
    if dt is not None or unit is not None:
        raise SymfallError("dt and unit apply to arrays and DataFrames; a file's time column "
                           "gives the step, its names or a '# units:' line the units")
    return read_series(path, time_col=t, velocity_col=None if position else v,
                       position_col=v if position else None, group_col=groups, fps=fps,
                       scale=scale, trim=trim, **reading)
