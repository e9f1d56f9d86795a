r"""A campaign's folder: rows written one at a time, the table and report rebuilt, nothing lost.

The folder (``symfall campaign SPEC -o DIR``) grows as runs finish, so it is not swapped in whole
as a report is; it keeps the folder rule (:mod:`symfall.folders`) with its own manifest,
``.symfall-manifest.json`` (schema ``symfall.manifest/1``, ``kind`` :data:`KIND`), listing every
folder symfall made in it and every file with its SHA-256:

* ``runs/KEY.json``: one run's record (its row and its model), written once, atomically
  (temporary name, fsync, rename), and then listed.  A record carries the SHA-256 of its own
  content, so one written just before a kill and not yet listed is recognised as symfall's.
* the products (``campaign.parquet``, ``campaign.csv``, ``campaign.md``, ``campaign.html``,
  ``figures/``, ``models/``): rebuilt at the end of every run of the command.  Their new hashes
  (and any new folder) are first listed as *pending* beside the old ones, then each file is
  replaced atomically, then the manifest is written without the pending list: a kill at any
  moment leaves files the manifest vouches for.

The write sequence of a new folder puts the manifest first: the folder is made, locked, its
manifest written (listing ``runs/``), ``runs/`` made, and only then the first record.  A folder
is listed before it is made and made before anything is written into it; it is removed (when
symfall made it and it is empty) before it is delisted.  Every step is a kill point
(:func:`symfall.ownership.kill_point`), and a kill at any of them leaves a folder the next
command resumes: an empty folder, one whose manifest lists a folder or file not there yet, a
sealed temporary (:func:`symfall.ownership.is_temporary`, removed), a record not yet listed
(vouched for by its own hash), or (from a symfall that wrote the first record before the
manifest) a folder holding only valid records of the spec's runs, which is adopted.

A folder that holds anything else (a file or a folder the manifest does not list, empty or not;
a listed file edited since; a file that merely looks like a temporary; another symfall folder)
is refused with one line, never written into, and nothing in it is removed.  One process writes
a folder at a time (an exclusive lock on the folder itself; a second campaign on it is refused).
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import math
import os
import re
import time
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..errors import SymfallError
from ..io import atomic_write_bytes, atomic_write_text, check_not_package
from ..inputs import file_sha256
from ..ownership import (MANIFEST, MANIFEST_SCHEMA, describe_kind, disown, enclosing_folder,
                         is_temporary, kill_point, own)
from .rows import COLUMNS_DIGEST
from .spec import SCHEMA

__all__ = ["KIND", "RUNS", "CampaignFolder", "record_bytes", "plain_row"]

#: The manifest's ``kind`` for a campaign folder.
KIND = SCHEMA
#: The sub-folder of the run records.
RUNS = "runs"
_RECORD = re.compile(r"runs/([0-9a-f]{64})\.json")
_RECORD_BYTES = 256 << 20  # a larger file is not a record
#: Seconds a held lock is waited for before the folder is refused (see CampaignFolder._lock).
LOCK_WAIT_S = 2.0


def _digest(record: Mapping) -> str:
    body = {k: record[k] for k in ("key", "row", "model")}
    if "columns" in record:  # (records before the columns' digest existed have none)
        body["columns"] = record["columns"]
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _plain(value: Any):
    """``value`` as JSON holds it: a NaN or infinite float as None (an empty cell), a numpy
    scalar as its Python value, containers item by item, anything else as its text."""
    tolist = getattr(value, "tolist", None)  # (a numpy scalar or array)
    if callable(tolist) and not isinstance(value, (str, bytes, bool, int, float)):
        value = tolist()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (str, bool, int)):
        return value
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return str(value)


def plain_row(row: Mapping) -> dict:
    """A run's row as its record holds it: every value JSON's own (:func:`_plain`: a NaN or
    infinite statistic is an empty cell, as the table shows it)."""
    return {str(k): _plain(v) for k, v in row.items()}


def record_bytes(key: str, row: Mapping, model: Mapping | None) -> bytes:
    """A run's record file: schema, key, row (:func:`plain_row`), model, the columns' digest
    (:data:`~symfall.campaign.rows.COLUMNS_DIGEST`) and the SHA-256 of those (self-checking).
    Raises ValueError or TypeError for a model JSON cannot hold."""
    record = {"schema": SCHEMA, "key": key, "row": plain_row(row), "model": model,
              "columns": COLUMNS_DIGEST}
    record["sha256"] = _digest(record)
    return (json.dumps(record, indent=1, allow_nan=False) + "\n").encode("utf-8")


def _read_record(path: Path) -> dict | None:
    """The record in ``path`` if it is a whole, unchanged symfall record of its name, else None."""
    try:
        if path.stat().st_size > _RECORD_BYTES:
            return None
        record = json.loads(path.read_bytes())
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(record, dict) or record.get("schema") != SCHEMA or \
            record.get("key") != path.stem or not isinstance(record.get("row"), dict):
        return None
    try:
        return record if record.get("sha256") == _digest(record) else None
    except (KeyError, TypeError, ValueError):
        return None


def _parents(rel: str) -> list[str]:
    """The folders of a relative path, outermost first (``a/b/c.png``: ``a``, ``a/b``)."""
    parts = Path(rel).parts[:-1]
    return ["/".join(parts[:i]) for i in range(1, len(parts) + 1)]


def _walk(root: Path, flag: str, label: str) -> tuple[list[str], list[str]]:
    """(every entry that is not a folder, every folder) under ``root``, relative and sorted; a
    link to a folder is an entry, not walked into."""
    files, dirs = [], []

    def refuse(exc: OSError):
        raise SymfallError(f"{flag} {label}: cannot read {exc.filename}: "
                           f"{exc.strerror or exc}; symfall writes only into a folder it can "
                           "check whole")

    for dirpath, dirnames, filenames in os.walk(root, onerror=refuse, followlinks=False):
        rel = os.path.relpath(dirpath, root)
        for name in list(dirnames):
            if os.path.islink(os.path.join(dirpath, name)):
                filenames.append(name)
                dirnames.remove(name)
        dirs += [os.path.normpath(os.path.join(rel, n)) for n in dirnames]
        files += [os.path.normpath(os.path.join(rel, n)) for n in filenames]
    return sorted(files), sorted(dirs)


class CampaignFolder:
    """The folder ``path`` of a campaign, opened (checked, locked) for writing; see the module.

    ``keys``: the spec's run keys (a folder without a manifest is adopted only when it holds
    nothing but valid records of these runs; None: of any run); ``write=False`` (a dry run)
    removes nothing, not even a killed writer's temporaries.
    """

    def __init__(self, path: str | os.PathLike, flag: str = "-o",
                 keys: Iterable[str] | None = None, write: bool = True):
        self.label, self.flag = str(path), flag
        self.path = Path(os.path.abspath(path))
        self.keys = None if keys is None else frozenset(keys)
        self.write = write
        self.files: dict[str, str] = {}
        self.dirs: set[str] = set()
        self._manifested = False
        self._lock_fd: int | None = None

    # ---- opening ------------------------------------------------------------------------
    def open(self) -> "CampaignFolder":
        """Adopt the folder (checked, locked) if it exists; a new one is made by the first
        write, so a command that fails or is stopped before its first row leaves nothing.
        Whatever would refuse a write (the package, another command's folder, permissions) is
        refused here, before any run."""
        where = f"{self.flag} {self.label}"
        try:
            os.stat(self.path)
        except FileNotFoundError:
            if self.path.is_symlink():  # (a dangling link: the folder would be made elsewhere)
                raise SymfallError(f"cannot write {where}: it is a symbolic link to "
                                   f"{os.readlink(self.path)}, which does not exist; name a "
                                   "folder") from None
        except OSError as exc:  # (a loop of links, a path through a file)
            raise SymfallError(f"cannot write {where}: {exc.strerror or exc}") from None
        if self.path.exists() and not self.path.is_dir():
            raise SymfallError(f"cannot write {where}: it exists and is not a directory")
        if not self.path.parent.is_dir():
            raise SymfallError(f"cannot write {where}: directory {self.path.parent} does not "
                               "exist")
        check_not_package(self.path, where)
        found = enclosing_folder(self.path)
        if found is not None:
            raise SymfallError(f"cannot write {where}: it is inside {found[0]}, "
                               f"{describe_kind(found[1])}; name a folder outside it")
        cwd = Path.cwd().resolve()
        if self.path.exists() and self.path.resolve() in (cwd, *cwd.parents):
            raise SymfallError(f"{where} is the current directory or above it; name a folder "
                               "for the campaign")
        writable = self.path if self.path.exists() else self.path.parent
        if not os.access(writable, os.W_OK | os.X_OK):
            raise SymfallError(f"cannot write {where}: permission denied ({writable})")
        if self.path.exists():
            self._lock()
            try:
                self.files = self._check()
            except BaseException:
                self.close()
                raise
        return self

    def _ensure(self) -> None:
        """Before the first write: the folder made and locked, its manifest written (the
        manifest first), ``runs/`` made."""
        if self._lock_fd is None:
            try:
                self.path.mkdir(exist_ok=True)
            except OSError as exc:
                raise SymfallError(f"cannot write {self.flag} {self.label}: "
                                   f"{exc.strerror or exc}") from None
            kill_point("campaign folder made")
            self._lock()
        if not self._manifested:
            self.dirs.add(RUNS)
            self._write_manifest()
        self._make_dir(RUNS)

    def _make_dir(self, rel: str) -> None:
        """Folder ``rel``: listed in the manifest, then made."""
        if rel not in self.dirs:
            self.dirs.add(rel)
            self._write_manifest()
        target = self.path / rel
        if not target.is_dir():
            try:
                target.mkdir()
            except OSError as exc:
                raise SymfallError(f"cannot write {self.flag} {self.label} ({rel}/): "
                                   f"{exc.strerror or exc}") from None
            kill_point(f"campaign {rel}/ made")

    def _lock(self) -> None:
        """The folder's exclusive lock (``flock``), waited for up to :data:`LOCK_WAIT_S`: a
        process another thread of this one is starting holds a copy of every descriptor for
        an instant (between its fork and its exec), and with it the lock just released; a
        campaign that is writing the folder holds it for good, and is refused."""
        fd = os.open(self.path, os.O_RDONLY)
        deadline = time.monotonic() + LOCK_WAIT_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as exc:
                if exc.errno in (errno.EWOULDBLOCK, errno.EACCES) and \
                        time.monotonic() < deadline:
                    time.sleep(0.05)
                    continue
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EACCES):
                    raise SymfallError(f"{self.flag} {self.label} is being written by another "
                                       "symfall campaign; wait for it, or name another "
                                       "folder") from None
                raise
        self._lock_fd = fd
        own(self.path)

    def close(self) -> None:
        """Release the lock."""
        if self._lock_fd is not None:
            disown(self.path)
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> "CampaignFolder":
        return self.open()

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def _manifest(self) -> tuple[dict, dict, set | None] | None:
        """(files, pending, folders or None where not recorded) of the folder's manifest; None
        without a valid one."""
        path = self.path / MANIFEST
        if not path.is_file() or path.is_symlink():
            return None
        try:
            obj = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError):
            return None
        ok = isinstance(obj, dict) and obj.get("schema") == MANIFEST_SCHEMA
        files, pending = (obj.get("files"), obj.get("pending", {})) if ok else (None, None)
        dirs = obj.get("dirs") if ok else None
        if not (isinstance(files, dict) and isinstance(pending, dict)) or \
                not (dirs is None or isinstance(dirs, list)):
            return None
        if obj.get("kind") != KIND:
            raise SymfallError(f"{self.flag} {self.label} is a symfall folder of another kind "
                               f"({describe_kind(obj.get('kind'))}); name a new or empty folder "
                               "for the campaign")
        return files, pending, None if dirs is None else {d for d in dirs if isinstance(d, str)}

    def _check(self) -> dict[str, str]:
        """The files the folder may hold, with their hashes; refuses anything else (module)."""
        manifest = self._manifest()
        self._manifested = manifest is not None
        on_disk, folders = _walk(self.path, self.flag, self.label)
        entries = [e for e in on_disk if e != MANIFEST]
        files, pending, dirs = manifest or ({}, {}, {RUNS})
        if dirs is None:  # a manifest from before folders were listed
            dirs = {RUNS, *(d for rel in (*files, *pending) for d in _parents(rel))}
        for rel in folders:
            if rel not in dirs:
                raise self._foreign(f"{rel}/", "a folder symfall did not write", manifest)
        self.dirs = {d for d in dirs if d in folders}
        kept: dict[str, str] = {}
        for rel in entries:
            full = self.path / rel
            if is_temporary(full.name) and full.is_file() and not full.is_symlink():
                if self.write:
                    full.unlink()  # what a killed writer left (the lock says none is writing)
                continue
            kept[rel] = self._vouched(rel, full, files, pending, manifest)
        return kept

    def _foreign(self, rel: str, why: str, manifest) -> SymfallError:
        if manifest is None:
            return SymfallError(f"{self.flag} {self.label} holds other files: {rel} (the folder "
                                f"has no symfall campaign manifest {MANIFEST}); name a new or "
                                "empty folder")
        return SymfallError(f"{self.flag} {self.label} holds {rel} ({why}); symfall writes "
                            "only into a campaign folder it wrote, unchanged, and removes "
                            "nothing of yours: name a new folder")

    def _vouched(self, rel: str, full: Path, files: Mapping, pending: Mapping, manifest) -> str:
        """The hash of a file the manifest (or its own record) vouches for; else refused."""
        if full.is_symlink() or not full.is_file():
            raise self._foreign(rel, "not a file symfall wrote", manifest)
        sha = file_sha256(full)
        if sha in (files.get(rel), pending.get(rel)):
            return sha
        m = _RECORD.fullmatch(rel)
        if rel not in files and m and _read_record(full) is not None and \
                (manifest is not None or self.keys is None or m.group(1) in self.keys):
            return sha  # a record written just before a kill, not yet listed
        why = "changed since symfall wrote it" if rel in files else "not written by symfall"
        raise self._foreign(rel, why, manifest)

    # ---- records ------------------------------------------------------------------------
    def records(self) -> dict[str, dict]:
        """key → record of every run record in the folder (checked when the folder opened)."""
        out = {}
        for rel in self.files:
            m = _RECORD.fullmatch(rel)
            if m:
                record = _read_record(self.path / rel)
                if record is None:
                    raise SymfallError(f"{self.label}/{rel} is not a whole campaign record")
                out[m.group(1)] = record
        return out

    def write_record(self, key: str, row: Mapping, model: Mapping | None) -> None:
        """Write one run's record atomically, then list it (:func:`record_bytes` may raise
        ValueError or TypeError for a model JSON cannot hold: nothing is written then)."""
        rel = f"{RUNS}/{key}.json"
        data = record_bytes(key, row, model)
        self._ensure()
        atomic_write_bytes(self.path / rel, data)
        self.files[rel] = hashlib.sha256(data).hexdigest()
        self._write_manifest()

    # ---- products -----------------------------------------------------------------------
    def write_products(self, products: Mapping[str, bytes], prefixes: tuple[str, ...]) -> None:
        """Replace the products: ``products`` (relative path → bytes) written, and the files
        under ``prefixes`` that are no longer products removed (the module's steps)."""
        new = {rel: hashlib.sha256(data).hexdigest() for rel, data in products.items()}
        stale = [rel for rel in self.files if rel.startswith(prefixes) and rel not in products
                 and not _RECORD.fullmatch(rel)]
        self._ensure()
        self.dirs.update(d for rel in products for d in _parents(rel))
        self._write_manifest(pending=new)
        for rel, data in products.items():
            for folder in _parents(rel):
                self._make_dir(folder)
            if self.files.get(rel) != new[rel]:
                atomic_write_bytes(self.path / rel, data)
        for rel in stale:
            (self.path / rel).unlink(missing_ok=True)
            kill_point(f"campaign {rel} removed")
            del self.files[rel]
        self.files.update(new)
        self._write_manifest()
        self._remove_empty_dirs()

    def _remove_empty_dirs(self) -> None:
        """Remove the folders symfall made that are empty now (``runs/`` stays), then delist
        them; a folder of the user's is never touched (none is in the folder: it was refused)."""
        gone = False
        for rel in sorted(self.dirs - {RUNS}, key=lambda d: -d.count("/")):
            p = self.path / rel
            try:
                p.rmdir()  # (only an empty folder goes)
            except OSError:
                continue
            kill_point(f"campaign {rel}/ removed")
            self.dirs.discard(rel)
            gone = True
        if gone:
            self._write_manifest()

    def _write_manifest(self, pending: Mapping[str, str] | None = None) -> None:
        obj = {"schema": MANIFEST_SCHEMA, "kind": KIND, "dirs": sorted(self.dirs),
               "files": dict(sorted(self.files.items()))}
        if pending:
            obj["pending"] = dict(sorted(pending.items()))
        atomic_write_text(self.path / MANIFEST, json.dumps(obj, indent=1) + "\n")
        self._manifested = True
