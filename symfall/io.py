"""Every output symfall writes, under one rule: nothing a user had is ever lost.

Files.  A file output is written whole or not at all: the content goes to a temporary file in the
destination's directory, is flushed to disk and renamed over the destination (``os.replace`` is
atomic).  The destination must be a regular file or not exist: a directory, FIFO, device or
socket is refused; a symbolic link is followed (its target is replaced, the link stays); a file
that is one of the command's own inputs (the same inode) is refused.  A new file gets the mode
the umask gives (0644 under umask 022); a replaced file keeps its mode.

Folders.  A folder output (a report, a models folder, a C export) carries a manifest and is
replaced only by the same kind of output, unchanged: :mod:`symfall.folders` (its names are
importable from here as before).

Package.  Nothing inside the installed symfall package (its modules, the shipped data, the C
sources) is ever an output: :func:`check_not_package`.

Other commands' folders.  No file output lies inside a folder another command wrote (a report,
a campaign: a folder holding a symfall manifest, :func:`symfall.ownership.enclosing_folder`),
unless this process owns that folder.

Temporaries.  Staging folders are named ``.symfall-tmp-<name>-<seal>`` (beside the output),
temporary folders ``symfall-tmp-<purpose>-<seal>`` (in the system's temporary directory) and
the temporary file of an atomic write ``.symfall-tmp-<name>-<seal>.tmp``, where the seal is a
random nonce and a checksum of the name and the nonce
(:func:`symfall.ownership.temp_name`), so that symfall recognises its own temporaries by their
names (:func:`symfall.ownership.is_temporary`) and never takes a user's file that happens to
look like one; each folder also holds a marker file, and the next run that creates one removes
those a killed process left more than a day ago (:func:`remove_stale_temporaries`).  Each step
of an atomic write is a kill point (:func:`symfall.ownership.kill_point`).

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
from .ownership import (TEMP_PREFIX, describe_kind, enclosing_folder, is_temporary, kill_point,
                        temp_name)

__all__ = ["atomic_write", "atomic_write_text", "atomic_write_bytes", "atomic_write_json",
           "check_memory", "file_sha256", "check_output_file", "check_not_package",
           "STALE_AFTER_S", "MARKER", "PACKAGE_DIR", "command_inputs",
           "current_command", "note_input", "input_paths", "input_file", "read_input",
           "make_temp_dir", "remove_temp_dir", "remove_stale_temporaries", "remove_live",
           "forget_live", "remove_file", "new_file_mode", "current_umask", "check_not_inside"]

#: The installed package's own folder: none of its files (modules, data, C sources) is an output.
PACKAGE_DIR = Path(__file__).resolve().parent
#: The marker file inside each temporary folder (only marked folders are ever cleaned up).
MARKER = ".symfall-tmp"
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


def current_umask() -> int:
    """The process's umask (read without changing it where Linux tells it)."""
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
    return 0o666 & ~current_umask()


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
    check_not_package(target, str(path))
    check_not_inside(target, str(path))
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


def check_not_inside(path: str | os.PathLike, label: str) -> None:
    """Refuse (one line, naming ``label``) an output inside a folder another command wrote (one
    that holds a symfall manifest: a report, a models folder, a C export, a campaign), unless
    this process owns it (:func:`symfall.ownership.enclosing_folder`): a folder's files are its
    command's, and a file added or replaced in it would make its command refuse it."""
    found = enclosing_folder(path)
    if found is not None:
        folder, kind = found
        raise SymfallError(f"cannot write {label}: it is inside {folder}, {describe_kind(kind)}; "
                           "symfall writes into a folder only as the command that owns it: name "
                           "an output outside it")


def check_not_package(path: str | os.PathLike, label: str) -> None:
    """Refuse (one line, naming ``label``) an output at or inside the installed symfall package,
    or a folder that holds it: the package's own files (its modules, the shipped data, the C
    sources) are never outputs, whatever way a path leads there."""
    real = Path(os.path.realpath(path))
    if real == PACKAGE_DIR or PACKAGE_DIR in real.parents:
        raise SymfallError(f"cannot write {label}: it is inside the installed symfall package "
                           f"({PACKAGE_DIR}), whose own files are never outputs; name another "
                           "output")
    if real in PACKAGE_DIR.parents:
        raise SymfallError(f"cannot write {label}: it holds the installed symfall package "
                           f"({PACKAGE_DIR}); name another output")


def _write_failure(exc: OSError, tmp: str) -> str:
    """Why writing ``tmp`` failed, as the system says it.  A short write reported without an
    errno (numpy's "N requested and M written") is probed with a write of our own into the
    doomed temporary file, whose errno tells (a full disk: "No space left on device")."""
    if exc.errno is not None:
        return exc.strerror or str(exc)
    try:
        with open(tmp, "ab") as fh:
            fh.write(bytes(1 << 16))
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as probe:
        if probe.errno is not None:
            return probe.strerror or str(probe)
    return str(exc)


