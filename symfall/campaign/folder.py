r"""A campaign's folder: rows written one at a time, the table and report rebuilt, nothing lost.

The folder (``symfall campaign SPEC -o DIR``) grows as runs finish, so it is not swapped in whole
as a report is; it keeps the folder rule (:mod:`symfall.io`) with its own manifest,
``.symfall-manifest.json`` (schema ``symfall.manifest/1``, ``kind`` :data:`KIND`), listing every
file with its SHA-256:

* ``runs/KEY.json``: one run's record (its row and its model), written once, atomically
  (temporary name, fsync, rename), and then listed.  A record carries the SHA-256 of its own
  content, so one written just before a kill and not yet listed is recognised as symfall's.
* the products (``campaign.parquet``, ``campaign.csv``, ``campaign.md``, ``campaign.html``,
  ``figures/``, ``models/``): rebuilt at the end of every run of the command.  Their new hashes
  are first listed as *pending* beside the old ones, then each file is replaced atomically, then
  the manifest is written without the pending list: a kill at any moment leaves files the
  manifest vouches for.

A folder that holds anything else (a file the manifest does not list, a listed file edited
since, another symfall folder) is refused with one line, never written into.  Leftover temporary
files of a killed writer are removed.  One process writes a folder at a time (an exclusive lock
on the folder itself; a second campaign on it is refused).
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import re
from pathlib import Path
from typing import Mapping

from ..errors import SymfallError
from ..folders import MANIFEST
from ..io import TEMP_PREFIX, atomic_write_bytes, atomic_write_text, file_sha256
from .spec import SCHEMA

__all__ = ["KIND", "RUNS", "CampaignFolder", "record_bytes"]

#: The manifest's ``kind`` for a campaign folder.
KIND = SCHEMA
#: The sub-folder of the run records.
RUNS = "runs"
_MANIFEST_SCHEMA = "symfall.manifest/1"
_RECORD = re.compile(r"runs/([0-9a-f]{64})\.json")


def _digest(record: Mapping) -> str:
    body = {k: record[k] for k in ("key", "row", "model")}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def record_bytes(key: str, row: Mapping, model: Mapping | None) -> bytes:
    """A run's record file: schema, key, row, model and the SHA-256 of those (self-checking)."""
    record = {"schema": SCHEMA, "key": key, "row": dict(row), "model": model}
    record["sha256"] = _digest(record)
    return (json.dumps(record, indent=1, allow_nan=False) + "\n").encode("utf-8")


def _read_record(path: Path) -> dict | None:
    """The record in ``path`` if it is a whole, unchanged symfall record of its name, else None."""
    try:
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


