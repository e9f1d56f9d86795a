"""symfall's temporaries: marked temporary folders, and the registry of what this process has
open so that an emergency exit removes it.

Temporary folders are named ``symfall-tmp-<purpose>-<seal>`` (in the system's temporary
directory; staging folders ``.symfall-tmp-<name>-<seal>`` beside their output), the seal a random
nonce and a checksum of the name and the nonce (:func:`symfall.ownership.temp_name`), so that
symfall recognises its own by their names (:func:`symfall.ownership.is_temporary`) and never
takes a user's file that happens to look like one; each folder also holds a marker file, and the
next run that creates one removes those a killed process left more than a day ago
(:func:`remove_stale_temporaries`).  Every temporary file and folder this process has open is
in a registry (:func:`track_live`) that the command line's Ctrl-C watchdog empties
(:func:`remove_live`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
from pathlib import Path

from .errors import SymfallError
from .ownership import TEMP_PREFIX, is_temporary, temp_name

__all__ = ["MARKER", "STALE_AFTER_S", "make_temp_dir", "remove_temp_dir",
           "remove_stale_temporaries", "remove_live", "track_live", "forget_live"]

#: The marker file inside each temporary folder (only marked folders are ever cleaned up).
MARKER = ".symfall-tmp"
#: Age (s) after which a temporary folder left by a killed process is removed.
STALE_AFTER_S = 24 * 3600.0

#: The temporary files and staging folders of this process that exist right now, so that an
#: emergency exit (the command line's Ctrl-C watchdog) can remove them: :func:`remove_live`.
_LIVE: set[str] = set()


def track_live(path: str | os.PathLike) -> None:
    """Record a temporary file or folder about to be made, so that :func:`remove_live`
    removes it (before it exists: a Ctrl-C between the two leaves nothing)."""
    _LIVE.add(str(path))


def forget_live(path: str | os.PathLike) -> None:
    """Forget a temporary file or folder: removed, renamed into place, or a folder of
    :func:`make_temp_dir` that became an output (committed)."""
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
