r"""What a file would be read as, without a fit: ``symfall inspect`` and :func:`inspect_series`.

:func:`inspect` reads the data exactly as the fit would (the same options, the same refusals,
:func:`~symfall.series.read_series` for a file) and returns an :class:`Inspection`: the columns
used and their units, the file's other columns, each trajectory (group) with its rows as read,
its samples once resampled (and differentiated, for positions, and trimmed), its time span, its
gaps (time steps more than 1 % longer than the median step dt, the samples missing there and
the longest gap in steps), the velocity's range per trajectory and in all, and the read line
(:meth:`~symfall.series.Series.describe`).  :meth:`Inspection.figure` draws the velocity
against the time as read, one colour and one legend entry per trajectory (the gaps between two
drops left empty), and its histogram; :meth:`Inspection.save_plot` writes it by the output rule
of :mod:`symfall.io` (a new or regular file, atomically).  Time in seconds, velocity in the
data's unit.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import SymfallError
from ..io import atomic_write
from .text import literal_label
from .trajectory_style import trajectory_colours, trajectory_label, trajectory_word

__all__ = ["Inspection", "inspect_series", "plot_format", "PLOT_FORMATS"]

#: The file types :meth:`Inspection.save_plot` writes, by the output's suffix.
PLOT_FORMATS = ("png", "svg", "pdf")
#: Trajectories drawn each with its own colour and legend entry (the rest in grey, unnamed).
_LEGEND_MAX = 12


def _range(v: np.ndarray) -> dict:
    v = np.asarray(v, dtype=float)
    return {"min": float(v.min()), "max": float(v.max()), "mean": float(v.mean()),
            "sd": float(v.std())}


def _trajectory_rows(series) -> list[dict]:
    """Each trajectory: as read (``series.input["trajectories"]``) and as it will be fitted."""
    read = {r["group"]: r for r in (series.input or {}).get("trajectories") or []}
    trims = {g["group"]: g for g in ((series.input or {}).get("trim") or {}).get("groups", [])}
    labels = series.groups or (None,)
    rows = []
    for label, seg in zip(labels, series.segments()):
        raw = read.get(label, {})
        t = np.asarray(series.t[seg], dtype=float)
        row = {"group": label, "rows": raw.get("rows"), "samples": int(t.size),
               "start_s": float(t[0]), "end_s": float(t[-1]),
               "duration_s": float(t[-1] - t[0] + series.dt),
               "gaps": raw.get("gaps"), "missing": raw.get("missing"),
               "longest_gap_steps": raw.get("longest_gap_steps"),
               "trimmed_s": (trims.get(label) or {}).get("dropped_s"),
               "velocity": _range(series.v[seg])}
        rows.append(row)
    return rows


@dataclass(frozen=True, eq=False)
class Inspection:
    """What :func:`inspect` found: the :class:`~symfall.series.Series` the fit would get and
    what it was read from (module docstring).  :meth:`to_dict` is ``symfall inspect --json``."""

    series: Any
    columns: dict
    trajectories: list
    velocity: dict
    read: str
    notes: list = field(default_factory=list)

    @property
    def n_groups(self) -> int:
        """Number of trajectories the fit would see."""
        return len(self.trajectories)

    def to_dict(self) -> dict:
        """Everything but the series' arrays, as JSON-ready numbers and strings."""
        return {"path": self.series.path, "columns": dict(self.columns),
                "trajectories": [dict(r) for r in self.trajectories],
                "velocity": dict(self.velocity), "dt": self.series.dt, "n": self.series.n,
                "read": self.read, "notes": list(self.notes)}

    def as_text(self) -> str:
        """The inspection as a terminal shows it (``symfall inspect``)."""
        return _text(self)

    __str__ = as_text

    def figure(self):
        """A small :class:`matplotlib.figure.Figure`: the velocity against the time as read
        [s], one colour and legend entry per trajectory, and its histogram."""
        return _figure(self, _LEGEND_MAX)

    def save_plot(self, path: str | os.PathLike) -> str:
        """Write :meth:`figure` to ``path`` (``.png``, ``.svg`` or ``.pdf``) atomically, by the
        output rule of :mod:`symfall.io`; returns the path written."""
        fmt = plot_format(path)
        fig = self.figure()
        return str(atomic_write(path, lambda fh: fig.savefig(fh, format=fmt)))


def plot_format(path: str | os.PathLike) -> str:
    """The file type of a plot output from its suffix (:data:`PLOT_FORMATS`); refused (one
    line) otherwise, before anything is read or drawn."""
    name = os.path.basename(os.fspath(path))
    fmt = name.rsplit(".", 1)[-1].lower() if "." in name else ""
    if fmt not in PLOT_FORMATS:
        raise SymfallError(f"cannot write {os.fspath(path)}: the plot is written as "
                           f"{', '.join('.' + f for f in PLOT_FORMATS)}; name such a file")
    return fmt


