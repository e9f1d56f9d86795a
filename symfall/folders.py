"""Folder outputs (a report, a models folder, a standalone C export): owned by what wrote them.

A folder symfall writes holds a manifest, :data:`symfall.ownership.MANIFEST`, that records which
kind of output it is (:data:`symfall.ownership.KINDS`: ``report``, ``models``, ``c-export``; a
campaign's folder, :mod:`symfall.campaign.folder`, has its own), the command that wrote it,
every folder in it and every file with its SHA-256.  symfall replaces a folder only when

* it does not exist or is empty (no file and no folder in it), or it holds exactly what its
  manifest lists, unchanged, and the manifest is of the same kind as the new output (a report
  never replaces a C export, nor the other way round);
* it does not lie inside another symfall folder (a C export inside a report is the report's; no
  command writes into another command's folder: :func:`symfall.ownership.enclosing_folder`);
* it holds none of the command's inputs (:func:`symfall.inputs.note_input`);
* it is not inside the installed symfall package (:func:`symfall.io.check_not_package`).

Anything else — a file the manifest does not list, a folder symfall did not write (an empty one
included), a listed file edited since, a manifest that is not a regular file or names no kind —
is refused with one line naming the first such entry.  A manifest written before kinds were
recorded has its kind read off what it lists (``report.json``: a report; ``fit.json``: a models
folder; ``symfall_kernel.c``: a C export).  A folder is built in a staging folder beside it and
swapped in at the end (:class:`OutputFolder`), so an error or Ctrl-C leaves the old folder as it
was.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from .errors import SymfallError
from .io import check_not_package, current_umask, remove_file
from .inputs import current_command, file_sha256, input_paths
from .temporaries import MARKER, forget_live, make_temp_dir, remove_temp_dir
from .ownership import (KINDS, MANIFEST, MANIFEST_SCHEMA, describe_kind, disown,
                        enclosing_folder, own, temp_name)

__all__ = ["check_output_folder", "check_parent", "write_manifest", "OutputFolder"]

#: How the kind of a manifest that does not record one is read off the files it lists.
_OLD_KINDS = (("report.json", "report"), ("fit.json", "models"), ("symfall_kernel.c", "c-export"))


@dataclass(frozen=True)
class _Manifest:
    kind: str | None
    files: dict
    dirs: frozenset | None  # None: not recorded (then the folders of the listed files)


def _walk(root: Path) -> tuple[list[str], list[str]]:
    """(every entry of ``root`` that is not a directory: files, links, …; every directory),
    relative and sorted.  A folder that cannot be listed is refused (one line)."""
    files, dirs = [], []

    def refuse(exc: OSError):
        raise SymfallError(f"cannot read {exc.filename}: {exc.strerror or exc}; symfall "
                           "replaces only a folder it can check whole")

    for dirpath, dirnames, filenames in os.walk(root, onerror=refuse, followlinks=False):
        rel = os.path.relpath(dirpath, root)
        for name in list(dirnames):  # a link to a directory is not walked into: it is an entry
            if os.path.islink(os.path.join(dirpath, name)):
                filenames.append(name)
                dirnames.remove(name)
        dirs.extend(os.path.normpath(os.path.join(rel, name)) for name in dirnames)
        files.extend(os.path.normpath(os.path.join(rel, name)) for name in filenames)
    return sorted(files), sorted(dirs)


def _parents(rel: str) -> set[str]:
    out, parent = set(), os.path.dirname(rel)
    while parent:
        out.add(parent)
        parent = os.path.dirname(parent)
    return out


def _read_manifest(folder: Path) -> _Manifest | None:
    """The manifest of ``folder``; None when there is no valid one (not a regular file, not
    JSON, another schema, a malformed listing)."""
    path = folder / MANIFEST
    if path.is_symlink() or not path.is_file():
        return None
    try:
        if path.stat().st_size > (64 << 20):
            return None
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(obj, dict) or obj.get("schema") != MANIFEST_SCHEMA:
        return None
    files, dirs, kind = obj.get("files"), obj.get("dirs"), obj.get("kind")
    if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                              for k, v in files.items()):
        return None
    if dirs is not None and not (isinstance(dirs, list) and all(isinstance(d, str)
                                                                for d in dirs)):
        return None
    if kind is None:  # written before kinds were recorded
        kind = next((k for name, k in _OLD_KINDS if name in files), None)
    elif kind not in KINDS:
        return None
    return _Manifest(kind, files, None if dirs is None else frozenset(dirs))


def _foreign_entry(folder: Path, listed: _Manifest | None) -> str | None:
    """The first entry of ``folder`` that symfall may not replace, with why; None if none."""
    files, dirs = _walk(folder)
    if not files and not dirs:
        return None
    if listed is None:
        if MANIFEST in dirs:
            return f"{MANIFEST} (a folder, not symfall's manifest)"
        first = next((e for e in sorted(files + [d + "/" for d in dirs]) if e != MANIFEST),
                     MANIFEST)
        return f"{first} (the folder has no valid symfall manifest {MANIFEST})"
    known = listed.dirs if listed.dirs is not None else set().union(
        *(_parents(rel) for rel in listed.files))
    for rel in dirs:
        if rel not in known:
            return f"{rel}/ (a folder symfall did not write)"
    for rel in files:
        if rel == MANIFEST:
            continue
        full = folder / rel
        if rel not in listed.files or full.is_symlink() or not full.is_file():
            return f"{rel} (not written by symfall)"
        try:
            digest = file_sha256(full)
        except OSError as exc:
            return f"{rel} (unreadable: {exc.strerror or exc})"
        if digest != listed.files[rel]:
            return f"{rel} (changed since symfall wrote it)"
    return None


def _owner(target: Path) -> str | None:
    """Why ``target`` belongs to a symfall folder around it (None when it does not): it is
    listed in that folder's manifest, that folder holds one of the command's inputs, or it
    merely lies inside it (no command writes into another's folder:
    :func:`symfall.ownership.enclosing_folder`)."""
    found = enclosing_folder(target)
    if found is None:
        return None
    above, kind = found
    listed = _read_manifest(above)
    what = describe_kind(kind)
    rel = Path(os.path.realpath(target.parent), target.name).relative_to(above).as_posix()
    if listed is not None and (rel in (listed.dirs or ())
                               or any(k.startswith(rel + "/") for k in listed.files)):
        return f"it is part of {above}, {what}"
    inputs = [Path(os.path.realpath(p)) for p in input_paths()]
    held = next((p for p in inputs if above in p.parents), None)
    if held is not None:
        return f"it is inside {above}, {what} that holds this command's input {held}"
    return (f"it is inside {above}, {what} (symfall writes into a folder only as the command "
            "that owns it)")


def _resolve(given: Path, flag: str, label: str) -> Path:
    """The absolute target of ``given`` (a link to a folder followed); a link that cannot be
    followed (a loop) or a path that cannot be examined is refused, naming the user's path."""
    try:
        os.stat(given)
    except FileNotFoundError:
        pass
    except OSError as exc:
        raise SymfallError(f"cannot write {flag} {label}: {exc.strerror or exc}") from None
    if given.is_symlink():
        return Path(os.path.realpath(given))
    return Path(os.path.abspath(given))


