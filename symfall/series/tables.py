r"""From a table's text to the arrays of :func:`symfall.series.series_from_arrays`.

The steps (each in its module): metadata lines skipped (:mod:`~symfall.series.layout`), the
delimiter, header and columns read (:mod:`~symfall.series.columns`), the time, velocity or
position and group columns chosen (an unnamed index column or a group-like column is never a
default), the time converted to seconds (frames with ``fps``, :mod:`~symfall.series.units`), the
velocity converted by ``scale`` / ``fps``, and the group taken from a group-like column with more
than one value.  :func:`table_columns` also returns the record of what it chose (the ``input``
object of :class:`~symfall.series.Series`).
"""

from __future__ import annotations

from ..errors import SymfallError
from .columns import (
    DELIMITER_NAMES,
    check_numeric,
    choose_columns,
    declared_units,
    parse_table,
    table_delimiter,
    table_header,
    table_lines,
)
from .layout import (
    content_after,
    default_group,
    group_like,
    index_columns,
    leading_metadata,
    likely_group,
)
from .units import time_column, value_column

__all__ = ["table_columns", "describe_input", "read_options_of"]


def _layout(text: str, spath: str, delimiter: str | None):
    """(lines, names, first data line, delimiter, skipped metadata lines, index columns)."""
    lines, content = table_lines(text, spath)
    forced = table_delimiter(lines, content, delimiter) if delimiter is not None else None
    skip = leading_metadata(lines, forced, delimiter is not None)
    if skip:
        content = content_after(lines, skip, spath)
    delim = table_delimiter(lines, content, delimiter)
    names, first_data = table_header(lines, content, delim, spath)
    has_header = first_data == content[0] + 1
    index = index_columns(lines[content[0]] if has_header else None, delim)
    return lines, names, first_data, delim, skip, index




def table_columns(text: str, spath: str, options: dict):
    """(time [s], velocity or positions, keyword arguments of ``series_from_arrays``, record).

    The record's ``_readers`` entry is for the readers, not the Series' ``input`` (pop it):
    ``{"time": TimeColumn, "value": ValueColumn}`` (:mod:`symfall.series.units`), the two
    columns' units and conversions.

    ``options``: ``delimiter``, ``time_col``, ``velocity_col``, ``position_col``, ``group_col``,
    ``fps`` (float or None), ``scale`` ((value, unit) or None).  The velocity is returned
    converted (``scale``, ``fps``); positions are returned as read, with their unit in the record.
    """
    lines, names, first_data, delim, skip, index = _layout(text, spath, options.get("delimiter"))
    columns, numeric = parse_table(text, delim, first_data, len(names), spath)
    groupish = group_like(names)
    position = options.get("position_col")
    second = position if position is not None else options.get("velocity_col")
    t_idx, v_idx, g_idx = choose_columns(
        names, numeric, options.get("time_col"), second, options.get("group_col"), spath,
        avoid=index | set(groupish), what="position" if position is not None else "velocity")
    check_numeric(columns, numeric, names, t_idx, v_idx, spath)
    declared = declared_units([line for line in lines if line.lstrip().startswith("#")])
    conv = time_column(names[t_idx], declared, options.get("fps"), spath)
    t_col = conv.seconds(columns[t_idx], names[t_idx], spath)
    by_default = False
    if g_idx is None:
        g_idx = default_group(names, columns, [j for j in groupish if j not in (t_idx, v_idx)],
                              spath)
        by_default = g_idx is not None
    likely = None if g_idx is not None else likely_group(
        names, columns, t_col, [j for j in range(len(names)) if j not in (t_idx, v_idx)
                                and j not in index])
    if g_idx is not None and g_idx in (t_idx, v_idx):
        raise SymfallError(f"{spath}: the group column {names[g_idx]!r} is also the time or "
                           f"{'position' if position is not None else 'velocity'} column")
    values, record, col = _second_column(columns[v_idx], names[v_idx], position is not None,
                                         declared, options, spath)
    record.update(time_column=names[t_idx], time_unit=conv.unit, fps=options.get("fps"),
                  _readers={"time": conv, "value": col},
                  group_column=names[g_idx] if g_idx is not None else None,
                  group_default=by_default, metadata_lines=skip,
                  index_columns=[j + 1 for j in sorted(index)], file_columns=list(names))
    time_default = options.get("time_col") is None and "t" not in names
    vname = names[v_idx] if position is None else f"d({names[v_idx]})/dt"
    return t_col, values, {
        "group": columns[g_idx] if g_idx is not None else None,
        "columns": {"time": names[t_idx], "velocity": vname,
                    "group": names[g_idx] if g_idx is not None else None},
        "velocity_unit": record["velocity_unit"],
        "delimiter": DELIMITER_NAMES[delim], "n_raw": int(columns[0].size),
        "_advice": {"time_default": time_default, "likely_group": likely,
                    "other_columns": [n for j, n in enumerate(names)
                                      if j != v_idx and (j != t_idx or time_default)]},
    }, record


