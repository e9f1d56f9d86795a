"""Reading a trajectory file (``.npy`` memory-mapped, or ``.csv``) for the pattern statistics.

:func:`load_trajectory` returns shape (N,) or (M, N) (velocities, one sample a step); a file that
is not what its name says is refused with one line saying what it is.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import SymfallError
from ..inputs import input_file

__all__ = ["load_trajectory"]


def load_trajectory(path) -> np.ndarray:
    """A trajectory from a file: ``.npy`` (memory-mapped, shape (N,) or (M, N)) or ``.csv``.

    A CSV holds one trajectory per column (as ``symfall simulate`` writes them: ``step,v`` or
    ``step,traj_0,…``); lines starting with ``#`` are skipped; with a header line of names, a
    column named ``v`` is taken alone when there is one (e.g. the benchmark series' ``t,v``), and
    index columns (``step``, ``n``, ``t``, ``time``, ``t_s``) are dropped.  Returns shape (N,) or (M, N).
    """
    p = input_file(path, "trajectory file")  # noted: an output may not replace it (symfall.io)
    suffix = p.suffix.lower()
    if suffix == ".npy":
        return _read_npy(p)
    if suffix in (".csv", ".txt"):
        return _read_csv(p)
    raise SymfallError(f"{p}: unknown trajectory format {suffix or '(none)'} (use .npy or .csv)")


_NPY_MAGIC = b"\x93NUMPY"
_NEITHER = "is neither a .npy array nor a CSV of numbers"


def _read_npy(p: Path) -> np.ndarray:
    """A ``.npy`` file, memory-mapped; refused (one line saying what it is) when it is not one,
    holds Python objects, or holds no trajectory or no sample."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(_TEXT_PROBE)
    except OSError as exc:
        raise SymfallError(f"cannot read {p}: {exc.strerror or exc}") from None
    if not head.startswith(_NPY_MAGIC):
        from ..series.text import wide_text_encoding

        if not head:
            raise SymfallError(f"{p} is empty, not a .npy array")
        wide = wide_text_encoding(head)
        if wide is not None:
            raise SymfallError(f"{p} {_NEITHER}: it looks like {wide} text; save it as UTF-8 "
                               "and name it .csv, or save the array with numpy.save")
        if b"\0" in head:
            raise SymfallError(f"{p} {_NEITHER} (binary data without the .npy header); save "
                               "the array with numpy.save (or symfall simulate -o OUT.npy)")
        try:
            _read_csv(p)
        except SymfallError:
            first = next((ln.strip() for ln in head.decode("utf-8", "replace").splitlines()
                          if ln.strip() and not ln.lstrip().startswith("#")), "")
            raise SymfallError(f"{p} {_NEITHER}: it is text (first line {first[:40]!r}); give "
                               "an array saved by numpy.save or a CSV of numbers") from None
        raise SymfallError(f"{p} is a CSV of numbers, not a .npy array (no .npy header); name "
                           f"it {p.stem}.csv to read it as a CSV")
    try:
        arr = np.load(p, mmap_mode="r", allow_pickle=False)
    except ValueError as exc:
        if "allow_pickle" in str(exc) or "pickle" in str(exc).lower():
            raise SymfallError(f"{p} holds an array of Python objects (pickled), not numbers; "
                               "symfall reads numeric arrays only (numpy.save of a float "
                               "array)") from None
        raise SymfallError(f"{p} is not a readable .npy array ({exc})") from None
    except (OSError, EOFError) as exc:
        raise SymfallError(f"{p} is not a readable .npy array ({exc})") from None
    if arr.ndim == 2 and arr.shape[0] == 0:
        raise SymfallError(f"{p} holds 0 trajectories (shape {arr.shape}); a trajectory file "
                           "has shape (N,) or (M, N) with M >= 1 trajectories of N steps")
    if arr.ndim in (1, 2) and arr.size == 0:
        raise SymfallError(f"{p} holds 0 samples (shape {arr.shape}); a trajectory file has "
                           "shape (N,) or (M, N) with N >= 1 steps")
    return arr


_TEXT_PROBE = 8192

#: Column names of a CSV that index the samples rather than hold velocities.
_INDEX_COLUMNS = ("step", "n", "t", "time", "t_s")


def _read_csv(p: Path) -> np.ndarray:
    """A CSV trajectory: one trajectory per column (header names and index columns handled as
    :func:`load_trajectory` says), shape (N,) or (M, N)."""
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise SymfallError(f"cannot read {p}: {exc.strerror or exc}") from None
    from ..series.text import wide_text_encoding

    wide = wide_text_encoding(raw)
    if wide is not None:
        raise SymfallError(f"{p} looks like {wide} text; save it as UTF-8 (for example 'CSV "
                           "UTF-8' in a spreadsheet, or iconv -t UTF-8) and read that")
    if b"\0" in raw:
        raise SymfallError(f"{p} is binary, not a CSV trajectory")
    numbered = [(i + 1, ln.strip()) for i, ln in
                enumerate(raw.decode("utf-8-sig", errors="replace").splitlines())]
    numbered = [(i, ln) for i, ln in numbered if ln and not ln.startswith("#")]
    lines = [ln for _, ln in numbered]
    if not lines:
        raise SymfallError(f"{p} holds no data")
    delim = "," if "," in lines[0] else (";" if ";" in lines[0] else ("\t" if "\t" in lines[0] else None))
    first = [f.strip() for f in (lines[0].split(delim) if delim else lines[0].split())]
    names = None
    try:
        [float(f) for f in first]
    except ValueError:
        names = first
        lines = lines[1:]
        numbered = numbered[1:]
    try:
        rows = [[float(f) for f in (ln.split(delim) if delim else ln.split())] for ln in lines]
        arr = np.array(rows, dtype=float)
    except ValueError:
        raise SymfallError(_csv_problem(p, numbered, delim, len(first))) from None
    if arr.size == 0:
        raise SymfallError(f"{p} holds no data rows")
    if names is not None:
        if len(names) != arr.shape[1]:
            raise SymfallError(f"{p}: the header names {len(names)} columns, the rows hold {arr.shape[1]}")
        if "v" in names:
            return arr[:, names.index("v")].copy()
        keep = [i for i, name in enumerate(names) if name.lower() not in _INDEX_COLUMNS]
        if not keep:
            raise SymfallError(f"{p} has no velocity column (only {', '.join(names)})")
        arr = arr[:, keep]
    return arr[:, 0].copy() if arr.shape[1] == 1 else arr.T.copy()


def _csv_problem(p: Path, numbered, delim, width: int) -> str:
    """The message for a CSV whose rows are not all numbers of one width: the first bad line."""
    for lineno, line in numbered:
        fields = [f.strip() for f in (line.split(delim) if delim else line.split())]
        bad = next((f for f in fields if not _is_float(f)), None)
        if bad is not None:
            return (f"{p} {_NEITHER}: line {lineno} ({line[:40]!r}) holds {bad[:20]!r}, not a "
                    "number")
        if len(fields) != width:
            return (f"{p}: line {lineno} has {len(fields)} fields, the first line {width}; every "
                    "row of a CSV trajectory holds the same columns")
    return f"{p} {_NEITHER}"


def _is_float(text: str) -> bool:
    """Whether ``text`` parses as a float."""
    try:
        float(text)
    except ValueError:
        return False
    return True
