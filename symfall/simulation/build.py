r"""Compile C sources once into a cached shared library (the kernel of :mod:`symfall.simulation.kernel`,
the benchmark's plain loop).

Build and cache.  The library is compiled with ``$CC`` (default ``cc``) at ``-O3`` into the user's
cache directory (``$XDG_CACHE_HOME/symfall`` or ``~/.cache/symfall``).  A cache entry is two files:

* the library ``lib<tag>-<key>-<sha16>.so``, where ``<key>`` (24 hex digits) is the SHA-256 of its
  sources, compiler command and flags, and ``<sha16>`` the first 16 hex digits of the SHA-256 of
  the library's own bytes (content-addressed: a name always stands for the same bytes);
* its record ``lib<tag>-<key>.json``: ``{"schema": "symfall.kernel-cache/1", "so": <the
  library's file name>, "sha256": <full SHA-256 of its bytes>, "cc": [...], "flags": [...]}``.

The compiler runs in a temporary folder ``symfall-tmp-build-*`` of :func:`tempfile.gettempdir`
(:func:`symfall.io.make_temp_dir`: stale ones a killed run left are removed then); the library,
then its record, are written atomically (:func:`symfall.io.atomic_write_bytes`), so a record only
ever describes a complete library and concurrent processes never see a half-written file.  The
files get mode ``0o666 & ~umask``.  Before loading, the record must parse, name this entry's
library, match the compiler and flags, and the library's SHA-256 must equal the recorded one;
otherwise (a truncated or damaged library, a bad or foreign record, a library more than a minute
old without its record) the entry is rebuilt, with one warning ``cached kernel … is corrupt (…);
rebuilt``, and never loaded.  When no compiler works (``$CC`` missing, failing or not a parsable
command), :class:`CompilerUnavailable` is raised (the simulator then falls back to the
``casadi`` backend with a warning).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import SymfallError
from ..io import atomic_write_bytes, make_temp_dir, remove_temp_dir

__all__ = ["CompilerUnavailable", "CFLAGS", "compiler_command", "cache_dir", "BuildInfo",
           "compile_shared"]

#: Flags of the ctypes library.  ISO C (no FP contraction), as the standalone export.
CFLAGS: tuple[str, ...] = ("-std=c99", "-O3", "-ffp-contract=off", "-fno-math-errno", "-fPIC",
                           "-shared", "-pthread", "-DSYMFALL_THREADS")

_CACHE_SCHEMA = "symfall.kernel-cache/1"
#: A library younger than this without its record may be a concurrent writer's (record next).
_ORPHAN_GRACE_S = 60.0


class CompilerUnavailable(RuntimeError):
    """No working C compiler (``$CC`` or ``cc``) could build the kernel."""


def compiler_command() -> list[str]:
    """``$CC`` split as a shell would (default ``cc``).

    Raises :class:`CompilerUnavailable` when ``$CC`` is not a parsable command (an unterminated
    quote) or names no program (``""``).
    """
    cc = os.environ.get("CC", "").strip() or "cc"
    try:
        cmd = shlex.split(cc)
    except ValueError as exc:
        raise CompilerUnavailable(f"$CC={cc!r} is not a valid command ({exc})") from None
    if not cmd or not cmd[0]:
        raise CompilerUnavailable(f"$CC={cc!r} names no command")
    return cmd


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/symfall``, or ``~/.cache/symfall`` when XDG_CACHE_HOME is unset."""
    base = os.environ.get("XDG_CACHE_HOME", "").strip()
    root = Path(base) if base else Path.home() / ".cache"
    return root / "symfall"


@dataclass(frozen=True)
class BuildInfo:
    """How a library was obtained: ``path``, ``compiled`` (False: loaded from the cache),
    ``seconds`` (wall time of compile-or-find plus load, s)."""

    path: str
    compiled: bool
    seconds: float


def _sha256(data: bytes) -> str:
    """The SHA-256 of ``data``, 64 hex digits."""
    return hashlib.sha256(data).hexdigest()


# --------------------------------------------------------------------------------------------
# Checking a cache entry
# --------------------------------------------------------------------------------------------
def _missing_record(directory: Path, stem: str, record_path: Path) -> tuple[None, str | None]:
    """``(None, reason)`` when a library of entry ``stem`` is older than the grace without its
    record; ``(None, None)`` when there is none (not built yet, or a writer's, record next)."""
    orphans = []
    for lib in directory.glob(f"{stem}-*.so"):
        try:
            if time.time() - lib.stat().st_mtime > _ORPHAN_GRACE_S:
                orphans.append(lib)
        except OSError:
            continue
    if orphans:
        return None, f"{orphans[0].name} has no record {record_path.name}"
    return None, None


def _record_problem(record, stem: str, cc: list[str], flags: tuple[str, ...]) -> str | None:
    """Why a parsed record does not describe entry ``stem`` for ``cc`` and ``flags`` (None: it
    does)."""
    if not isinstance(record, dict):
        return "its record is not a JSON object"
    name, digest = record.get("so"), record.get("sha256")
    if (not isinstance(name, str) or not isinstance(digest, str)
            or not re.fullmatch(re.escape(stem) + r"-[0-9a-f]{16}\.so", name)
            or not re.fullmatch(r"[0-9a-f]{64}", digest) or not name.endswith(f"-{digest[:16]}.so")):
        return "its record does not describe this entry's library"
    if record.get("cc") != list(cc) or record.get("flags") != list(flags):
        return (f"its record is for another compiler or flags: {record.get('cc')!r} "
                f"{record.get('flags')!r}")
    return None


