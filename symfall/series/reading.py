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
  longer than ``max_gap`` median steps (default :data:`symfall.vocabulary.MAX_GAP_STEPS`) is refused rather than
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

import dataclasses
import hashlib
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SymfallError
from .layout import group_hint, label_text
from .text import decoded_text, file_bytes
from .tables import table_columns
from .resampling import (
    check_max_gap,
    median_step,
    resample_jittered,
    split_long_gaps,
    time_steps,
    trajectory_records,
    trajectory_slices,
)

__all__ = [
    "Series",
    "read_series",
    "series_from_arrays",
    "SIGN_MODES",
]

#: Sign handling: ``auto`` flips a mostly negative series, ``keep`` never flips, ``flip`` always.
SIGN_MODES: tuple[str, ...] = ("auto", "keep", "flip")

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
    input : dict
        What :func:`read_series` chose and did (empty for arrays): ``time_column``,
        ``time_unit`` (as read: ``"s"``, ``"ms"``, ``"frames"``…), ``fps``, ``velocity_column``
        or ``position_column`` with ``position_unit`` and ``scale`` (``{"value", "unit"}``),
        ``velocity_unit``, ``group_column``, ``group_default`` (taken because the time goes
        back), ``metadata_lines`` (skipped), ``index_columns`` (ignored), ``trim`` (per
        trajectory, :func:`symfall.series.trimming.trim_series`) and ``read_options`` (the
        keywords of :func:`read_series` that read the file again the same way).
    position : numpy.ndarray or None
        Positions the velocity is the central difference of [its length unit, signed as v]
        (the tracking noise is read where it enters, :mod:`symfall.series.noise`), or None.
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
    input: dict = field(default_factory=dict)
    position: np.ndarray | None = None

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
            "input": dict(self.input) or None,
        }

    def describe(self) -> str:
        """One line: the columns and units read, groups, skipped lines and trim (the commands
        print it on stderr)."""
        from .tables import describe_input

        return describe_input(self)



# --------------------------------------------------------------------------------------------
# Reading the table
# --------------------------------------------------------------------------------------------
def _label(x) -> str:
    """A group label as text (:func:`symfall.series.layout.label_text`)."""
    return label_text(x)


def read_series(path: str | os.PathLike, *, time_col: str | None = None,
                velocity_col: str | None = None, group_col: str | None = None,
                delimiter: str | None = None, drop_nonfinite: bool = False,
                resample: bool = True, sign: str = "auto", max_gap: float | None = None,
                position_col: str | None = None, fps: float | None = None, scale=None,
                trim=None, group: str | None = None, split_gaps: bool = False) -> Series:
    """Read a velocity (or position) series from a text table and validate it.

    The rules (columns, units, groups, frames, positions, metadata lines, gaps, trimming) are in
    docs/input-format.md; every keyword is the command-line option of that name.

    Parameters
    ----------
    path : str or path-like
        The table (comma, semicolon, tab or whitespace; ``#`` comments; optional header).
    time_col, velocity_col, position_col : str, optional
        Column names or 1-based positions.  Time in seconds or the unit its name or a
        ``# units:`` line states.  ``position_col`` reads positions instead of a velocity: the
        velocity is their central difference per trajectory (:mod:`symfall.series.positions`).
    group_col, group : str, optional
        Column labelling each row's trajectory (synonyms); default a ``particle``/``drop``-like
        column with several values (warned).  Derivatives never cross two trajectories.
    delimiter : str, optional
        Force ``","``, ``";"``, ``"\\t"`` or ``"whitespace"``.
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
    scale : str or (float, str), optional
        Length of one position unit (``"0.0125cm"``, ``"1mm"``, ``(2.5e-4, "m")``); the velocity
        is then in that unit per second (:mod:`symfall.series.units`).
    trim : ``"auto"`` or float, optional
        Drop the start of each trajectory: that many seconds, or the release transient
        (:mod:`symfall.series.trimming`).

    Returns
    -------
    Series
        With :attr:`Series.input` recording the columns, units and trim chosen.  Every problem
        with the file, its content or an option raises :class:`SymfallError` (one line).
    """
    from .units import parse_fps, parse_scale

    if group is not None and group_col is not None and group != group_col:
        raise SymfallError(f"group={group!r} and group_col={group_col!r} disagree; give one")
    if position_col is not None and velocity_col is not None:
        raise SymfallError("give a velocity column (--velocity-col) or a position column "
                           "(--position-col), not both")
    options = {"delimiter": delimiter, "time_col": time_col, "velocity_col": velocity_col,
               "position_col": position_col, "group_col": group_col or group,
               "fps": parse_fps(fps), "scale": parse_scale(scale),
               "drop_nonfinite": drop_nonfinite, "resample": resample, "max_gap": max_gap,
               "split_gaps": bool(split_gaps)}
    return _read_file(str(path), Path(path), options, sign, trim)