def _second_column(column, name: str, is_position: bool, declared: dict, options: dict,
                   spath: str):
    """(values, record, its ValueColumn) of the velocity column (converted) or the position
    column (as read)."""
    col = value_column(name, declared, position=is_position, scale=options.get("scale"),
                       fps=options.get("fps"), path=spath)
    record = {"velocity_column": None if is_position else name,
              "position_column": name if is_position else None,
              "position_unit": col.unit if is_position else None,
              "scale": _scale_record(options), "velocity_unit": col.velocity_unit}
    if is_position or col.factor == 1:
        return column, record, col
    return column * col.factor, record, col


def _scale_record(options: dict):
    scale = options.get("scale")
    return None if scale is None else {"value": scale[0], "unit": scale[1]}


def describe_input(series) -> str:
    """One line saying what was read: columns, units, groups, skipped lines, trim."""
    rec = series.input or {}
    if not rec:
        return f"{series.path or 'series'}: {series.n} samples in {series.velocity_unit}"
    tu = rec["time_unit"]
    time = (f"time {rec['time_column']!r} (frames at {rec['fps']:g} fps)" if tu == "frames"
            else f"time {rec['time_column']!r} ({tu})")
    if rec["position_column"] is not None:
        sc = rec["scale"]
        pu = rec["position_unit"] or "no unit"
        scale = f", scale {sc['value']:g} {sc['unit']} per unit" if sc else ""
        second = (f"position {rec['position_column']!r} ({pu}{scale}), velocity its central "
                  f"difference in {rec['velocity_unit']}")
    else:
        second = f"velocity {rec['velocity_column']!r} ({rec['velocity_unit']})"
    parts = [time, second]
    if rec["group_column"] is not None or rec.get("gap_splits"):
        parts.append(_groups_text(series, rec))
    if rec["metadata_lines"]:
        parts.append(f"{rec['metadata_lines']} metadata line(s) skipped")
    if rec["index_columns"]:
        cols = ", ".join(str(j) for j in rec["index_columns"])
        parts.append(f"unnamed index column {cols} ignored")
    if series.sign == "flipped":
        parts.append("sign flipped")
    line = f"{series.path}: " + "; ".join(parts) + f"; {series.n} samples, dt {series.dt:g} s"
    if rec.get("trim"):
        from .trimming import trim_line

        line += "; " + trim_line(rec["trim"])
    return line


def _groups_text(series, rec: dict, shown: int = 8) -> str:
    """``group 'particle' (3 trajectories: 0, 1, 2, taken by default)`` and the gaps split."""
    labels = list(series.groups)
    names = ", ".join(labels[:shown]) + (f", … ({len(labels)} in all)" if len(labels) > shown
                                        else "")
    how = "; chosen by default" if rec.get("group_default") else ""
    column = rec.get("group_column")
    text = (f"group {column!r} ({series.n_groups} trajectories: {names}{how})" if column
            else f"{series.n_groups} trajectories ({names})")
    for cut in rec.get("gap_splits") or []:
        steps = ", ".join(f"{g:.3g}" for g in cut["gaps_steps"])
        whose = f"{cut['group']!r}" if cut["group"] is not None else "the series"
        text += (f"; {whose} split at {len(cut['gaps_steps'])} gap(s) of {steps} steps into "
                 f"{', '.join(cut['into'])} (--split-gaps)")
    return text


def read_options_of(data: dict) -> dict:
    """The keywords of :func:`symfall.series.read_series` that read a model's data again as the
    fit read it: its ``data.input.read_options`` (positions, frames, scale, trim), else (a model
    file written before them) its columns and sign."""
    options = (data.get("input") or {}).get("read_options")
    if options:
        return dict(options)
    cols = data.get("columns") or {}
    return {"time_col": cols.get("time"), "velocity_col": cols.get("velocity"),
            "group_col": cols.get("group"),
            "sign": "flip" if data.get("sign") == "flipped" else "keep"}
