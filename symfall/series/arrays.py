r"""The validated series: :class:`Series`, and :func:`series_from_arrays` that builds one from arrays.

Every door into symfall (a file through :func:`symfall.series.reading.read_series`, positions
through :mod:`symfall.series.positions`, a DataFrame through :mod:`symfall.series.frames`)
ends here, so one set of checks holds for all of them: finite values (or ``drop_nonfinite``),
time strictly increasing within each trajectory, a velocity that is not constant, steps
jittering by more than 1 % resampled onto the median step dt (or refused), gaps longer than
``max_gap`` median steps refused or split, and the sign rule (a mostly negative series is a
fall recorded up-positive: the speed −v is used, with a warning).  Time in seconds, velocity in
the data's unit (:attr:`Series.velocity_unit`); later stages count time in samples.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import SymfallError
from .layout import group_hint, label_text
from .resampling import (
    check_max_gap,
    median_step,
    resample_jittered,
    split_long_gaps,
    time_steps,
    trajectory_records,
    trajectory_slices,
)
from .tables import describe_input

__all__ = ["Series", "series_from_arrays", "SIGN_MODES"]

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
        return describe_input(self)


def _label(x) -> str:
    """A group label as text (:func:`symfall.series.layout.label_text`)."""
    return label_text(x)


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