def _columns(series) -> dict:
    """The columns used and their units, and the file's others."""
    rec = series.input or {}
    used = {rec.get("time_column"), rec.get("velocity_column"), rec.get("position_column"),
            rec.get("group_column")}
    index = set(rec.get("index_columns") or [])
    names = rec.get("file_columns") or []
    return {"time": rec.get("time_column"), "time_unit": rec.get("time_unit"),
            "fps": rec.get("fps"), "velocity": rec.get("velocity_column"),
            "position": rec.get("position_column"), "position_unit": rec.get("position_unit"),
            "scale": rec.get("scale"), "velocity_unit": series.velocity_unit,
            "group": rec.get("group_column"), "group_default": bool(rec.get("group_default")),
            "others": [n for j, n in enumerate(names) if n not in used and j + 1 not in index],
            "index_columns": sorted(index), "metadata_lines": rec.get("metadata_lines") or 0}


def _notes(series, trajectories: list) -> list[str]:
    """Remarks on what was read (resampling, gaps split, a sign flipped, short trajectories)."""
    rec = series.input or {}
    notes = []
    if series.resampled:
        filled = sum(r["missing"] or 0 for r in trajectories)
        whole = filled > 0 and abs(series.jitter - round(series.jitter)) <= 0.01
        why = (f"{filled} missing frame(s) filled" if whole else
               f"jitter {100 * series.jitter:.3g} %, {filled} missing sample(s) filled")
        notes.append(f"resampled linearly onto the median step {series.dt:g} s ({why})")
    for cut in rec.get("gap_splits") or []:
        who = f"trajectory {cut['group']!r}" if cut["group"] is not None else "the series"
        notes.append(f"{who} cut at {len(cut['gaps_s'])} gap(s) longer than --max-gap into "
                     f"{', '.join(cut['into'])} (--split-gaps)")
    if series.sign == "flipped":
        notes.append("the sign is flipped: the speed -v is read (a fall recorded up-positive)")
    short = [r["group"] for r in trajectories if r["samples"] < 20]
    if short:
        notes.append(f"{len(short)} trajectory(ies) shorter than 20 samples: "
                     + ", ".join(str(g) for g in short[:8]))
    return notes


def inspect_series(data, v=None, **options) -> Inspection:
    """What the fit would read from ``data``, without fitting: an :class:`Inspection`.

    ``data`` and the options are those of :func:`symfall.fit`'s reading: a file path with the
    keywords of :func:`~symfall.series.read_series` (``time_col``, ``velocity_col``,
    ``position_col``, ``group_col``, ``fps``, ``scale``, ``trim``, ``max_gap``,
    ``split_gaps``, …; the ``symfall inspect`` options of those names), or a DataFrame (the
    same keywords name its columns), or arrays ``(t, v)`` / ``(v, dt=…)``.  Bad input raises
    :class:`~symfall.errors.SymfallError`, as the fit would.  (Named so that it does not shadow
    the standard library's :mod:`inspect` in a notebook; its old name, ``inspect``,
    still works and warns for one release.)

    >>> import symfall
    >>> info = symfall.inspect_series("tracks.csv", position_col="y", fps=50, scale="0.0125cm")  # doctest: +SKIP
    >>> print(info)  # doctest: +SKIP
    >>> info.save_plot("tracks.png")  # doctest: +SKIP
    """
    from .frames import series_for_fit

    series = series_for_fit(data, v, **options)
    trajectories = _trajectory_rows(series)
    return Inspection(series=series, columns=_columns(series), trajectories=trajectories,
                      velocity=_range(series.v), read=series.describe(),
                      notes=_notes(series, trajectories))


