r"""The results of a sweep on disk: a Parquet directory of part files or one CSV file.

:func:`open_store` opens them (checking the location and any results already there, writing
nothing); rows are appended as tasks complete (atomic Parquet parts, or fsynced CSV lines) and
read back deduplicated by key (:func:`read_results`, :func:`symfall.sweep.rows.dedupe`).
Columns and units: :data:`symfall.sweep.rows.COLUMNS`.
"""

from __future__ import annotations

import csv
import io
import os
import re
import time
import uuid
from pathlib import Path
from typing import Mapping, Sequence

from ..errors import SymfallError
from ..io import check_not_inside, check_not_package
from .rows import COLUMN_NAMES, COLUMNS, clean_row, dedupe, one_line
from .spec import SCHEMA

__all__ = ["INSTALL_HINT", "Store", "ParquetStore", "CsvStore", "open_store", "read_results"]

#: The one line that says how to get the optional dependencies.
INSTALL_HINT = ("symfall sweep needs Dask and pyarrow: pip install 'symfall[distributed]' "
                "(from a checkout: pip install '.[distributed]')")


class Store:
    """Results on disk: read back (raw, possibly with duplicates), appended to, compacted."""

    path: Path

    def read_raw(self) -> list[dict]:
        """Every stored row, duplicates included, in the order written."""
        raise NotImplementedError

    def append(self, rows: Sequence[Mapping]) -> None:
        """Add ``rows`` (each cleaned to :data:`COLUMNS`) durably."""
        raise NotImplementedError

    def compact(self, rows: Sequence[Mapping]) -> None:
        """Replace what is stored by ``rows`` (the deduplicated rows), atomically."""
        raise NotImplementedError

    def rows(self) -> list[dict]:
        """The stored rows, deduplicated by key (:func:`dedupe`)."""
        return dedupe(self.read_raw())


