"""The running command's inputs, recorded so that no output ever replaces one of them.

The command line runs each command inside :func:`command_inputs`; readers call
:func:`note_input` (or :func:`input_file` / :func:`read_input`, which check the path first) on
the files they read, and every output (:mod:`symfall.io`) refuses to replace one of them
(:func:`input_named`).  Also here: an input file's SHA-256, and the refusal of a request whose
arrays alone exceed the machine's memory.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import os
from pathlib import Path
from typing import Iterable, Iterator

from .errors import SymfallError

__all__ = ["file_sha256", "check_memory", "command_inputs", "current_command", "input_paths",
           "note_input", "input_file", "read_input", "input_named", "inputs_not_protected"]


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 (hex) of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _physical_memory() -> int | None:
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def check_memory(nbytes: int, what: str) -> None:
    """Refuse (one line) a request whose arrays alone exceed this machine's physical memory."""
    total = _physical_memory()
    if total is not None and nbytes > total:
        raise SymfallError(f"{what} needs {nbytes / 2**30:.3g} GiB of memory, more than this "
                           f"machine's {total / 2**30:.3g} GiB; ask for fewer")


_INPUTS: contextvars.ContextVar[dict | None] = contextvars.ContextVar("symfall_inputs",
                                                                      default=None)
_COMMAND: contextvars.ContextVar[str | None] = contextvars.ContextVar("symfall_command",
                                                                      default=None)


@contextlib.contextmanager
def command_inputs(command: str | None = None) -> Iterator[None]:
    """Scope of one command (``command``: its name, as folder manifests record it): the files
    :func:`note_input` records are never overwritten in it."""
    token = _INPUTS.set({})
    name = _COMMAND.set(f"symfall {command}" if command else None)
    try:
        yield
    finally:
        _COMMAND.reset(name)
        _INPUTS.reset(token)


def current_command() -> str | None:
    """``"symfall NAME"`` inside the command line's :func:`command_inputs`, else None."""
    return _COMMAND.get()


def input_paths() -> list[str]:
    """The paths :func:`note_input` recorded in the running command (as they were given)."""
    return list((_INPUTS.get() or {}).values())


def note_input(path: str | os.PathLike) -> None:
    """Record ``path`` as an input of the running command (no-op outside :func:`command_inputs`)."""
    inputs = _INPUTS.get()
    if inputs is None:
        return
    try:
        st = os.stat(path)
    except OSError:
        return
    inputs[(st.st_dev, st.st_ino)] = str(path)


def input_file(path: str | os.PathLike, what: str = "file", label: str | None = None) -> Path:
    """``path`` as a readable input of the running command: refuses (one line) a missing path
    ("no such {what}: …") or one that is not a file, and records it (:func:`note_input`).
    ``label`` is how messages name it (default the path)."""
    p, label = Path(path), label or str(path)
    if not p.exists():
        raise SymfallError(f"no such {what}: {label}")
    if not p.is_file():
        raise SymfallError(f"not a file: {label}")
    note_input(p)
    return p


def read_input(path: str | os.PathLike, what: str = "file", label: str | None = None) -> bytes:
    """The bytes of an input file (:func:`input_file`'s checks; an unreadable one refused)."""
    p = input_file(path, what, label)
    try:
        return p.read_bytes()
    except OSError as exc:
        raise SymfallError(f"cannot read {label or p}: {exc.strerror or exc}") from None


def input_named(st: os.stat_result, extra: Iterable[str | os.PathLike] = ()) -> str | None:
    """The path (as given) of the input, among ``extra`` and the running command's recorded
    ones, that is the file ``st`` describes (the same device and inode); None when none is."""
    key = (st.st_dev, st.st_ino)
    for p in extra:
        try:
            s = os.stat(p)
        except OSError:
            continue
        if (s.st_dev, s.st_ino) == key:
            return str(p)
    inputs = _INPUTS.get() or {}
    return inputs.get(key)


@contextlib.contextmanager
def inputs_not_protected() -> Iterator[None]:
    """A block in which the running command's inputs may be replaced (``symfall match
    --model`` updates its model file in place, by design)."""
    token = _INPUTS.set(None)
    try:
        yield
    finally:
        _INPUTS.reset(token)