def check_output_folder(folder: str | os.PathLike, flag: str = "-o",
                        kind: str = "folder", parent: bool = True) -> Path:
    """The absolute path of an output folder of ``kind`` that symfall may build or replace.

    The rules are the module's.  A symbolic link to a folder is followed.  A new folder's parent
    must be a directory already (checked here, before a command does its work, unless ``parent``
    is false: then :func:`check_parent` later).  Raises :class:`SymfallError` (one line, naming
    the first entry that would be lost) otherwise.
    """
    label = str(folder)
    target = _resolve(Path(folder), flag, label)
    check_not_package(target, f"{flag} {label}")
    if not target.exists():
        owner = _owner(target)
        if owner is not None:
            raise SymfallError(f"cannot write {flag} {label}: {owner}; name a folder of its own")
        if parent:
            check_parent(target, flag, label)
        return target
    if not target.is_dir():
        raise SymfallError(f"cannot write {flag} {label}: it exists and is not a directory")
    cwd = Path.cwd().resolve()
    if target.resolve() == cwd or target.resolve() in cwd.parents:
        raise SymfallError(f"{flag} {label} is the current directory or above it; name a new "
                           "folder for the output")
    _check_replaceable(target, flag, label, kind)
    return target


def check_parent(target: Path, flag: str = "-o", label: str | None = None) -> None:
    """Refuse a new output folder ``target`` whose parent is not an existing directory."""
    if not target.parent.is_dir():
        why = "is not a directory" if target.parent.exists() else "does not exist"
        raise SymfallError(f"cannot write {flag} {label or target}: directory {target.parent} "
                           f"{why}")


def _check_replaceable(target: Path, flag: str, label: str, kind: str) -> None:
    """Refuse an existing folder ``target`` that the new output of ``kind`` may not replace."""
    owner = _owner(target)
    if owner is not None:
        raise SymfallError(f"cannot write {flag} {label}: {owner}; name a folder of its own")
    held = next((p for p in map(os.path.realpath, input_paths())
                 if target.resolve() in Path(p).parents), None)
    if held is not None:
        raise SymfallError(f"cannot write {flag} {label}: it holds this command's input "
                           f"{held}; name a new folder for the output")
    listed = _read_manifest(target)
    foreign = _foreign_entry(target, listed)
    if foreign is not None:
        raise SymfallError(f"{flag} {label} holds other files: {foreign}; symfall replaces only "
                           "a folder it wrote, unchanged: name a new or empty folder")
    if listed is not None and listed.kind != kind:
        theirs = describe_kind(listed.kind)
        raise SymfallError(f"cannot write {flag} {label}: it is {theirs}, not {KINDS[kind]}; "
                           "symfall replaces a folder only with the same kind of output: name "
                           "a new folder")


