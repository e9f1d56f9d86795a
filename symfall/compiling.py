r"""Compile C sources once into a cached shared library (the kernel of :mod:`symfall.simulation.kernel`,
the chain's forward–backward of :mod:`symfall.series.label_hmm`, the benchmark's plain loop).

Build and cache.  The library is compiled with ``$CC`` (default ``cc``) at ``-O3`` into the user's
cache directory (``$XDG_CACHE_HOME/symfall`` or ``~/.cache/symfall``).  A cache entry is two files:

* the library ``lib<tag>-<key>-<sha16>.so``, where ``<key>`` (24 hex digits) is the SHA-256 of its
  sources, compiler command and flags, and ``<sha16>`` the first 16 hex digits of the SHA-256 of
  the library's own bytes (content-addressed: a name always stands for the same bytes);
* its record ``lib<tag>-<key>.json``: ``{"schema": "symfall.kernel-cache/1", "so": <the
  library's file name>, "sha256": <full SHA-256 of its bytes>, "cc": [...], "flags": [...]}``.

The compiler runs in a temporary folder ``symfall-tmp-build-*`` of :func:`tempfile.gettempdir`
(:func:`symfall.temporaries.make_temp_dir`: stale ones a killed run left are removed then); the library,
then its record, are written atomically (:func:`symfall.io.atomic_write_bytes`), so a record only
ever describes a complete library and concurrent processes never see a half-written file.  The
files get mode ``0o666 & ~umask``.  Before loading, the record must parse, name this entry's
library, match the compiler and flags, and the library's SHA-256 must equal the recorded one;
otherwise (a truncated or damaged library, a bad or foreign record, a library more than a minute
old without its record) the entry is rebuilt, with one warning ``cached kernel … is corrupt (…);
rebuilt``, and never loaded.  Only regular files are read, and only so much of them
(``lstat`` first, ``O_NOFOLLOW | O_NONBLOCK``, at most :data:`RECORD_LIMIT` /
:data:`LIBRARY_LIMIT` bytes): a FIFO, device, socket, symbolic link or folder in an entry's place
is removed (a folder that is not empty is moved aside, ``NAME.moved-aside-*``) and the entry
rebuilt, with the same one warning naming the entry.  When the cache cannot be written (a full
disk, a read-only or unusable cache folder) the kernel compiled in the temporary build folder is
used for this run only, with one warning saying why; the next run tries the cache again.

:class:`CompilerUnavailable` is raised when the kernel cannot be had at all: no working compiler
(``$CC`` missing, failing or not a parsable command: :attr:`CompilerUnavailable.compiler`), or no
temporary folder to build in, or a library that does not load; the simulator then falls back to
the ``casadi`` backend with a warning that says which (:attr:`CompilerUnavailable.summary`).
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import re
import shlex
import shutil
import stat
import subprocess
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

from .errors import SymfallError
from .io import atomic_write_bytes
from .temporaries import make_temp_dir, remove_temp_dir

__all__ = ["CompilerUnavailable", "CFLAGS", "RECORD_LIMIT", "LIBRARY_LIMIT", "compiler_command",
           "cache_dir", "BuildInfo", "compile_shared"]

#: Flags of the ctypes library.  ISO C (no FP contraction), as the standalone export.
CFLAGS: tuple[str, ...] = ("-std=c99", "-O3", "-ffp-contract=off", "-fno-math-errno", "-fPIC",
                           "-shared", "-pthread", "-DSYMFALL_THREADS")

_CACHE_SCHEMA = "symfall.kernel-cache/1"
#: A library younger than this without its record may be a concurrent writer's (record next).
_ORPHAN_GRACE_S = 60.0
#: The most bytes read of a cache record (a record is a few hundred bytes).
RECORD_LIMIT = 1 << 16
#: The most bytes read of a cached library (the kernel is about 100 kB).
LIBRARY_LIMIT = 64 << 20


class CompilerUnavailable(RuntimeError):
    """The kernel cannot be built or loaded.

    ``compiler`` is True when the C compiler itself is missing or fails (``$CC`` or ``cc``), False
    when something else stands in the way (no temporary folder to build in, a library that does
    not load); :attr:`summary` is the reason as a fallback warning gives it.
    """

    def __init__(self, message: str, compiler: bool = True):
        super().__init__(message)
        self.compiler = compiler

    @property
    def summary(self) -> str:
        """``no working C compiler (…)`` when the compiler fails, else the reason itself."""
        return f"no working C compiler ({self})" if self.compiler else str(self)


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
# Reading a cache entry: regular files only, bounded
# --------------------------------------------------------------------------------------------
class _BadEntry(Exception):
    """A cache entry's file is not what symfall writes there (the message says what it is)."""


