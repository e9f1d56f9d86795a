"""Every output symfall writes, under one rule: nothing a user had is ever lost.

Files.  A file output is written whole or not at all: the content goes to a temporary file in the
destination's directory, is flushed to disk and renamed over the destination (``os.replace`` is
atomic).  The destination must be a regular file or not exist: a directory, FIFO, device or
socket is refused; a symbolic link is followed (its target is replaced, the link stays); a file
that is one of the command's own inputs (the same inode) is refused.  A new file gets the mode
the umask gives (0644 under umask 022); a replaced file keeps its mode.

Folders.  A folder symfall writes (a report, a models folder, a standalone C export) holds a
manifest, :data:`MANIFEST`, listing every file symfall put there with its SHA-256.  symfall
replaces a folder only when it does not exist, is empty, or holds exactly what its manifest lists,
unchanged; anything else (a file the manifest does not list, a listed file edited since, a folder
without a manifest) is refused with one line naming the first such file.  A folder is built in a
staging folder beside it and swapped in at the end, so an error or Ctrl-C leaves the old folder as
it was.

Temporaries.  Staging folders are named ``.symfall-tmp-*`` (beside the output), temporary
folders ``symfall-tmp-*`` (in the system's temporary directory) and the temporary file of an
atomic write ``.symfall-tmp-<name>.*.tmp``; each folder holds a marker file, and the next run that
creates one removes those a killed process left more than a day ago
(:func:`remove_stale_temporaries`).

Inputs.  The command line runs each command inside :func:`command_inputs`; readers call
:func:`note_input` on the files they read, and every output refuses to replace one of them.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import json
import os
import shutil
import stat
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, IO, Iterable, Iterator

from .errors import SymfallError

__all__ = ["atomic_write", "atomic_write_text", "atomic_write_bytes", "atomic_write_json",
           "check_memory", "file_sha256", "check_output_file", "check_output_folder",
           "OutputFolder", "MANIFEST", "TEMP_PREFIX", "STALE_AFTER_S", "command_inputs",
           "note_input", "input_file", "read_input", "make_temp_dir", "remove_temp_dir", "remove_stale_temporaries",
           "remove_live", "new_file_mode"]

#: The manifest file of every folder symfall writes.
MANIFEST = ".symfall-manifest.json"
#: The schema tag of the manifest.
MANIFEST_SCHEMA = "symfall.manifest/1"
#: Prefix of every temporary and staging folder (staging folders beside an output add a dot).
TEMP_PREFIX = "symfall-tmp-"
#: The marker file inside each temporary folder (only marked folders are ever cleaned up).
_MARKER = ".symfall-tmp"
#: Age (s) after which a temporary folder left by a killed process is removed.
STALE_AFTER_S = 24 * 3600.0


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


# --------------------------------------------------------------------------------------------
# The command's inputs
# --------------------------------------------------------------------------------------------
_INPUTS: contextvars.ContextVar[dict | None] = contextvars.ContextVar("symfall_inputs",
                                                                      default=None)


@contextlib.contextmanager
def command_inputs() -> Iterator[None]:
    """Scope of one command: the files :func:`note_input` records are never overwritten in it."""
    token = _INPUTS.set({})
    try:
        yield
    finally:
        _INPUTS.reset(token)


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


def _input_named(st: os.stat_result, extra: Iterable[str | os.PathLike]) -> str | None:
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


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------
_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def _umask() -> int:
    try:  # Linux ≥ 4.7 tells the umask without changing it
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode() -> int:
    """The mode of a new regular file under the current umask (0644 under umask 022)."""
    return 0o666 & ~_umask()


def check_output_file(path: str | os.PathLike,
                      inputs: Iterable[str | os.PathLike] = ()) -> tuple[Path, int]:
    """Where a file output really goes, and the mode it gets.

    Returns ``(target, mode)``: ``target`` is ``path``, or the file a symbolic link ``path``
    points to; ``mode`` is the existing file's permission bits, or :func:`new_file_mode`.
    Raises :class:`SymfallError` (one line, nothing written) when the target is a directory,
    FIFO, device or socket, when its folder does not exist, or when it is one of the command's
    inputs (``inputs`` or those recorded by :func:`note_input`).
    """
    path = Path(path)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    directory = target.parent if str(target.parent) else Path(".")
    try:
        st = os.stat(target)
    except FileNotFoundError:
        if not directory.is_dir():
            raise SymfallError(f"cannot write {path}: directory {directory} does not exist") \
                from None
        return target, new_file_mode()
    except OSError as exc:
        raise SymfallError(f"cannot write {path}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise SymfallError(f"cannot write {path}: it is a directory")
    for test, kind in _KINDS:
        if test(st.st_mode):
            raise SymfallError(f"cannot write {path}: it is {kind}; symfall writes only "
                               "regular files (name a new file)")
    same = _input_named(st, inputs)
    if same is not None:
        raise SymfallError(f"cannot write {path}: it is this command's input {same}; name "
                           "another output file")
    return target, stat.S_IMODE(st.st_mode)


def atomic_write(path: str | os.PathLike, writer: Callable[[IO[bytes]], None], *,
                 inputs: Iterable[str | os.PathLike] = (), replace_input: bool = False) -> Path:
    """Call ``writer(fh)`` on a temporary binary file, then move it onto ``path`` atomically.

    The rules of :func:`check_output_file` apply (``replace_input=True`` allows an update in
    place of an input, as ``symfall match --model`` does by design).  Raises
    :class:`SymfallError` (one line) when the output is refused or cannot be written
    (permissions, a full disk, …); the temporary file is removed.  Returns the path written
    (the link's target for a symbolic link).
    """
    if replace_input:
        token = _INPUTS.set(None)
        try:
            target, mode = check_output_file(path)
        finally:
            _INPUTS.reset(token)
    else:
        target, mode = check_output_file(path, inputs)
    directory = target.parent if str(target.parent) else Path(".")
    remove_stale_temporaries(directory, "." + TEMP_PREFIX)  # what killed writers left here
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{TEMP_PREFIX}{target.name}.", suffix=".tmp",
                                   dir=directory)
    except OSError as exc:
        raise SymfallError(f"cannot write {path}: {exc.strerror or exc}") from None
    _LIVE.add(tmp)
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), mode)
            writer(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        _remove(tmp)
        raise SymfallError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        _remove(tmp)
        raise
    finally:
        _LIVE.discard(tmp)
    return target


def _remove(tmp: str | os.PathLike) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass


def atomic_write_bytes(path: str | os.PathLike, data: bytes, **kwargs) -> Path:
    """Write ``data`` to ``path`` atomically (keywords of :func:`atomic_write`)."""
    return atomic_write(path, lambda fh: fh.write(data), **kwargs)


def atomic_write_text(path: str | os.PathLike, text: str, **kwargs) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (keywords of :func:`atomic_write`)."""
    return atomic_write_bytes(path, text.encode("utf-8"), **kwargs)


def atomic_write_json(path: str | os.PathLike, obj: Any, **kwargs) -> Path:
    """Write ``obj`` as indented JSON (with a trailing newline) to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n", **kwargs)


# --------------------------------------------------------------------------------------------
# Temporary folders
# --------------------------------------------------------------------------------------------
#: The temporary files and staging folders of this process that exist right now, so that an
#: emergency exit (the command line's Ctrl-C watchdog) can remove them: :func:`remove_live`.
_LIVE: set[str] = set()


def remove_live() -> None:
    """Remove every temporary file and staging folder this process has open (see _LIVE)."""
    for path in list(_LIVE):
        if os.path.isdir(path) and not os.path.islink(path):
            shutil.rmtree(path, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                os.unlink(path)
        _LIVE.discard(path)


def remove_stale_temporaries(parent: str | os.PathLike, prefix: str = TEMP_PREFIX,
                             max_age_s: float = STALE_AFTER_S) -> list[Path]:
    """Remove what killed processes left in ``parent``: folders ``prefix*`` holding symfall's
    marker file and files ``prefix*.tmp``, unchanged for more than ``max_age_s`` seconds.

    Returns those removed.  Only marked folders and ``.tmp`` files are touched, so a user's
    folder that happens to share the prefix stays.  Never raises.
    """
    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(prefix):
            continue
        try:
            if entry.is_dir(follow_symlinks=False):
                age = now - os.stat(os.path.join(entry.path, _MARKER)).st_mtime
                if age > max_age_s:
                    shutil.rmtree(entry.path, ignore_errors=True)
                    removed.append(Path(entry.path))
            elif entry.is_file(follow_symlinks=False) and entry.name.endswith(".tmp"):
                if now - entry.stat(follow_symlinks=False).st_mtime > max_age_s:
                    os.unlink(entry.path)
                    removed.append(Path(entry.path))
        except OSError:
            continue
    return removed


def make_temp_dir(purpose: str, parent: str | os.PathLike | None = None,
                  hidden: bool = False) -> Path:
    """A new marked temporary folder ``[.]symfall-tmp-<purpose>-XXXX`` in ``parent`` (default
    the system's temporary directory), after removing stale ones there."""
    parent = Path(parent) if parent is not None else Path(tempfile.gettempdir())
    prefix = ("." if hidden else "") + TEMP_PREFIX
    remove_stale_temporaries(parent, prefix)
    try:
        path = Path(tempfile.mkdtemp(prefix=f"{prefix}{purpose}-", dir=parent))
    except OSError as exc:
        raise SymfallError(f"cannot create a temporary folder in {parent}: "
                           f"{exc.strerror or exc}") from None
    _LIVE.add(str(path))  # until the caller removes it, or commits it as an OutputFolder
    (path / _MARKER).write_text(f"{os.getpid()}\n", encoding="ascii")
    return path


def remove_temp_dir(path: str | os.PathLike) -> None:
    """Remove a folder of :func:`make_temp_dir` (and forget it)."""
    shutil.rmtree(path, ignore_errors=True)
    _LIVE.discard(str(path))


# --------------------------------------------------------------------------------------------
# Folders
# --------------------------------------------------------------------------------------------
def _walk_files(root: Path) -> list[str]:
    """Every entry of ``root`` that is not a directory (files, links, …), relative, sorted."""
    out = []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        rel = os.path.relpath(dirpath, root)
        for name in dirnames:  # a link to a directory is not walked into: it is an entry
            if os.path.islink(os.path.join(dirpath, name)):
                filenames.append(name)
        for name in filenames:
            out.append(os.path.normpath(os.path.join(rel, name)))
    return sorted(out)


def _read_manifest(folder: Path) -> dict[str, str] | None:
    path = folder / MANIFEST
    if not path.is_file() or path.is_symlink():
        return None
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(obj, dict) or obj.get("schema") != MANIFEST_SCHEMA:
        return None
    files = obj.get("files")
    if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                              for k, v in files.items()):
        return None
    return files


def _foreign_entry(folder: Path) -> str | None:
    """The first entry of ``folder`` that symfall may not replace, with why; None if none."""
    entries = _walk_files(folder)
    if not entries:
        return None
    listed = _read_manifest(folder)
    if listed is None:
        first = next((e for e in entries if e != MANIFEST), entries[0])
        return f"{first} (the folder has no valid symfall manifest {MANIFEST})"
    for rel in entries:
        if rel == MANIFEST:
            continue
        full = folder / rel
        if rel not in listed or full.is_symlink() or not full.is_file():
            return f"{rel} (not written by symfall)"
        if file_sha256(full) != listed[rel]:
            return f"{rel} (changed since symfall wrote it)"
    return None


def check_output_folder(folder: str | os.PathLike, flag: str = "-o") -> Path:
    """The absolute path of an output folder that symfall may build or replace as a whole.

    It may not exist yet, be empty, or hold exactly what its manifest lists,
    unchanged.  A symbolic link to a folder is followed.  Anything else — a file, a folder with
    other files, the current directory or one above it — is refused with one line naming the
    first file that would be lost.
    """
    given = Path(folder)
    target = Path(os.path.realpath(given)) if given.is_symlink() else Path(os.path.abspath(given))
    if not target.exists():
        return target  # (its parent is checked when the folder is built)
    if not target.is_dir():
        raise SymfallError(f"cannot write {flag} {folder}: it exists and is not a directory")
    cwd = Path.cwd().resolve()
    if target.resolve() == cwd or target.resolve() in cwd.parents:
        raise SymfallError(f"{flag} {folder} is the current directory or above it; name a new "
                           "folder for the output")
    foreign = _foreign_entry(target)
    if foreign is not None:
        raise SymfallError(f"{flag} {folder} holds other files: {foreign}; symfall replaces only "
                           "a folder it wrote, unchanged: name a new or empty folder")
    return target


def write_manifest(folder: Path) -> Path:
    """List every file under ``folder`` with its SHA-256 in ``folder/MANIFEST``."""
    files = {rel: file_sha256(folder / rel) for rel in _walk_files(folder)
             if rel not in (MANIFEST, _MARKER)}
    obj = {"schema": MANIFEST_SCHEMA, "files": files}
    path = folder / MANIFEST
    path.write_text(json.dumps(obj, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return path


class OutputFolder:
    """A folder output built in a staging folder and swapped in whole.

    >>> with OutputFolder("out") as staging:          # doctest: +SKIP
    ...     (staging / "a.txt").write_text("…")
    ...     # leaving the block without an error: manifest written, folder swapped in

    The target is checked (:func:`check_output_folder`) when the object is made, and again just
    before the swap; on an error or Ctrl-C inside the block the staging folder is removed and the
    target is left as it was.  The staging folder gets the umask's mode.
    """

    def __init__(self, folder: str | os.PathLike, flag: str = "-o"):
        self.label = str(folder)
        self.flag = flag
        self.target = check_output_folder(folder, flag)
        self.staging: Path | None = None

    def __enter__(self) -> Path:
        if not self.target.parent.is_dir():
            raise SymfallError(f"cannot write {self.flag} {self.label}: directory "
                               f"{self.target.parent} does not exist")
        self.staging = make_temp_dir(self.target.name, self.target.parent, hidden=True)
        os.chmod(self.staging, 0o777 & ~_umask())
        return self.staging

    def __exit__(self, exc_type, exc, tb) -> bool:
        staging, self.staging = self.staging, None
        if staging is None:
            return False
        if exc_type is not None:
            remove_temp_dir(staging)
            return False
        try:
            self.commit(staging)
        except BaseException:
            remove_temp_dir(staging)
            raise
        return False

    def commit(self, staging: Path) -> None:
        """Write the manifest into ``staging`` and move it onto the target."""
        _remove(staging / _MARKER)
        write_manifest(staging)
        check_output_folder(self.target, self.flag)  # nothing foreign appeared meanwhile
        old = None
        if self.target.exists():
            old = self.target.with_name(f".{TEMP_PREFIX}old-{self.target.name}-{os.getpid()}")
            if old.exists():
                shutil.rmtree(old, ignore_errors=True)
            os.replace(self.target, old)
            with contextlib.suppress(OSError):  # cleaned up later if this process is killed now
                (old / _MARKER).write_text(f"{os.getpid()}\n", encoding="ascii")
        try:
            os.replace(staging, self.target)
        except OSError:
            if old is not None:
                _remove(old / _MARKER)
                os.replace(old, self.target)
            raise
        _LIVE.discard(str(staging))
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