class CampaignFolder:
    """The folder ``path`` of a campaign, opened (checked, locked) for writing; see the module."""

    def __init__(self, path: str | os.PathLike, flag: str = "-o"):
        self.label, self.flag = str(path), flag
        self.path = Path(os.path.abspath(path))
        self.files: dict[str, str] = {}
        self._lock_fd: int | None = None

    # ---- opening ------------------------------------------------------------------------
    def open(self) -> "CampaignFolder":
        """Adopt the folder (checked, locked) if it exists; a new one is made by the first
        write, so a command that fails or is stopped before its first row leaves nothing."""
        if self.path.exists() and not self.path.is_dir():
            raise SymfallError(f"cannot write {self.flag} {self.label}: it exists and is not a "
                               "directory")
        if not self.path.parent.is_dir():
            raise SymfallError(f"cannot write {self.flag} {self.label}: directory "
                               f"{self.path.parent} does not exist")
        cwd = Path.cwd().resolve()
        if self.path.exists() and self.path.resolve() in (cwd, *cwd.parents):
            raise SymfallError(f"{self.flag} {self.label} is the current directory or above it; "
                               "name a folder for the campaign")
        if self.path.exists():
            self._lock()
            try:
                self.files = self._check()
            except BaseException:
                self.close()
                raise
        return self

    def _ensure(self) -> None:
        """Make the folder (and ``runs/``) and lock it, before the first write into a new one."""
        if self._lock_fd is None:
            try:
                (self.path / RUNS).mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise SymfallError(f"cannot write {self.flag} {self.label}: "
                                   f"{exc.strerror or exc}") from None
            self._lock()
        else:
            (self.path / RUNS).mkdir(exist_ok=True)

    def _lock(self) -> None:
        fd = os.open(self.path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EACCES):
                raise SymfallError(f"{self.flag} {self.label} is being written by another "
                                   "symfall campaign; wait for it, or name another folder") \
                    from None
            raise
        self._lock_fd = fd

    def close(self) -> None:
        """Release the lock."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> "CampaignFolder":
        return self.open()

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def _manifest(self) -> tuple[dict, dict] | None:
        """(files, pending) of the folder's manifest; None without one."""
        path = self.path / MANIFEST
        if not path.is_file() or path.is_symlink():
            return None
        try:
            obj = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError):
            return None
        ok = isinstance(obj, dict) and obj.get("schema") == _MANIFEST_SCHEMA
        files, pending = (obj.get("files"), obj.get("pending", {})) if ok else (None, None)
        if not (isinstance(files, dict) and isinstance(pending, dict)):
            return None
        if obj.get("kind") != KIND:
            raise SymfallError(f"{self.flag} {self.label} is a symfall folder of another kind (a "
                               "report, models, C); name a new or empty folder for the campaign")
        return files, pending

    def _entries(self) -> list[str]:
        out = []
        for dirpath, dirnames, filenames in os.walk(self.path, followlinks=False):
            rel = os.path.relpath(dirpath, self.path)
            filenames += [d for d in dirnames if os.path.islink(os.path.join(dirpath, d))]
            out += [os.path.normpath(os.path.join(rel, n)) for n in filenames]
        return sorted(out)

    def _check(self) -> dict[str, str]:
        """The files the folder may hold, with their hashes; refuses anything else."""
        manifest = self._manifest()
        entries = [e for e in self._entries() if e != MANIFEST]
        if manifest is None and entries:
            raise SymfallError(f"{self.flag} {self.label} holds other files: {entries[0]} (the "
                               f"folder has no symfall campaign manifest {MANIFEST}); name a "
                               "new or empty folder")
        files, pending = manifest or ({}, {})
        kept: dict[str, str] = {}
        for rel in entries:
            full = self.path / rel
            if Path(rel).name.startswith("." + TEMP_PREFIX) and rel.endswith(".tmp") \
                    and full.is_file():
                full.unlink()  # what a killed writer left (the lock says none is writing)
                continue
            kept[rel] = self._vouched(rel, full, files, pending)
        return kept

    def _vouched(self, rel: str, full: Path, files: Mapping, pending: Mapping) -> str:
        """The hash of a file the manifest (or its own record) vouches for; else refused."""
        if full.is_symlink() or not full.is_file():
            raise SymfallError(f"{self.flag} {self.label} holds {rel}, which symfall did not "
                               "write; name a new or empty folder")
        sha = file_sha256(full)
        if sha in (files.get(rel), pending.get(rel)):
            return sha
        if rel not in files and _RECORD.fullmatch(rel) and _read_record(full) is not None:
            return sha  # a record written just before a kill, not yet listed
        why = "changed since symfall wrote it" if rel in files else "not written by symfall"
        raise SymfallError(f"{self.flag} {self.label} holds {rel} ({why}); symfall writes only "
                           "into a campaign folder it wrote, unchanged: name a new folder")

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
        """Write one run's record atomically, then list it."""
        rel = f"{RUNS}/{key}.json"
        data = record_bytes(key, row, model)
        self._ensure()
        atomic_write_bytes(self.path / rel, data)
        self.files[rel] = hashlib.sha256(data).hexdigest()
        self._write_manifest()

    # ---- products -----------------------------------------------------------------------
    def write_products(self, products: Mapping[str, bytes], prefixes: tuple[str, ...]) -> None:
        """Replace the products: ``products`` (relative path → bytes) written, and the files
        under ``prefixes`` that are no longer products removed (the module's two steps)."""
        new = {rel: hashlib.sha256(data).hexdigest() for rel, data in products.items()}
        stale = [rel for rel in self.files if rel.startswith(prefixes) and rel not in products
                 and not _RECORD.fullmatch(rel)]
        self._ensure()
        self._write_manifest(pending=new)
        for rel, data in products.items():
            target = self.path / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            if self.files.get(rel) != new[rel]:
                atomic_write_bytes(target, data)
        for rel in stale:
            (self.path / rel).unlink(missing_ok=True)
            del self.files[rel]
        self.files.update(new)
        self._write_manifest()
        self._remove_empty_dirs()

    def _remove_empty_dirs(self) -> None:
        for dirpath, dirnames, filenames in os.walk(self.path, topdown=False):
            p = Path(dirpath)
            if p != self.path and p.name != RUNS and not any(p.iterdir()):
                p.rmdir()

    def _write_manifest(self, pending: Mapping[str, str] | None = None) -> None:
        obj = {"schema": _MANIFEST_SCHEMA, "kind": KIND, "files": dict(sorted(self.files.items()))}
        if pending:
            obj["pending"] = dict(sorted(pending.items()))
        atomic_write_text(self.path / MANIFEST, json.dumps(obj, indent=1) + "\n")