def _read_file(spath: str, p: Path, options: dict, sign: str, trim) -> Series:
    """:func:`read_series` once its options are checked."""
    from .positions import series_from_positions, warn_if_position_like
    from .trimming import parse_trim, trim_series

    parse_trim(trim)  # (refused before the file is read)
    raw = file_bytes(p, spath)
    t, values, table, record = table_columns(decoded_text(raw, spath), spath, options)
    common = dict(drop_nonfinite=options["drop_nonfinite"], resample=options["resample"],
                  sign=sign, path=spath, max_gap=options["max_gap"],
                  split_gaps=options["split_gaps"])
    table["sha256"] = hashlib.sha256(raw).hexdigest()
    if options["position_col"] is not None:
        labels = table.pop("group")
        series = series_from_positions(t, values, group=labels, _table={
            **table, "_factor": record.pop("position_factor")}, **common)
    else:
        stated = record.pop("_stated_unit")
        series = series_from_arrays(t, values, **common, **table)
        warn_if_position_like(series, record["velocity_column"], options["velocity_col"] is None,
                              stated_unit=stated, scaled=options["scale"] is not None)
    record["read_options"] = _read_options(series, record, options, trim)
    series = dataclasses.replace(series, input={**series.input, **record})
    return trim_series(series, trim)


def _read_options(series: Series, record: dict, options: dict, trim) -> dict:
    """The keywords of :func:`read_series` that read the file again as it was read."""
    from .trimming import parse_trim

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


