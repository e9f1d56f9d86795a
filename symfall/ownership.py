"""What on disk is symfall's: the manifest that makes a folder a command's own, the folders this
process writes as their owner, the sealed names of its temporaries, and the points of a write
sequence where a test may kill it.

A folder that holds a symfall manifest (:data:`MANIFEST`, schema :data:`MANIFEST_SCHEMA`) belongs
to the command that wrote it (a report, a models folder, a C export, a campaign): no other
command writes into it (:func:`enclosing_folder` finds it for any path below it).  The command
that owns a folder says so while it writes (:func:`own`, :func:`disown`: a campaign's locked
folder, a report's staging folder), and writes into it freely.

Temporaries.  A temporary file or folder is named
``[.]symfall-tmp-<name>-<nonce><seal>[.tmp]`` (:func:`temp_name`), the seal a checksum of the
name and the nonce: symfall removes what a killed writer left only where the seal holds
(:func:`is_temporary`), so a user's file that merely looks like one
(``.symfall-tmp-mythesis.tex.tmp``) is never taken for it.

Kill points.  Every step of an output's write sequence (a temporary file made, its data on disk,
the rename, a folder made or removed) calls :func:`kill_point`.  Nothing happens unless a test
arms them: ``SYMFALL_KILL_AT=N`` in the environment (or :func:`arm_kill_points`) kills this
process with SIGKILL at the Nth point it reaches, as a power cut or ``kill -9`` would, and
``SYMFALL_KILL_TRACE=FILE`` appends the name of each point reached to FILE, so a test can land
a kill on every step of a sequence in turn.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import signal
import stat
from pathlib import Path

__all__ = ["MANIFEST", "MANIFEST_SCHEMA", "KINDS", "CAMPAIGN_KIND", "TEMP_PREFIX", "temp_name",
           "is_temporary", "describe_kind",
           "manifest_kind", "enclosing_folder", "own", "disown", "kill_point",
           "arm_kill_points"]

#: The manifest file of every folder symfall writes.
MANIFEST = ".symfall-manifest.json"
#: The schema tag of the manifest.
MANIFEST_SCHEMA = "symfall.manifest/1"
#: The kind a campaign's manifest records (its schema tag, ``symfall.campaign.spec.SCHEMA``).
CAMPAIGN_KIND = "symfall.campaign/1"
#: The kinds of folder output, as messages name them.  A folder is replaced only by its kind.
KINDS = {
    "report": "a report folder (symfall report -o)",
    "models": "a models folder (symfall report --models)",
    "c-export": "a standalone C export (symfall codegen -o)",
    "folder": "a folder of symfall's Python API",
    CAMPAIGN_KIND: "a campaign's folder (symfall campaign -o)",
}
#: Largest manifest read (a bigger file is not one of symfall's).
_MANIFEST_BYTES = 64 << 20

#: Prefix of every temporary and staging folder (staging folders beside an output add a dot).
TEMP_PREFIX = "symfall-tmp-"

#: The folders (real paths) this process writes now as their owner.
_OWNED: set[str] = set()


def manifest_kind(folder: str | os.PathLike) -> str | None:
    """The kind of output the symfall manifest in ``folder`` records (``"folder"`` where it
    records none); None when ``folder`` holds no valid symfall manifest."""
    path = os.path.join(folder, MANIFEST)
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > _MANIFEST_BYTES:
            return None
        with open(path, "rb") as fh:
            obj = json.loads(fh.read())
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(obj, dict) or obj.get("schema") != MANIFEST_SCHEMA:
        return None
    kind = obj.get("kind")
    return kind if isinstance(kind, str) else "folder"


def describe_kind(kind: str | None) -> str:
    """How messages name a folder of ``kind`` (:data:`KINDS`)."""
    return KINDS.get(kind or "", "a folder symfall wrote")


def enclosing_folder(path: str | os.PathLike) -> tuple[Path, str] | None:
    """(the nearest folder above ``path`` that holds a symfall manifest, its kind), the folders
    on the way followed to their real paths; None when there is none, or when this process owns
    one of the folders above ``path`` (:func:`own`: what is below it is its owner's)."""
    parent = os.path.dirname(os.path.abspath(path))
    real = Path(os.path.realpath(parent))
    chain = [real, *real.parents]
    if any(str(p) in _OWNED for p in chain):
        return None
    for above in chain:
        kind = manifest_kind(above)
        if kind is not None:
            return above, kind
    return None


def own(folder: str | os.PathLike) -> None:
    """Say that this process writes ``folder`` as its owner (until :func:`disown`)."""
    _OWNED.add(os.path.realpath(folder))


def disown(folder: str | os.PathLike) -> None:
    """Undo :func:`own`."""
    _OWNED.discard(os.path.realpath(folder))


# --------------------------------------------------------------------------------------------
# The names of symfall's temporaries
# --------------------------------------------------------------------------------------------
_SEALED = re.compile(r"\.?symfall-tmp-(?P<base>.*)-(?P<nonce>[0-9a-f]{8})(?P<seal>[0-9a-f]{8})"
                     r"(?:\.tmp)?", re.DOTALL)


def _seal(base: str, nonce: str) -> str:
    return hashlib.sha256(f"symfall temporary {base}.{nonce}".encode("utf-8", "surrogatepass")
                          ).hexdigest()[:8]


def temp_name(base: str, suffix: str = ".tmp", hidden: bool = True) -> str:
    """A fresh name for a temporary of ``base`` (a file's or a folder's name, or a purpose):
    ``[.]symfall-tmp-<base>-<nonce><seal><suffix>`` (``base`` cut to 60 bytes), the seal a
    checksum of the base and the nonce, so :func:`is_temporary` knows it for symfall's."""
    cut = base.encode("utf-8", "surrogatepass")[:60].decode("utf-8", "ignore")
    nonce = secrets.token_hex(4)
    return f"{'.' if hidden else ''}{TEMP_PREFIX}{cut}-{nonce}{_seal(cut, nonce)}{suffix}"


def is_temporary(name: str) -> bool:
    """True for a name :func:`temp_name` made (its seal holds): a temporary of symfall's, never
    a user's file that only looks like one (``.symfall-tmp-mythesis.tex.tmp``)."""
    m = _SEALED.fullmatch(name)
    return m is not None and m.group("seal") == _seal(m.group("base"), m.group("nonce"))



# --------------------------------------------------------------------------------------------
# Kill points (a test's fault injection)
# --------------------------------------------------------------------------------------------
_KILL: dict = {"armed": None, "at": None, "trace": None, "seen": 0}


def arm_kill_points(at: int | None = None, trace: str | os.PathLike | None = None) -> None:
    """Kill this process (SIGKILL) at the ``at``-th :func:`kill_point` from now (None: never);
    append each point's name to the file ``trace`` (None: no trace)."""
    _KILL.update(armed=True, at=at, trace=None if trace is None else str(trace), seen=0)


def _arm_from_environment() -> None:
    at = os.environ.get("SYMFALL_KILL_AT", "").strip()
    arm_kill_points(int(at) if at.isdigit() else None, os.environ.get("SYMFALL_KILL_TRACE"))


def kill_point(name: str) -> None:
    """One step of a write sequence has just been taken (``name`` says which); see the module."""
    if _KILL["armed"] is None:
        _arm_from_environment()
    if _KILL["at"] is None and _KILL["trace"] is None:
        return
    _KILL["seen"] += 1
    if _KILL["trace"] is not None:
        with open(_KILL["trace"], "a", encoding="utf-8") as fh:
            fh.write(f"{_KILL['seen']}\t{name}\n")
    if _KILL["at"] == _KILL["seen"]:
        os.kill(os.getpid(), signal.SIGKILL)
