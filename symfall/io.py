"""Every output symfall writes, under one rule: nothing a user had is ever lost.

Files.  A file output is written whole or not at all: the content goes to a temporary file in the
destination's directory, is flushed to disk and renamed over the destination (``os.replace`` is
atomic).  The destination must be a regular file or not exist: a directory, FIFO, device or
socket is refused; a symbolic link is followed (its target is replaced, the link stays); a file
that is one of the command's own inputs (the same inode) is refused.  A new file gets the mode
the umask gives (0644 under umask 022); a replaced file keeps its mode.

Folders.  A folder output (a report, a models folder, a C export) carries a manifest and is
replaced only by the same kind of output, unchanged: :mod:`symfall.folders`.

Package.  Nothing inside the installed symfall package (its modules, the shipped data, the C
sources) is ever an output: :func:`check_not_package`.

Other commands' folders.  No file output lies inside a folder another command wrote (a report,
a campaign: a folder holding a symfall manifest, :func:`symfall.ownership.enclosing_folder`),
unless this process owns that folder.

Temporaries.  The temporary file of an atomic write is ``.symfall-tmp-<name>-<seal>.tmp``
beside its destination (:mod:`symfall.temporaries`: the names, the markers, the stale ones'
removal, the registry an emergency exit empties).  Each step of an atomic write is a kill point
(:func:`symfall.ownership.kill_point`).

Inputs.  No output replaces one of the running command's inputs (:mod:`symfall.inputs`).
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any, Callable, IO, Iterable

from .errors import SymfallError
from .inputs import input_named, inputs_not_protected
from .ownership import TEMP_PREFIX, describe_kind, enclosing_folder, kill_point, temp_name
from .temporaries import forget_live, remove_stale_temporaries, track_live

__all__ = ["atomic_write", "atomic_write_text", "atomic_write_bytes", "atomic_write_json",
           "check_output_file", "check_not_package", "check_not_inside", "PACKAGE_DIR",
           "remove_file", "new_file_mode", "current_umask"]

#: The installed package's own folder: none of its files (modules, data, C sources) is an output.
PACKAGE_DIR = Path(__file__).resolve().parent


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
    same = input_named(st, inputs)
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
        with inputs_not_protected():
            target, mode = check_output_file(path)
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
        forget_live(tmp)
    return target


def _new_temp_file(directory: Path, base: str) -> tuple[int, str]:
    """(descriptor, path) of a new temporary file (:func:`temp_name`) in ``directory``, known
    to :func:`remove_live` before it exists (a Ctrl-C between the two leaves nothing)."""
    for _ in range(100):
        path = os.path.join(directory, temp_name(base))
        track_live(path)
        try:
            return os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600), path
        except FileExistsError:
            forget_live(path)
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