# --------------------------------------------------------------------------------------------
# Validation (shared by files and arrays)
# --------------------------------------------------------------------------------------------
def _sample_arrays(t, v, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Time [s] and velocity as flat float arrays of one length, not empty."""
    t = np.asarray(t, dtype=float).ravel()
    v = np.asarray(v, dtype=float).ravel()
    if t.shape != v.shape:
        raise SymfallError(f"{where}: time and velocity have different lengths ({t.size}, {v.size})")
    if t.size == 0:
        raise SymfallError(f"{where}: no samples")
    return t, v


def _group_labels(group, t: np.ndarray, where: str):
    """The group column as text labels, one per sample (None without groups)."""
    if group is None:
        return None
    group = np.asarray(group, dtype=object).ravel()
    if group.shape != t.shape:
        raise SymfallError(f"{where}: the group column has {group.size} rows, expected {t.size}")
    return np.array([_label(g) for g in group], dtype=object)


def _finite_rows(t, v, rows, group, drop_nonfinite: bool, where: str):
    """(t, v, rows, group, dropped): NaN or infinite rows refused, or dropped when asked."""
    bad = ~(np.isfinite(t) & np.isfinite(v))
    if not bad.any():
        return t, v, rows, group, 0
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
    if t.size == 0:
        raise SymfallError(f"{where}: no finite samples left after dropping {nbad} row(s)")
    return t, v, rows, group, nbad


def _trajectories(t, v, rows, group):
    """(t, v, trajectory index, rows, labels): samples sorted stably by trajectory, the
    trajectories in order of first appearance."""
    if group is None:
        return t, v, np.zeros(t.size, dtype=np.int64), rows, ()
    labels, first_seen, codes = np.unique(group.astype(str), return_index=True, return_inverse=True)
    order_of_label = np.argsort(first_seen, kind="stable")
    rank = np.empty_like(order_of_label)
    rank[order_of_label] = np.arange(order_of_label.size)
    gidx = rank[codes.ravel()]
    groups = tuple(str(labels[i]) for i in order_of_label)
    perm = np.argsort(gidx, kind="stable")
    return t[perm], v[perm], gidx[perm], rows[perm], groups


def _signed(v: np.ndarray, sign: str, where: str) -> tuple[np.ndarray, bool]:
    """(v or the speed −v, flipped): ``flip`` always, ``auto`` when most velocities are < 0
    (with a warning naming the caller's caller)."""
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
                stacklevel=3,
            )
    return (-v if flipped else v), flipped


def _time_steps(t, rows, segs, groups, where: str, tname: str, advice: dict):
    """:func:`~symfall.series.resampling.time_steps`; when the time goes back, the error names
    the column that looks like the group (``advice["likely_group"]``), if any."""
    try:
        return time_steps(t, rows, segs, groups, where, tname, advice)
    except SymfallError as exc:
        if advice.get("likely_group") is None:
            raise
        raise SymfallError(str(exc) + group_hint(advice["likely_group"],
                                                 advice.get("group_option"))) from None


def _split_gaps(t, v, gidx, groups, grid, max_gap, where: str):
    """(gidx, groups, segs, steps, dt, jitter, record): the trajectories cut at the gaps longer
    than ``max_gap`` steps (none cut for None), the grid ``(segs, steps, dt, jitter)`` of what
    is left, and the record ``{"trajectories", "gap_splits"}`` of :attr:`Series.input`."""
    segs, steps, dt, jitter = grid
    splits = []
    if max_gap is not None:
        gidx, groups, splits = split_long_gaps(t, gidx, segs, steps, groups, dt, max_gap)
        if splits:
            segs = trajectory_slices(gidx)
            steps = [np.diff(t[s]) for s in segs]
            dt, jitter = median_step(steps, v, where)
    record = {"trajectories": trajectory_records(t, segs, steps, groups, dt),
              "gap_splits": splits}
    return gidx, groups, segs, steps, dt, jitter, record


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
    split_gaps: bool = False,
    _advice: dict | None = None,
) -> Series:
    """Validate time [s] and velocity arrays (and optional group labels) into a :class:`Series`.

    The same checks as :func:`read_series` (which calls this): finite values, time strictly
    increasing within each trajectory, non-constant velocity, resampling of a jittered series,
    sign handling.  ``where`` in messages is ``path`` (or ``"series"``).  ``max_gap`` is the
    longest gap (in median time steps) the resampler fills (default :data:`symfall.vocabulary.MAX_GAP_STEPS`);
    ``split_gaps``: a longer one cuts its trajectory (``L#1``, ``L#2``), :attr:`Series.input`
    records it (``gap_splits``) and each trajectory as read (``trajectories``).
    ``_advice`` (from :func:`read_series`, messages only): ``time_default`` (the time column was
    chosen by default), ``other_columns`` (the file's other column names) and ``likely_group``
    (a column that looks like the group, :func:`symfall.series.layout.likely_group`).
    """
    where = path or "series"
    if sign not in SIGN_MODES:
        raise SymfallError(f"unknown sign mode {sign!r}; choose one of {', '.join(SIGN_MODES)}")
    max_gap = check_max_gap(max_gap)
    advice = dict(_advice or {})
    tname = (columns or {}).get("time") or "t"
    t, v = _sample_arrays(t, v, where)
    n_raw = int(t.size) if n_raw is None else int(n_raw)
    group = _group_labels(group, t, where)
    rows = np.arange(t.size)  # data row (0-based) of each sample, for messages
    t, v, rows, group, n_dropped = _finite_rows(t, v, rows, group, drop_nonfinite, where)
    t, v, gidx, rows, groups = _trajectories(t, v, rows, group)
    segs = trajectory_slices(gidx)
    steps = _time_steps(t, rows, segs, groups, where, tname, advice)
    dt, jitter = median_step(steps, v, where)
    gidx, groups, segs, steps, dt, jitter, raw = _split_gaps(
        t, v, gidx, groups, (segs, steps, dt, jitter), max_gap if split_gaps else None, where)
    t, v, gidx, resampled = resample_jittered(
        t, v, gidx, steps=steps, rows=rows, segs=segs, groups=groups, dt=dt, jitter=jitter,
        resample=resample, max_gap=max_gap, where=where, tname=tname)
    v, flipped = _signed(v, sign, where)
    for frozen in (t, v, gidx):
        frozen.setflags(write=False)
    return Series(
        t=t, v=v, group_index=gidx, groups=groups, dt=dt, path=path, sha256=sha256,
        columns=dict(columns or {"time": "t", "velocity": "v", "group": None}),
        velocity_unit=velocity_unit, resampled=resampled, jitter=jitter,
        sign="flipped" if flipped else "keep", n_raw=n_raw, n_dropped=n_dropped,
        delimiter=delimiter, input=raw,
    )