def write_manifest(folder: Path, kind: str = "folder") -> Path:
    """List every folder and every file (with its SHA-256) under ``folder`` in
    ``folder/MANIFEST``, with the output's ``kind`` and the command that wrote it."""
    files, dirs = _walk(folder)
    obj = {"schema": MANIFEST_SCHEMA, "kind": kind,
           "command": current_command() or "symfall's Python API", "dirs": dirs,
           "files": {rel: file_sha256(folder / rel) for rel in files
                     if rel not in (MANIFEST, MARKER)}}
    path = folder / MANIFEST
    path.write_text(json.dumps(obj, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return path


class OutputFolder:
    """A folder output of ``kind`` (:data:`KINDS`) built in a staging folder and swapped in whole.

    >>> with OutputFolder("out", kind="c-export") as staging:          # doctest: +SKIP
    ...     (staging / "a.txt").write_text("…")
    ...     # leaving the block without an error: manifest written, folder swapped in

    The target is checked (:func:`check_output_folder`) when the object is made, and again just
    before the swap; on an error or Ctrl-C inside the block the staging folder is removed and the
    target is left as it was.  An OSError inside the block (a full disk) is reported as one line
    naming the output as the user gave it.  The staging folder gets the umask's mode.
    """

    def __init__(self, folder: str | os.PathLike, flag: str = "-o", kind: str = "folder",
                 parent: bool = True):
        if kind not in KINDS:
            raise ValueError(f"unknown kind of folder output {kind!r}")
        self.label, self.flag, self.kind = str(folder), flag, kind
        self.target = check_output_folder(folder, flag, kind, parent=parent)
        self.staging: Path | None = None

    def check_parent(self) -> None:
        """Refuse the folder now if it is new and its parent is not a directory (the check
        :func:`check_output_folder` makes unless told ``parent=False``)."""
        if not self.target.exists():
            check_parent(self.target, self.flag, self.label)

    #: The staging folders being built now (staging → its OutputFolder), so that a folder
    #: built inside another's staging (a report's C exports) is named by the user's output.
    _building: dict[Path, "OutputFolder"] = {}

    def _named(self) -> str:
        """``-o LABEL``, or the enclosing output's ``-o LABEL (models/c/x)`` inside its staging."""
        for staging, outer in self._building.items():
            if outer is not self and staging in self.target.parents:
                return f"{outer._named()} ({self.target.relative_to(staging).as_posix()})"
        return f"{self.flag} {self.label}"

    def _cannot(self, exc: OSError | SymfallError) -> SymfallError:
        why = exc.strerror or exc if isinstance(exc, OSError) else getattr(exc, "reason", exc)
        return SymfallError(f"cannot write {self._named()}: {why}")

    def __enter__(self) -> Path:
        check_parent(self.target, self.flag, self.label)
        try:
            self.staging = make_temp_dir(self.target.name, self.target.parent, hidden=True)
            os.chmod(self.staging, 0o777 & ~current_umask())
        except SymfallError as exc:
            raise self._cannot(exc) from None
        self._building[self.staging] = self
        own(self.staging)  # (what is built inside it is this output's)
        return self.staging

    def __exit__(self, exc_type, exc, tb) -> bool:
        staging, self.staging = self.staging, None
        if staging is None:
            return False
        self._building.pop(staging, None)
        disown(staging)
        if exc_type is not None:
            remove_temp_dir(staging)
            if isinstance(exc, OSError) and not isinstance(exc, (BrokenPipeError,)):
                raise self._cannot(exc) from None
            inside, root = getattr(exc, "path", None), Path(os.path.abspath(staging))
            if isinstance(exc, SymfallError) and inside is not None and root in inside.parents:
                where = inside.relative_to(root).as_posix()  # a file of the staging folder
                raise SymfallError(f"cannot write {self._named()} ({where}): "
                                   f"{exc.reason}") from None
            return False
        try:
            self.commit(staging)
        except OSError as err:
            remove_temp_dir(staging)
            raise self._cannot(err) from None
        except BaseException:
            remove_temp_dir(staging)
            raise
        return False

    def commit(self, staging: Path) -> None:
        """Write the manifest into ``staging`` and move it onto the target."""
        remove_file(staging / MARKER)
        write_manifest(staging, self.kind)
        check_output_folder(self.target, self.flag, self.kind)  # nothing changed meanwhile
        old = None
        if self.target.exists():
            old = self.target.with_name(temp_name(f"old-{self.target.name}", ""))
            os.replace(self.target, old)
            with contextlib.suppress(OSError):  # cleaned up later if this process is killed now
                (old / MARKER).write_text(f"{os.getpid()}\n", encoding="ascii")
        try:
            os.replace(staging, self.target)
        except OSError:
            if old is not None:
                remove_file(old / MARKER)
                os.replace(old, self.target)
            raise
        forget_live(staging)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