def _cannot_write(path, why: str) -> SymfallError:
    """"cannot write PATH: WHY", with the path and the cause alone as attributes (``path``,
    ``reason``), so that an output folder can name the file by the user's output instead of its
    staging folder (:class:`symfall.folders.OutputFolder`)."""
    err = SymfallError(f"cannot write {path}: {why}")
    err.path, err.reason = Path(os.path.abspath(path)), why
    return err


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
        fd, tmp = _new_temp_file(directory, target.name)
    except OSError as exc:
        raise _cannot_write(path, exc.strerror or str(exc)) from None
    try:
        kill_point(f"write {target.name}: temporary made")
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), mode)
            writer(fh)
            fh.flush()
            os.fsync(fh.fileno())
        kill_point(f"write {target.name}: temporary whole")
        os.replace(tmp, target)
        kill_point(f"write {target.name}: renamed")
    except OSError as exc:
        why = _write_failure(exc, tmp)
        remove_file(tmp)
        raise _cannot_write(path, why) from None
    except BaseException:
        remove_file(tmp)
        raise
    finally:
        _LIVE.discard(tmp)
    return target


def _new_temp_file(directory: Path, base: str) -> tuple[int, str]:
    """(descriptor, path) of a new temporary file (:func:`temp_name`) in ``directory``, known
    to :func:`remove_live` before it exists (a Ctrl-C between the two leaves nothing)."""
    for _ in range(100):
        path = os.path.join(directory, temp_name(base))
        _LIVE.add(path)
        try:
            return os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600), path
        except FileExistsError:
            _LIVE.discard(path)
            continue
    raise FileExistsError(f"no free temporary name in {directory}")


def remove_file(tmp: str | os.PathLike) -> None:
    """Unlink ``tmp``; nothing when it is already gone."""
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


def forget_live(path: str | os.PathLike) -> None:
    """Forget a temporary folder of :func:`make_temp_dir` that became an output (committed)."""
    _LIVE.discard(str(path))


def remove_live() -> None:
    """Remove every temporary file and staging folder this process has open (see _LIVE)."""
    for path in list(_LIVE):
        if os.path.isdir(path) and not os.path.islink(path):
            _remove_tree(path)
        else:
            with contextlib.suppress(OSError):
                os.unlink(path)
        _LIVE.discard(path)


def remove_stale_temporaries(parent: str | os.PathLike, prefix: str = TEMP_PREFIX,
                             max_age_s: float = STALE_AFTER_S) -> list[Path]:
    """Remove what killed processes left in ``parent``: folders ``prefix*`` holding symfall's
    marker file and files ``prefix*.tmp``, their names sealed (:func:`is_temporary`), unchanged
    for more than ``max_age_s`` seconds.

    Returns those removed.  Only sealed names are touched (folders with the marker, ``.tmp``
    files), so a user's file or folder that happens to share the prefix stays.  Never raises.
    """
    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(prefix) or not is_temporary(entry.name):
            continue
        try:
            if entry.is_dir(follow_symlinks=False):
                age = now - os.stat(os.path.join(entry.path, MARKER)).st_mtime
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
    """A new marked temporary folder ``[.]symfall-tmp-<purpose>-<seal>`` (:func:`temp_name`) in
    ``parent`` (default the system's temporary directory), after removing stale ones there."""
    parent = Path(parent) if parent is not None else Path(tempfile.gettempdir())
    prefix = ("." if hidden else "") + TEMP_PREFIX
    remove_stale_temporaries(parent, prefix)
    path = None
    try:
        path = _new_temp_dir(parent, purpose, hidden)  # (in _LIVE until the caller removes it,
        # or commits it as an OutputFolder)
        (path / MARKER).write_text(f"{os.getpid()}\n", encoding="ascii")
    except OSError as exc:
        if path is not None:
            remove_temp_dir(path)
        err = SymfallError(f"cannot create a temporary folder in {parent}: "
                           f"{exc.strerror or exc}")
        err.reason = exc.strerror or str(exc)  # the cause alone, for an output's own message
        raise err from None
    return path


def _new_temp_dir(parent: Path, purpose: str, hidden: bool) -> Path:
    """A new folder :func:`temp_name` in ``parent``, known to :func:`remove_live` before it
    exists (a Ctrl-C between the two leaves nothing)."""
    for _ in range(100):
        path = parent / temp_name(purpose, "", hidden)
        _LIVE.add(str(path))
        try:
            path.mkdir(mode=0o700)
            return path
        except FileExistsError:
            _LIVE.discard(str(path))
            continue
    raise FileExistsError(f"no free temporary name in {parent}")


def _remove_tree(path: str | os.PathLike) -> None:
    """``shutil.rmtree``, tried again while the folder is still there (another thread or a
    dying child was still writing into it), at most three times; never raises."""
    for _ in range(3):
        shutil.rmtree(path, ignore_errors=True)
        if not os.path.lexists(path):
            return


def remove_temp_dir(path: str | os.PathLike) -> None:
    """Remove a folder of :func:`make_temp_dir` (and forget it)."""
    _remove_tree(path)
    _LIVE.discard(str(path))