def _check_library(directory: Path, name: str, digest: str) -> tuple[Path | None, str | None]:
    """``(library, None)`` when ``name``'s bytes have the SHA-256 ``digest``, else
    ``(None, reason)``."""
    lib = directory / name
    try:
        data = lib.read_bytes()
    except FileNotFoundError:
        return None, f"{name} is missing"
    except OSError as exc:
        return None, f"{name} is unreadable: {exc.strerror or exc}"
    if _sha256(data) != digest:
        return None, f"{name} has {len(data)} bytes whose SHA-256 differs from the recorded one"
    return lib, None


def _check_entry(directory: Path, stem: str, cc: list[str], flags: tuple[str, ...]
                 ) -> tuple[Path | None, str | None]:
    """``(library, None)`` for a good cache entry ``stem``; ``(None, reason)`` for a bad one;
    ``(None, None)`` for none (not built yet, or a concurrent writer's library not yet
    recorded)."""
    record_path = directory / f"{stem}.json"
    try:
        text = record_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return _missing_record(directory, stem, record_path)
    except (OSError, UnicodeDecodeError) as exc:
        return None, f"unreadable record: {getattr(exc, 'strerror', None) or exc}"
    try:
        record = json.loads(text)
    except ValueError:
        return None, "its record is not valid JSON"
    problem = _record_problem(record, stem, cc, flags)
    if problem is not None:
        return None, problem
    return _check_library(directory, record["so"], record["sha256"])


# --------------------------------------------------------------------------------------------
# Building an entry
# --------------------------------------------------------------------------------------------
def _entry_stem(sources: dict[str, str], main: str, tag: str, cc: list[str],
                flags: tuple[str, ...]) -> str:
    """``lib<tag>-<key>``: key = 24 hex digits of the SHA-256 of compiler, flags and sources."""
    digest = hashlib.sha256()
    for part in (*cc, *flags, main):
        digest.update(part.encode() + b"\0")
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + sources[name].encode() + b"\0")
    return f"lib{tag}-{digest.hexdigest()[:24]}"


def _compile(sources: dict[str, str], main: str, cc: list[str], flags: tuple[str, ...]) -> bytes:
    """The library's bytes, compiled in a temporary build folder (CompilerUnavailable if not)."""
    build = make_temp_dir("build")  # (stale ones removed; symfall.io)
    try:
        for name, text in sources.items():
            Path(build, name).write_text(text, encoding="utf-8")
        out = "out.so"
        # relative names in the build folder: the library's bytes do not depend on its path
        cmd = [*cc, *flags, "-o", out, main, "-lm"]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=build)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise CompilerUnavailable(f"{cc[0]} failed: {exc}") from None
        if proc.returncode != 0 or not Path(build, out).exists():
            first = (proc.stderr.strip().splitlines() or ["no output"])[0]
            raise CompilerUnavailable(f"{cc[0]} failed (status {proc.returncode}): {first}")
        return Path(build, out).read_bytes()
    finally:
        remove_temp_dir(build)


def _write_entry(directory: Path, stem: str, data: bytes, cc: list[str],
                 flags: tuple[str, ...]) -> Path:
    """Write the library, then its record, atomically; the library's path."""
    sha = _sha256(data)
    path = directory / f"{stem}-{sha[:16]}.so"
    record = {"schema": _CACHE_SCHEMA, "so": path.name, "sha256": sha, "cc": list(cc),
              "flags": list(flags)}
    try:
        atomic_write_bytes(path, data)  # the library first: a record only describes a whole one
        atomic_write_bytes(directory / f"{stem}.json",
                           (json.dumps(record, indent=1) + "\n").encode("utf-8"))
    except (OSError, SymfallError) as exc:
        raise CompilerUnavailable(f"cannot write the kernel cache {directory}: "
                                  f"{getattr(exc, 'strerror', None) or exc}") from None
    return path


def _remove_unrecorded(directory: Path, stem: str, path: Path) -> None:
    """Remove the libraries of entry ``stem`` other than ``path`` older than the grace."""
    for other in directory.glob(f"{stem}-*.so"):  # unrecorded libraries of this entry
        try:
            if other != path and time.time() - other.stat().st_mtime > _ORPHAN_GRACE_S:
                other.unlink()
        except OSError:
            pass


def compile_shared(sources: dict[str, str], main: str, tag: str,
                   flags: tuple[str, ...] = CFLAGS) -> tuple[Path, bool]:
    """Compile ``sources[main]`` (with the other files beside it) to a cached shared library.

    Returns ``(path, compiled)``.  The cache entry (module doc) is keyed by the SHA-256 of the
    sources, the compiler command and the flags; a good entry is returned without compiling, a
    bad one is rebuilt with one warning.  Raises :class:`CompilerUnavailable` when the compiler
    is missing or fails, or the cache cannot be written.
    """
    cc = compiler_command()
    directory = cache_dir()
    stem = _entry_stem(sources, main, tag, cc, flags)
    found, bad = _check_entry(directory, stem, cc, flags)
    if found is not None:
        return found, False
    if shutil.which(cc[0]) is None:
        raise CompilerUnavailable(f"C compiler {cc[0]!r} not found ($CC)")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CompilerUnavailable(f"cannot create the cache directory {directory}: {exc}") from None
    data = _compile(sources, main, cc, flags)
    path = _write_entry(directory, stem, data, cc, flags)
    _remove_unrecorded(directory, stem, path)
    if bad is not None:
        import warnings

        warnings.warn(f"cached kernel {directory / stem}.* is corrupt ({bad}); rebuilt",
                      stacklevel=2)
    return path, True