_TYPES = ((stat.S_ISDIR, "a folder"), (stat.S_ISLNK, "a symbolic link"), (stat.S_ISFIFO, "a FIFO"),
          (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"))


def _what(mode: int) -> str:
    return next((name for test, name in _TYPES if test(mode)), "not a regular file")


def _read_regular(path: Path, limit: int) -> bytes | None:
    """The bytes of the regular file ``path`` (None when nothing is there).

    Never follows a link, never blocks on a FIFO, never reads more than ``limit`` bytes: raises
    :class:`_BadEntry` for anything else in its place or a file too large, OSError when it
    cannot be read.
    """
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    if not stat.S_ISREG(st.st_mode):
        raise _BadEntry(f"{path.name} is {_what(st.st_mode)}")
    if st.st_size > limit:
        raise _BadEntry(f"{path.name} has {st.st_size} bytes, more than a cache entry holds")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        return None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):  # (replaced between the lstat and the open)
            raise _BadEntry(f"{path.name} is {_what(st.st_mode)}")
        chunks, left = [], limit + 1
        while left > 0 and (block := os.read(fd, min(left, 1 << 20))):
            chunks.append(block)
            left -= len(block)
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:
        raise _BadEntry(f"{path.name} grew past {limit} bytes while read")
    return data


def _make_way(path: Path) -> str | None:
    """Clear ``path`` for a cache file: anything there that is not a regular file is removed (a
    folder that is not empty is moved aside); what was done, or None when nothing was."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    if stat.S_ISREG(st.st_mode):
        return None
    if not stat.S_ISDIR(st.st_mode):
        os.unlink(path)
        return f"removed {path.name}"
    try:
        os.rmdir(path)
        return f"removed {path.name}"
    except OSError:
        aside = path.with_name(f"{path.name}.moved-aside-{time.time_ns()}")
        os.replace(path, aside)
        return f"moved {path.name} aside to {aside.name}"


# --------------------------------------------------------------------------------------------
# Checking a cache entry
# --------------------------------------------------------------------------------------------
def _missing_record(directory: Path, stem: str, record_path: Path) -> tuple[None, str | None]:
    """``(None, reason)`` when a library of entry ``stem`` is older than the grace without its
    record; ``(None, None)`` when there is none (not built yet, or a writer's, record next)."""
    orphans = []
    try:
        libs = list(directory.glob(f"{stem}-*.so"))
    except OSError:
        libs = []
    for lib in libs:
        try:
            if time.time() - lib.lstat().st_mtime > _ORPHAN_GRACE_S:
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
        data = _read_regular(lib, LIBRARY_LIMIT)
    except _BadEntry as exc:
        return None, str(exc)
    except OSError as exc:
        return None, f"{name} is unreadable: {exc.strerror or exc}"
    if data is None:
        return None, f"{name} is missing"
    if _sha256(data) != digest:
        return None, f"{name} has {len(data)} bytes whose SHA-256 differs from the recorded one"
    return lib, None


def _check_entry(directory: Path, stem: str, cc: list[str], flags: tuple[str, ...]
                 ) -> tuple[Path | None, str | None]:
    """``(library, None)`` for a good cache entry ``stem``; ``(None, reason)`` for a bad one;
    ``(None, None)`` for none (not built yet, or a concurrent writer's library not yet
    recorded, or a cache folder that cannot be read: it is rebuilt for this run)."""
    record_path = directory / f"{stem}.json"
    try:
        raw = _read_regular(record_path, RECORD_LIMIT)
    except _BadEntry as exc:
        return None, f"its record {exc}"
    except NotADirectoryError:
        return None, None  # the cache folder is not a folder: said when it is written
    except OSError as exc:
        return None, f"unreadable record: {exc.strerror or exc}"
    if raw is None:
        return _missing_record(directory, stem, record_path)
    try:
        record = json.loads(raw.decode("utf-8"))
    except (ValueError, RecursionError):
        return None, "its record is not valid JSON"
    problem = _record_problem(record, stem, cc, flags)
    if problem is not None:
        return None, problem
    return _check_library(directory, record["so"], record["sha256"])


# --------------------------------------------------------------------------------------------
# Building an entry
# --------------------------------------------------------------------------------------------
class _CacheUnwritable(Exception):
    """The cache cannot take the entry (the message says why)."""


def _entry_stem(sources: dict[str, str], main: str, tag: str, cc: list[str],
                flags: tuple[str, ...]) -> str:
    """``lib<tag>-<key>``: key = 24 hex digits of the SHA-256 of compiler, flags and sources."""
    digest = hashlib.sha256()
    for part in (*cc, *flags, main):
        digest.update(part.encode() + b"\0")
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + sources[name].encode() + b"\0")
    return f"lib{tag}-{digest.hexdigest()[:24]}"


def _build_folder() -> Path:
    """A temporary build folder (CompilerUnavailable, not the compiler's fault, if none)."""
    try:
        return make_temp_dir("build")  # (stale ones removed; symfall.temporaries)
    except SymfallError as exc:
        raise CompilerUnavailable(str(exc), compiler=False) from None


def _compile(build: Path, sources: dict[str, str], main: str, cc: list[str],
             flags: tuple[str, ...]) -> Path:
    """Compile in the folder ``build``; the library there (CompilerUnavailable if not)."""
    try:
        for name, text in sources.items():
            Path(build, name).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise CompilerUnavailable(f"cannot write the kernel's sources to {build}: "
                                  f"{exc.strerror or exc}", compiler=False) from None
    out = "out.so"
    # relative names in the build folder: the library's bytes do not depend on its path
    cmd = [*cc, *flags, "-o", out, main, "-lm"]
    # the compiler's own temporaries (cc*.s) go into the build folder too: a compiler killed
    # by a Ctrl-C leaves them there, removed with the folder, not in $TMPDIR
    env = dict(os.environ, TMPDIR=str(build), TMP=str(build), TEMP=str(build))
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=build,
                              env=env)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise CompilerUnavailable(f"{cc[0]} failed: {exc}") from None
    if proc.returncode != 0 or not Path(build, out).is_file():
        first = (proc.stderr.strip().splitlines() or ["no output"])[0]
        raise CompilerUnavailable(f"{cc[0]} failed (status {proc.returncode}): {first}")
    return Path(build, out)


