r"""A large series read in chunks: :func:`open_stream`, for the chunked fit.

The file is read once, in blocks of rows (pyarrow's streaming CSV reader), and never held in
memory: its velocities go to a temporary file of float64 (8 bytes a sample, in the marked
temporary folder ``symfall-tmp-stream-*``), from which the fit reads them back chunk by chunk,
and its time steps to another, from which the median step is found exactly
(:func:`order_statistic`).  The columns, units, delimiter, header and metadata lines are chosen
on the file's head by the very rules of :func:`symfall.series.read_series`
(:func:`symfall.series.tables.table_columns`), so the stream's numbers are the reader's.

What it reads: one uniformly sampled trajectory of velocities (the time steps within 1 % of
the median step, as the reader takes them without resampling; ``fps``, ``scale`` and units as
the reader's), every value finite, comma-, semicolon- or tab-separated, no comment line after
the header.  A file that needs more (positions, groups, gaps or jitter to resample, trimming,
dropped rows) is refused with one line saying so: read it with the one-shot reader.

Units: time in s; velocities in the data's unit (as the reader converts them).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import SymfallError
from .resampling import JITTER_TOLERANCE

__all__ = ["HEAD_BYTES", "SeriesStream", "open_stream", "order_statistic"]

#: Bytes of the file's head on which its layout is chosen.
HEAD_BYTES = 1 << 20
#: Rows per block of the streaming reader (about that many samples at a time in memory).
_BLOCK_BYTES = 1 << 24
_UNSUPPORTED = {"position_col": "positions", "trim": "trimming", "drop_nonfinite":
                "dropping rows", "split_gaps": "splitting at gaps", "group_col": "groups",
                "group": "groups"}


@dataclass(frozen=True, eq=False)
class SeriesStream:
    """A series whose samples stay on disk (:func:`open_stream`); the attributes of
    :class:`~symfall.series.Series` a fit reads, and the samples by chunk (:meth:`read`)."""

    path: str
    sha256: str
    n: int
    dt: float
    jitter: float
    velocity_unit: str
    columns: dict
    delimiter: str
    n_raw: int
    sign: str
    input: dict
    folder: Path = field(repr=False)
    groups: tuple = ()
    position: None = None
    resampled: bool = False
    n_dropped: int = 0

    @property
    def n_groups(self) -> int:
        return 1

    def segments(self) -> list[slice]:
        """The one trajectory."""
        return [slice(0, self.n)]

    def read(self, start: int, stop: int) -> np.ndarray:
        """The velocities of samples ``start`` … ``stop − 1`` (signed as the fit takes them)."""
        start, stop = max(0, start), min(self.n, stop)
        with open(self.folder / "v.f64", "rb") as fh:
            fh.seek(8 * start)
            v = np.fromfile(fh, dtype=np.float64, count=max(stop - start, 0))
        return -v if self.sign == "flipped" else v

    def chunks(self, size: int, margin: int = 0) -> Iterator[tuple[int, np.ndarray]]:
        """(start, the samples start − margin … start + size + margin − 1, cut at the ends) for
        start = 0, size, 2·size, …"""
        for start in range(0, self.n, size):
            yield start, self.read(start - margin, start + size + margin)

    def describe(self) -> str:
        """The read line (:func:`symfall.series.tables.describe_input`)."""
        from .tables import describe_input

        return describe_input(self)

    def to_dict(self) -> dict:
        """The model file's ``data`` object, as :meth:`symfall.series.Series.to_dict`'s."""
        return {"path": self.path, "sha256": self.sha256, "n": self.n, "dt": self.dt,
                "units": {"time": "s", "velocity": self.velocity_unit},
                "resampled": False, "jitter": self.jitter, "sign": self.sign, "groups": [],
                "columns": dict(self.columns), "delimiter": self.delimiter,
                "n_raw": self.n_raw, "n_dropped": 0, "input": dict(self.input) or None}

    def close(self) -> None:
        """Remove the temporary files."""
        from ..temporaries import remove_temp_dir

        remove_temp_dir(self.folder)

    def __enter__(self) -> "SeriesStream":
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False


# --------------------------------------------------------------------------------------------
# The head: the reader's choices
# --------------------------------------------------------------------------------------------
def _head(p: Path, spath: str) -> str:
    from .text import decoded_text

    with open(p, "rb") as fh:
        raw = fh.read(HEAD_BYTES)
    if len(raw) == HEAD_BYTES:
        raw = raw[: raw.rfind(b"\n") + 1]
    return decoded_text(raw, spath)


def _first_data_line(text: str, spath: str, delimiter: str | None) -> int:
    """The index of the first data line (the reader's layout: metadata, header)."""
    from .columns import table_delimiter, table_header, table_lines
    from .layout import content_after, leading_metadata

    lines, content = table_lines(text, spath)
    forced = table_delimiter(lines, content, delimiter) if delimiter is not None else None
    skip = leading_metadata(lines, forced, delimiter is not None)
    if skip:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # (the reader's own pass warned already)
            content = content_after(lines, skip, spath)
    delim = table_delimiter(lines, content, delimiter)
    return table_header(lines, content, delim, spath)[1]


def _layout(text: str, spath: str, options: dict) -> dict:
    """The columns, their conversions and the record, chosen on the head as the reader does."""
    from .tables import table_columns

    _, _, table, record = table_columns(text, spath, options)
    if record["group_column"] is not None:
        raise SymfallError(f"{spath}: the chunked fit reads one trajectory; this file has the "
                           f"group column {record['group_column']!r} (fit it without --chunk)")
    names = record["file_columns"]
    tname, vname = record["time_column"], record["velocity_column"]
    readers = record.pop("_readers")
    conv, factor = readers["time"], readers["value"].factor
    fps = conv.fps
    delim = {"comma": ",", "semicolon": ";", "tab": "\t"}.get(table["delimiter"])
    if delim is None:
        raise SymfallError(f"{spath}: the chunked fit reads comma-, semicolon- or tab-separated "
                           "files; this one is separated by whitespace (fit it without --chunk)")
    return {"names": names, "t": names.index(tname), "v": names.index(vname), "fps": fps,
            "time_scale": conv.scale,
            "factor": factor, "delim": delim, "table": table, "record": record,
            "first": _first_data_line(text, spath, options.get("delimiter"))}


# --------------------------------------------------------------------------------------------
# The body, block by block
# --------------------------------------------------------------------------------------------
def _batches(p: Path, lay: dict, spath: str):
    """(time [s], velocity) of each block of rows, as the reader converts them."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    names = [f"c{j}" for j in range(len(lay["names"]))]
    wanted = [names[lay["t"]], names[lay["v"]]]
    reader = pacsv.open_csv(
        p, read_options=pacsv.ReadOptions(skip_rows=lay["first"], column_names=names,
                                          block_size=_BLOCK_BYTES),
        parse_options=pacsv.ParseOptions(delimiter=lay["delim"]),
        convert_options=pacsv.ConvertOptions(include_columns=wanted,
                                              column_types={c: pa.float64() for c in wanted}))
    mul, div = lay["time_scale"]
    while True:
        try:
            batch = reader.read_next_batch()
        except StopIteration:
            return
        except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
            raise SymfallError(f"{spath}: cannot read it in chunks ({' '.join(str(exc).split())}"
                               "); fit it without --chunk") from None
        t = batch.column(wanted[0]).to_numpy(zero_copy_only=False).astype(float, copy=False)
        v = batch.column(wanted[1]).to_numpy(zero_copy_only=False).astype(float, copy=False)
        if lay["fps"] is not None:
            t = t / lay["fps"]
        elif (mul, div) != (1, 1):
            t = t * mul if div == 1 else t / div
        yield t, (v * lay["factor"] if lay["factor"] != 1 else v)


def _check_block(t, v, row0: int, last_t, spath: str, tname: str) -> np.ndarray:
    """The block's time steps (with the one across the block boundary); refuses what the
    reader would refuse (non-finite values, time not increasing)."""
    bad = ~(np.isfinite(t) & np.isfinite(v))
    if bad.any():
        raise SymfallError(f"{spath}: a row with NaN or infinite time or velocity (data row "
                           f"{row0 + int(np.flatnonzero(bad)[0]) + 1}); the chunked fit reads "
                           "finite rows only")
    steps = np.diff(t, prepend=last_t) if last_t is not None else np.diff(t)
    if (steps <= 0).any():
        i = int(np.flatnonzero(steps <= 0)[0]) + (0 if last_t is not None else 1)
        raise SymfallError(f"{spath}: time is not increasing: column {tname!r} goes back at "
                           f"data row {row0 + i + 1}")
    return steps


def _first_pass(p: Path, lay: dict, folder: Path, spath: str) -> dict:
    """Read the body once: the velocities and the steps to the temporary files; the counts."""
    acc = {"n": 0, "negative": 0, "vmin": math.inf, "vmax": -math.inf, "smin": math.inf,
           "smax": -math.inf, "t0": None, "t1": None}
    last_t = None
    tname = lay["record"]["time_column"]
    with open(folder / "v.f64", "wb") as fv, open(folder / "dt.f64", "wb") as fs:
        for t, v in _batches(p, lay, spath):
            if not t.size:
                continue
            steps = _check_block(t, v, acc["n"], last_t, spath, tname)
            v.tofile(fv)
            steps.tofile(fs)
            acc["t0"] = t[0] if acc["t0"] is None else acc["t0"]
            acc["t1"], last_t = t[-1], t[-1]
            acc["n"] += t.size
            acc["negative"] += int(np.count_nonzero(v < 0))
            acc["vmin"], acc["vmax"] = min(acc["vmin"], v.min()), max(acc["vmax"], v.max())
            if steps.size:
                acc["smin"] = min(acc["smin"], steps.min())
                acc["smax"] = max(acc["smax"], steps.max())
    return acc


def order_statistic(path: Path, count: int, rank: int, limit: int = 1 << 20) -> float:
    """The ``rank``-th smallest (0-based) of the ``count`` float64 in the file ``path``, exactly:
    histograms narrow the range it lies in until at most ``limit`` values are left, which are
    read, sorted and indexed (a few passes over the file, memory bounded by ``limit``)."""
    lo, hi, below = -math.inf, math.inf, 0
    while True:
        inside, vmin, vmax = 0, math.inf, -math.inf
        for x in _file_chunks(path, count):
            x = x[(x >= lo) & (x <= hi)]
            inside += x.size
            if x.size:
                vmin, vmax = min(vmin, x.min()), max(vmax, x.max())
        if inside <= limit or vmin == vmax:
            if vmin == vmax:
                return float(vmin)
            kept = np.sort(np.concatenate([x[(x >= lo) & (x <= hi)]
                                           for x in _file_chunks(path, count)]))
            return float(kept[rank - below])
        edges = np.linspace(vmin, vmax, 4097)
        hist = np.zeros(4096, dtype=np.int64)
        for x in _file_chunks(path, count):
            x = x[(x >= vmin) & (x <= vmax)]
            hist += np.bincount(np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 4095),
                                minlength=4096)
        k = int(np.searchsorted(np.cumsum(hist), rank - below, side="right"))
        below += int(hist[:k].sum())
        lo, hi = edges[k], (edges[k + 1] if k < 4095 else vmax)
        hi = np.nextafter(hi, -math.inf) if k < 4095 else hi  # bins are [e_k, e_k+1)


def _file_chunks(path: Path, count: int, size: int = 1 << 22):
    with open(path, "rb") as fh:
        for _ in range(0, count, size):
            yield np.fromfile(fh, dtype=np.float64, count=size)


def _median(folder: Path, count: int) -> float:
    """np.median of the steps in ``dt.f64`` (the mean of the two middle ones for an even count)."""
    path = folder / "dt.f64"
    hi = order_statistic(path, count, count // 2)
    if count % 2:
        return hi
    return float(np.mean(np.array([order_statistic(path, count, count // 2 - 1), hi])))


# --------------------------------------------------------------------------------------------
# The stream
# --------------------------------------------------------------------------------------------
def _check_options(options: dict, spath: str) -> None:
    for name, what in _UNSUPPORTED.items():
        if options.get(name) not in (None, False):
            raise SymfallError(f"{spath}: the chunked fit does not do {what} ({name}); fit "
                               "the file without --chunk")


def _sign(acc: dict, sign: str, spath: str) -> bool:
    """Whether the speed −v is fitted (the reader's rule, :func:`read_series`'s ``sign``)."""
    if sign == "flip":
        return True
    if sign == "auto" and acc["negative"] > 0.5 * acc["n"]:
        warnings.warn(f"{spath}: {100 * acc['negative'] / acc['n']:.0f}% of the velocities are "
                      "negative (a fall recorded up-positive): fitting the speed -v (use --sign "
                      "keep to keep the sign)", stacklevel=3)
        return True
    return False


def _record(lay: dict, acc: dict, dt: float, options: dict) -> dict:
    """The stream's ``input`` record, as :attr:`symfall.series.Series.input` holds it."""
    rec = dict(lay["record"])
    scale = options.get("scale")
    smax = acc["smax"]
    rec.update(trajectories=[{"group": None, "rows": acc["n"], "start_s": float(acc["t0"]),
                              "end_s": float(acc["t1"]), "gaps": 0, "missing": 0,
                              "longest_gap_steps": float(smax / dt)}], gap_splits=[])
    rec["read_options"] = {
        "time_col": rec["time_column"], "velocity_col": rec["velocity_column"],
        "position_col": None, "group_col": None, "delimiter": options.get("delimiter"),
        "fps": options.get("fps"), "scale": None if scale is None else f"{scale[0]!r}{scale[1]}",
        "sign": options["sign_used"], "trim": None, "drop_nonfinite": False,
        "resample": options.get("resample", True), "max_gap": options.get("max_gap"),
        "split_gaps": False}
    return rec


def open_stream(path: str | os.PathLike, *, time_col=None, velocity_col=None, delimiter=None,
                fps=None, scale=None, sign: str = "auto", resample: bool = True,
                max_gap=None, **unsupported) -> SeriesStream:
    """Read the series of ``path`` once into temporary files (module docstring); the keywords
    are :func:`symfall.series.read_series`'s (those the stream cannot honour are refused)."""
    from ..inputs import file_sha256, input_file
    from ..temporaries import make_temp_dir, remove_temp_dir
    from .units import parse_fps, parse_scale

    from .reading import FORMATS

    spath = str(path)
    p = input_file(path, "data file", spath)
    if p.suffix.lower() in FORMATS:
        raise SymfallError(f"{spath}: the chunked fit (--chunk) reads text tables; a "
                           f"{p.suffix[1:]} file is read whole (leave out --chunk)")
    options = {"delimiter": delimiter, "time_col": time_col, "velocity_col": velocity_col,
               "position_col": None, "group_col": None, "fps": parse_fps(fps),
               "scale": parse_scale(scale), "resample": resample, "max_gap": max_gap}
    _check_options(unsupported, spath)
    if sign not in ("auto", "keep", "flip"):
        raise SymfallError(f"unknown sign mode {sign!r}; choose one of auto, keep, flip")
    try:
        import pyarrow.csv  # noqa: F401
    except ImportError:
        raise SymfallError("the chunked fit reads files with pyarrow: pip install pyarrow") \
            from None
    lay = _layout(_head(p, spath), spath, options)
    folder = make_temp_dir("stream")
    try:
        return _stream(p, spath, lay, folder, options, sign, file_sha256(p))
    except BaseException:
        remove_temp_dir(folder)
        raise


def _stream(p: Path, spath: str, lay: dict, folder: Path, options: dict, sign: str,
            sha: str) -> SeriesStream:
    acc = _first_pass(p, lay, folder, spath)
    if acc["n"] < 2:
        raise SymfallError(f"{spath}: fewer than two samples; no time step")
    if acc["vmin"] == acc["vmax"]:
        raise SymfallError(f"{spath}: the velocity is constant (v = {acc['vmin']:g}); there "
                           "is nothing to fit")
    dt = _median(folder, acc["n"] - 1)
    jitter = max(float(acc["smax"]) - dt, dt - float(acc["smin"])) / dt
    if jitter > JITTER_TOLERANCE:
        raise SymfallError(f"{spath}: sampling is not uniform (a step deviates "
                           f"{100 * jitter:.3g}% from the median step {dt:g} s, more than "
                           f"{100 * JITTER_TOLERANCE:g}%): the chunked fit does not resample; "
                           "fit the file without --chunk")
    flipped = _sign(acc, sign, spath)
    options["sign_used"] = "flip" if flipped else "keep"
    table = lay["table"]
    return SeriesStream(path=spath, sha256=sha, n=acc["n"], dt=dt, jitter=jitter,
                        velocity_unit=table["velocity_unit"], columns=dict(table["columns"]),
                        delimiter=table["delimiter"], n_raw=acc["n"],
                        sign="flipped" if flipped else "keep",
                        input=_record(lay, acc, dt, options), folder=folder)