class ParquetStore(Store):
    """A directory ``RESULTS.parquet/`` of Parquet part files.

    Each batch of completed rows is one part file, written to a hidden temporary name in the
    directory, fsynced, and renamed into place (atomic), so a crash loses at most the batch in
    memory and never leaves a partial part; readers take every ``part-*.parquet`` and
    deduplicate by key.  :meth:`compact` rewrites the deduplicated rows as one part and removes
    the older ones.  The directory reads as one table with ``pyarrow.parquet.read_table(path)``
    (or pandas/polars) once the sweep has ended.
    """

    def __init__(self, path: Path):
        self.path = path
        if path.exists() and not path.is_dir():
            raise SymfallError(f"{path} is a file: Parquet results are a directory of part files")
        if path.is_dir():  # symfall deletes parts when it compacts: nothing else may be there
            for entry in sorted(path.iterdir()):
                if not (entry.is_file() and not entry.is_symlink()
                        and _PART_NAME.fullmatch(entry.name)):
                    raise SymfallError(f"{path} holds {entry.name}, which symfall sweep did not "
                                       "write: Parquet results need a folder of their own")

    def _parts(self) -> list[Path]:
        """The part files, in name (time) order."""
        if not self.path.is_dir():
            return []
        return sorted(p for p in self.path.iterdir()
                      if p.name.startswith("part-") and p.name.endswith(".parquet"))

    @staticmethod
    def _schema():
        """The Arrow schema of :data:`COLUMNS`, tagged with :data:`SCHEMA`."""
        import pyarrow as pa

        types = {"str": pa.string(), "float": pa.float64(), "int": pa.int64(), "bool": pa.bool_()}
        return pa.schema([(name, types[kind]) for name, kind in COLUMNS],
                         metadata={"symfall.sweep": SCHEMA})

    def read_raw(self) -> list[dict]:
        import pyarrow.parquet as pq

        rows: list[dict] = []
        for part in self._parts():
            try:
                table = pq.read_table(part)
            except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
                raise SymfallError(f"{part} is not a readable Parquet file ({one_line(exc)})") \
                    from None
            meta = table.schema.metadata or {}
            tag = meta.get(b"symfall.sweep", b"").decode("utf-8", "replace")
            if tag.startswith("symfall.sweep/") and tag != SCHEMA:
                raise SymfallError(f"{part} was written by another symfall version ({tag}; this "
                                   f"one writes {SCHEMA}): run the sweep into a new folder")
            if tag != SCHEMA or tuple(table.column_names) != COLUMN_NAMES:
                raise SymfallError(f"{part} was not written by symfall sweep ({SCHEMA})")
            rows.extend(table.to_pylist())
        return rows

    def _write(self, rows: Sequence[Mapping], tag: str) -> Path:
        """Write ``rows`` as one new part (temporary name, fsync, rename); its path."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        self.path.mkdir(exist_ok=True)
        table = pa.Table.from_pylist([clean_row(r) for r in rows], schema=self._schema())
        name = f"part-{time.time_ns():020d}-{tag}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.path / f".{name}.tmp"
        try:
            with open(tmp, "wb") as fh:
                pq.write_table(table, fh)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self.path / name)
        except OSError as exc:  # a full disk: the parts written before are whole
            tmp.unlink(missing_ok=True)
            raise SymfallError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return self.path / name

    def append(self, rows: Sequence[Mapping]) -> None:
        if rows:
            self._write(rows, "batch")

    def compact(self, rows: Sequence[Mapping]) -> None:
        old = self._parts()
        if len(old) <= 1 and len(rows) == len(self.read_raw()):
            return
        new = self._write(rows, "compact")
        for part in old:
            if part != new:
                part.unlink(missing_ok=True)


#: The names of the files of a Parquet results folder: parts, and a part being written.
_PART_NAME = re.compile(r"\.?part-\d{20}-(batch|compact)-[0-9a-f]{8}\.parquet(\.tmp)?")


class CsvStore(Store):
    """One CSV file: a header of :data:`COLUMNS`, then one row per completed task.

    Rows are appended as single writes, flushed and fsynced; a crash can leave only a partial
    last line, which a reader ignores and the next run cuts off before appending.  Floats are
    written as Python's shortest round-trip repr; an empty field is null.  :meth:`compact`
    rewrites the deduplicated rows atomically.
    """

    def __init__(self, path: Path):
        self.path = path
        if path.exists() and not path.is_file():
            raise SymfallError(f"{path} is not a file")

    @staticmethod
    def _format(row: Mapping) -> list[str]:
        """The CSV fields of a clean row (floats as shortest repr, null as empty)."""
        out = []
        for name, kind in COLUMNS:
            v = row[name]
            if v is None:
                out.append("")
            elif kind == "float":
                out.append(repr(float(v)))
            elif kind == "bool":
                out.append("true" if v else "false")
            else:
                out.append(str(v))
        return out

    @staticmethod
    def _parse(fields: list[str]) -> dict:
        """A row from its CSV fields (the inverse of :meth:`_format`)."""
        row = {}
        for (name, kind), text in zip(COLUMNS, fields):
            if text == "":
                row[name] = None
            elif kind == "float":
                row[name] = float(text)
            elif kind == "int":
                row[name] = int(text)
            elif kind == "bool":
                row[name] = text == "true"
            else:
                row[name] = text
        return row

    def _text(self, rows: Sequence[Mapping], header: bool) -> str:
        """The CSV text of ``rows`` (cleaned), with the header line if ``header``."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        if header:
            w.writerow(COLUMN_NAMES)
        for r in rows:
            w.writerow(self._format(clean_row(r)))
        return buf.getvalue()

    def read_raw(self) -> list[dict]:
        if not self.path.exists():
            return []
        try:
            text = self.path.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SymfallError(f"cannot read {self.path} as CSV results "
                               f"({one_line(exc)})") from None
        if not text:
            return []
        if not text.endswith("\n"):  # a partial last line (a crash mid-write): not a row
            text = text[: text.rfind("\n") + 1]
        reader = csv.reader(io.StringIO(text))
        try:
            records = list(reader)
        except csv.Error as exc:  # a field longer than csv's limit, a NUL byte
            raise SymfallError(f"{self.path} line {reader.line_num}: not a symfall sweep "
                               f"results row ({exc})") from None
        if not records or tuple(records[0]) != COLUMN_NAMES:
            raise SymfallError(f"{self.path} is not a symfall sweep results file ({SCHEMA}): "
                               "its header differs")
        rows = []
        for i, fields in enumerate(records[1:], start=2):
            if len(fields) != len(COLUMNS):
                raise SymfallError(f"{self.path} line {i}: {len(fields)} fields, expected "
                                   f"{len(COLUMNS)}")
            try:
                rows.append(self._parse(fields))
            except ValueError:
                raise SymfallError(f"{self.path} line {i}: a malformed value") from None
        return rows

    def append(self, rows: Sequence[Mapping]) -> None:
        if not rows:
            return
        try:
            self._append(rows)
        except OSError as exc:  # a full disk: a partial last line is cut off by the next run
            raise SymfallError(f"cannot write {self.path}: {exc.strerror or exc}") from None

    def _append(self, rows: Sequence[Mapping]) -> None:
        new = not self.path.exists() or self.path.stat().st_size == 0
        with open(self.path, "r+b" if not new else "wb") as fh:
            if not new:
                data = fh.read()
                cut = data.rfind(b"\n") + 1
                if cut != len(data):  # drop a partial last line before appending
                    fh.truncate(cut)
                fh.seek(0, os.SEEK_END)
            fh.write(self._text(rows, header=new).encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())

    def compact(self, rows: Sequence[Mapping]) -> None:
        from ..io import atomic_write_text

        atomic_write_text(self.path, self._text(rows, header=True))


def open_store(path: str | os.PathLike) -> Store:
    """The results store of ``path``: ``*.parquet`` (a directory of parts) or ``*.csv``.

    Checks the location (the parent directory exists; the format is known; existing results
    are readable) without writing anything.
    """
    p = Path(path)
    lower = p.name.lower()
    check_not_package(p, str(p))
    check_not_inside(p, str(p))
    try:
        os.stat(p)
    except FileNotFoundError:
        pass
    except OSError as exc:  # a symbolic-link loop, a path through a file
        raise SymfallError(f"cannot write {p}: {exc.strerror or exc}") from None
    if not p.parent.exists():
        raise SymfallError(f"cannot write {p}: directory {p.parent} does not exist")
    if lower.endswith(".parquet"):
        try:
            import pyarrow  # noqa: F401
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise SymfallError(f"Parquet results need pyarrow: {INSTALL_HINT}; or use a .csv "
                               "file") from None
        store: Store = ParquetStore(p)
    elif lower.endswith(".csv"):
        store = CsvStore(p)
    else:
        raise SymfallError(f"cannot tell the results format of {p}: use a .parquet or .csv name")
    store.read_raw()  # refuse unreadable or foreign results before running anything
    return store


def read_results(path: str | os.PathLike) -> list[dict]:
    """The rows of a sweep's results (Parquet directory or CSV), one per key (:func:`dedupe`)."""
    p = Path(path)
    if not p.exists():
        raise SymfallError(f"no such results: {p}")
    return open_store(p).rows()