def _write_entry(directory: Path, stem: str, data: bytes, cc: list[str],
                 flags: tuple[str, ...]) -> tuple[Path, list[str]]:
    """Write the library, then its record, atomically, clearing their places first; the
    library's path and what was cleared.  :class:`_CacheUnwritable` when the cache cannot be
    written (nothing of the entry is left then)."""
    sha = _sha256(data)
    path = directory / f"{stem}-{sha[:16]}.so"
    record_path = directory / f"{stem}.json"
    record = {"schema": _CACHE_SCHEMA, "so": path.name, "sha256": sha, "cc": list(cc),
              "flags": list(flags)}
    try:
        if os.path.lexists(directory) and not directory.is_dir():
            raise _CacheUnwritable("it is not a folder")
        directory.mkdir(parents=True, exist_ok=True)
        cleared = [note for p in (path, record_path) if (note := _make_way(p)) is not None]
        atomic_write_bytes(path, data)  # the library first: a record only describes a whole one
    except (OSError, SymfallError) as exc:
        raise _CacheUnwritable(getattr(exc, "strerror", None) or str(exc)) from None
    try:
        atomic_write_bytes(record_path, (json.dumps(record, indent=1) + "\n").encode("utf-8"))
    except SymfallError as exc:
        path.unlink(missing_ok=True)  # no library without its record
        raise _CacheUnwritable(str(exc)) from None
    return path, cleared


def _remove_unrecorded(directory: Path, stem: str, path: Path) -> None:
    """Remove the libraries of entry ``stem`` other than ``path`` older than the grace."""
    for other in directory.glob(f"{stem}-*.so"):  # unrecorded libraries of this entry
        try:
            if other != path and time.time() - other.lstat().st_mtime > _ORPHAN_GRACE_S:
                other.unlink()
        except OSError:
            pass


def _cache(directory: Path, stem: str, built: Path, cc: list[str], flags: tuple[str, ...],
           bad: str | None) -> Path | None:
    """Put the library ``built`` into the cache and return its cached path, with the one
    warning of a bad entry rebuilt; None (warned: this run only) when the cache cannot take it."""
    try:
        path, cleared = _write_entry(directory, stem, built.read_bytes(), cc, flags)
    except _CacheUnwritable as exc:
        warnings.warn(f"cannot write the kernel cache {directory} ({exc}); the C kernel is "
                      "compiled for this run only", stacklevel=3)
        return None
    _remove_unrecorded(directory, stem, path)
    if bad is not None or cleared:
        why = "; ".join([bad or "its place was taken", *cleared])
        warnings.warn(f"cached kernel {directory / stem}.* is corrupt ({why}); rebuilt",
                      stacklevel=3)
    return path


def compile_shared(sources: dict[str, str], main: str, tag: str,
                   flags: tuple[str, ...] = CFLAGS) -> tuple[Path, bool]:
    """Compile ``sources[main]`` (with the other files beside it) to a cached shared library.

    Returns ``(path, compiled)``.  The cache entry (module doc) is keyed by the SHA-256 of the
    sources, the compiler command and the flags; a good entry is returned without compiling, a
    bad one is rebuilt with one warning; when the cache cannot be written the library is used
    from the build folder for this run (one warning; the folder is removed at exit).  Raises
    :class:`CompilerUnavailable` when the compiler is missing or fails, or no build folder can
    be made.
    """
    cc = compiler_command()
    directory = cache_dir()
    stem = _entry_stem(sources, main, tag, cc, flags)
    found, bad = _check_entry(directory, stem, cc, flags)
    if found is not None:
        return found, False
    if shutil.which(cc[0]) is None:
        raise CompilerUnavailable(f"C compiler {cc[0]!r} not found ($CC)")
    build = _build_folder()
    try:
        built = _compile(build, sources, main, cc, flags)
        path = _cache(directory, stem, built, cc, flags, bad)
    except BaseException:
        remove_temp_dir(build)
        raise
    if path is None:  # this run only: loaded from the build folder, removed at exit
        atexit.register(remove_temp_dir, build)
        return built, True
    remove_temp_dir(build)
    return path, True