# --------------------------------------------------------------------------------------------
# The text and the figure
# --------------------------------------------------------------------------------------------
def _num(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return f"{float(x):.{digits}g}" if math.isfinite(float(x)) else "-"


def _column_lines(c: dict, unit: str) -> list[str]:
    """The ``file``, ``time``, ``velocity`` or ``position``, ``group`` and ``columns`` lines."""
    time = (f"{c['time']!r}, frames at {c['fps']:g} fps" if c["time_unit"] == "frames"
            else f"{c['time']!r} in {c['time_unit']}")
    lines = [f"time       {time}"]
    if c["position"] is not None:
        scale = (f", one unit = {c['scale']['value']:g} {c['scale']['unit']}" if c["scale"]
                 else "")
        lines.append(f"position   {c['position']!r} ({c['position_unit'] or 'no unit stated'}"
                     f"{scale}); velocity its central difference in {unit}")
    else:
        lines.append(f"velocity   {c['velocity']!r} in {unit}")
    if c["group"] is not None:
        how = " (chosen by default: a group-like name with several values)" \
            if c["group_default"] else ""
        lines.append(f"group      {c['group']!r}{how}")
    if c["others"] or c["index_columns"]:
        index = (f"; unnamed index column {', '.join(map(str, c['index_columns']))} ignored"
                 if c["index_columns"] else "")
        lines.append(f"not used   {', '.join(repr(n) for n in c['others']) or '-'}{index}")
    return lines


_HEADER = ("trajectory", "rows", "samples", "from [s]", "to [s]", "gaps", "missing",
           "longest step [dt]", "trimmed [s]", "v min", "v mean", "v max")


def _table(rows: list) -> list[str]:
    """The trajectories as an aligned text table (every trajectory, one line each)."""
    cells = [list(_HEADER)]
    for r in rows:
        cells.append([str(r["group"]) if r["group"] is not None else "(all)", _num(r["rows"]),
                      _num(r["samples"]), _num(r["start_s"]), _num(r["end_s"]), _num(r["gaps"]),
                      _num(r["missing"]), _num(r["longest_gap_steps"], 3),
                      _num(r["trimmed_s"], 3), _num(r["velocity"]["min"]),
                      _num(r["velocity"]["mean"]), _num(r["velocity"]["max"])])
    widths = [max(len(row[j]) for row in cells) for j in range(len(_HEADER))]
    return ["  ".join(c.ljust(w) if j == 0 else c.rjust(w) for j, (c, w) in
                      enumerate(zip(row, widths))).rstrip() for row in cells]


def _text(info: Inspection) -> str:
    s, v = info.series, info.velocity
    unit = s.velocity_unit
    skipped = info.columns["metadata_lines"]
    lines = [f"data       {s.path or 'arrays'}" + (
        f" ({s.delimiter}, {s.n_raw} rows" + (f", {skipped} metadata line(s) skipped)"
                                              if skipped else ")")
        if s.path else f" ({s.n_raw} samples)")]
    lines += _column_lines(info.columns, unit)
    lines.append(f"samples    {s.n} at dt = {s.dt:g} s in {info.n_groups} trajectory(ies); no fit "
                 "made")
    lines.append(f"velocity   {unit}: min {_num(v['min'])}, max {_num(v['max'])}, mean "
                 f"{_num(v['mean'])}, sd {_num(v['sd'])}")
    lines += ["", *_table(info.trajectories), ""]
    lines += [f"note       {n}" for n in info.notes]
    lines.append(f"read       {info.read}")
    return "\n".join(lines)


def _figure(info: Inspection, legend_max: int):
    """The velocity against the time as read, each trajectory its colour; the histogram."""
    from matplotlib.figure import Figure

    s = info.series
    unit = literal_label(s.velocity_unit)
    fig = Figure(figsize=(8.0, 3.2), dpi=100, layout="constrained")
    line, hist = fig.subplots(1, 2, width_ratios=(3, 1))
    many = info.n_groups > legend_max
    colours = trajectory_colours(info.n_groups)
    for k, (row, seg) in enumerate(zip(info.trajectories, s.segments())):
        label = None if many and k >= legend_max else (
            trajectory_label(info.columns["group"], row["group"])
            if row["group"] is not None else "data")
        line.plot(s.t[seg], s.v[seg], lw=0.7, color=colours[k] if label else "0.6", label=label)
    line.set_xlabel("t [s] (as read)")
    line.set_ylabel(f"v [{unit}]")
    count = (f"{info.n_groups} {trajectory_word(info.columns['group'])}"
             f"{'' if info.n_groups == 1 else 's'}")
    line.set_title(f"{literal_label(os.path.basename(s.path or 'arrays'))}: {s.n} samples, "
                   f"dt = {s.dt:g} s, {literal_label(count)}", fontsize=9)
    line.legend(fontsize=7, loc="best", ncol=2 if info.n_groups > 4 else 1,
                title=f"first {legend_max} of {info.n_groups}" if many else None)
    hist.hist(s.v, bins=min(80, max(10, s.n // 20)), color="0.55", edgecolor="none",
              label="all trajectories")
    hist.set_xlabel(f"v [{unit}]")
    hist.set_ylabel("samples")
    hist.set_title("histogram", fontsize=9)
    hist.legend(fontsize=7, loc="upper right")
    hist.tick_params(labelsize=7)
    return fig
