r"""Reading a series from a Parquet file: tracks saved by pandas (``df.to_parquet``, trackpy's
``frame``, ``particle``, ``x``, ``y``), or any table of columns.

A format of :data:`symfall.series.reading.FORMATS` (``.parquet``, ``.pq``).  The file's columns
are read with pyarrow and chosen, converted and checked by the rules of a table in memory
(:func:`symfall.series.frames.series_from_columns`: the same defaults as a text file's, the
units from the names, a ``particle``-like column taken as the group, a named index as a
column; pandas' unnamed index, ``__index_level_0__``, is not a column), so that a Parquet file
and the CSV of the same table give the same series and the same fit.  The Series records the
file's path and SHA-256 as a text file's does, and the reading options that read it again.
Time in seconds (frames with ``fps``), velocities in the data's unit, positions differentiated
(``position_col``, with ``scale`` or ``mpp``).  Needs pyarrow (``pip install
'symfall[parquet]'``); without it, and for a file pyarrow cannot read, one line.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..errors import SymfallError
from ..inputs import file_sha256, input_file

__all__ = ["read_parquet", "INSTALL_HINT"]

#: What to install when pyarrow is missing.
INSTALL_HINT = "pip install 'symfall[parquet]'"


def _columns(path: Path, spath: str) -> dict[str, np.ndarray]:
    """The file's columns by name (pandas' unnamed index left out)."""
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise SymfallError(f"reading the Parquet file {spath} needs pyarrow: "
                           f"{INSTALL_HINT}") from None
    try:
        table = pq.read_table(path)
    except (OSError, ValueError, TypeError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        first = " ".join(str(exc).split())[:200]
        raise SymfallError(f"cannot read {spath} as a Parquet file: {first}") from None
    columns = {}
    for name in table.column_names:
        if name.startswith("__index_level_"):
            continue
        try:
            columns[str(name)] = table.column(name).to_numpy()
        except (TypeError, ValueError, NotImplementedError):  # nested or other non-array types
            columns[str(name)] = np.asarray(table.column(name).to_pylist(), dtype=object)
    if not columns:
        raise SymfallError(f"{spath}: the Parquet file has no columns")
    return columns


def read_parquet(spath: str, path: Path, options: dict, sign: str, trim):
    """The Series of the Parquet file ``path`` (named ``spath`` in messages) read with the
    checked ``options`` of :func:`symfall.series.reading.read_series`."""
    from .frames import series_from_columns
    from .reading import read_options_record
    from .trimming import parse_trim, trim_series

    parse_trim(trim)  # (refused before the file is read)
    if options.get("delimiter") is not None:
        raise SymfallError(f"{spath}: --delimiter applies to a text table, not to a Parquet "
                           "file")
    input_file(path, "file", spath)
    columns = _columns(path, spath)
    value = options["position_col"] or options["velocity_col"]
    reading = {k: options[k] for k in ("drop_nonfinite", "resample", "max_gap", "split_gaps")}
    series = series_from_columns(columns, spath, options["time_col"], v=value,
                                 groups=options["group_col"],
                                 position=options["position_col"] is not None,
                                 scale=options["scale"], fps=options["fps"], sign=sign,
                                 **reading)
    record = {"source": spath, "format": "parquet", "file_columns": list(columns)}
    series = dataclasses.replace(series, path=spath, sha256=file_sha256(path),
                                 delimiter="parquet", input={**series.input, **record})
    options = {**options, "delimiter": None}
    record["read_options"] = read_options_record(series, series.input, options, trim)
    series = dataclasses.replace(series, input={**series.input, **record})
    return trim_series(series, trim)
