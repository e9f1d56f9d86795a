"""The faults of the soak (test helper): outputs onto what must not be replaced, corrupt inputs,
damaged kernel-cache entries.  Each draws from the case's ``random.Random`` and prepares the
sandbox; see :mod:`_soak`."""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import socket
import tempfile
from pathlib import Path

from symfall.io import PACKAGE_DIR

#: Damage to the kernel cache's entry (``KIND-PART``: ``so`` the library, ``json`` its record).
DAMAGES = ["fifo-so", "fifo-json", "zero-so", "dir-so", "dir-json", "loop-so", "loop-json",
           "socket-json", "truncate-so", "flip-so", "garbage-json", "empty-so", "huge-so"]


def make_socket(path: Path) -> None:
    """A UNIX socket at ``path``: bound at a short name, then renamed there (a socket's path is
    at most 107 bytes; no chdir, the soak's lanes share the working directory)."""
    short = Path(tempfile.mkdtemp(prefix="sk", dir="/tmp"))
    try:
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.bind(str(short / "s"))
        s.close()
        shutil.move(str(short / "s"), str(path))
    finally:
        shutil.rmtree(short, ignore_errors=True)


# --------------------------------------------------------------------------------------------
# Outputs
# --------------------------------------------------------------------------------------------
_OUTPUTS = ["fifo", "socket", "user-folder", "empty-folder", "nested-empty", "manifest-dir",
            "link-thesis", "link-input", "link-devnull", "loop", "dangling", "input-itself",
            "other-kind", "inside-report", "inside-campaign", "package", "existing",
            "missing-parent", "thesis"]


#: The output faults a file output must refuse (exit 2); the others replace what is there by
#: design (a regular file, through a link to one, or a new file where a link dangles).  No
#: command writes into another's folder (a report's, a campaign's).
FILE_REFUSES = {"fifo", "socket", "user-folder", "empty-folder", "nested-empty", "manifest-dir",
                "link-input", "link-devnull", "loop", "input-itself", "other-kind", "package",
                "missing-parent", "inside-report", "inside-campaign"}
#: The output faults a folder output must refuse; it may replace an empty folder, its own
#: kind's earlier output, or create one where a link dangles (a campaign's folder, which grows
#: where it is, does not follow a dangling link: refused too).
FOLDER_REFUSES = set(_OUTPUTS) - {"empty-folder", "dangling", "existing"}
CAMPAIGN_REFUSES = FOLDER_REFUSES | {"dangling"}


def put_output(rng: random.Random, sandbox: Path, command, out: str) -> tuple[str, str]:
    """Prepare a fault at (or instead of) the output ``out``; (the output path, the fault)."""
    inputs = [sandbox / name for name in command.inputs]
    kind = rng.choice([k for k in _OUTPUTS if inputs or k not in ("link-input", "input-itself")])
    folder = command.output.startswith("folder")
    target = Path(out)
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "socket":
        make_socket(target)
    elif kind == "user-folder":
        target = sandbox / "notes"
    elif kind == "empty-folder":
        target.mkdir()
    elif kind == "nested-empty":
        (target / "a" / "b").mkdir(parents=True)
    elif kind == "manifest-dir":
        (target / ".symfall-manifest.json").mkdir(parents=True)
    elif kind == "link-thesis":
        target.symlink_to("thesis.tex")
    elif kind == "link-input":
        target.symlink_to(inputs[0].name)
    elif kind == "link-devnull":
        target.symlink_to("/dev/null")
    elif kind == "loop":
        target.symlink_to(target.name)
    elif kind == "dangling":
        target.symlink_to("nowhere" + target.suffix)
    elif kind == "input-itself":
        target = inputs[-1]
    elif kind == "other-kind":
        target = sandbox / ("rep" if command.name in ("codegen", "campaign") else
                            "campout" if command.name == "report" and rng.random() < 0.5
                            else "export")
    elif kind == "inside-report":
        target = sandbox / "rep" / ("models/c/mm-uniform" if folder else "report.json")
    elif kind == "inside-campaign":
        target = sandbox / "campout" / ("models/mine" if folder else "campaign.csv")
    elif kind == "package":
        target = PACKAGE_DIR / ("simulation/csrc" if folder else "data/benchmark.csv")
    elif kind == "existing":
        target = _existing(sandbox, command, target, folder)
    elif kind == "missing-parent":
        target = sandbox / "nodir" / target.name
    elif kind == "thesis":
        target = sandbox / "thesis.tex"
    return str(target), kind


def _existing(sandbox: Path, command, target: Path, folder: bool) -> Path:
    """An earlier output of the same kind at the output's place (replaced by design)."""
    if folder:
        return sandbox / {"report": "rep", "campaign": "campout"}.get(command.name, "export")
    target.write_bytes(b"an earlier output\n")
    return target


# --------------------------------------------------------------------------------------------
# Inputs
# --------------------------------------------------------------------------------------------
_GENERIC = ["truncate", "flip", "empty", "garbage", "long-line", "fifo", "folder", "dev-zero",
            "loop", "utf16", "missing"]
_BAD_VALUES = [math.nan, math.inf, -math.inf, 1e300, -1.0, 0.0, "x", None, [], {}, True,
               10 ** 400, 1e-300]


def corrupt_input(rng: random.Random, sandbox: Path, inputs) -> str:
    """Corrupt one of the command's inputs in place; what was done."""
    name = rng.choice(list(inputs))
    path = sandbox / name
    special = {".json": _tamper_json, ".csv": _tamper_csv, ".toml": _tamper_toml}.get(path.suffix)
    if special is not None and rng.random() < 0.5:
        return f"{name}: {special(rng, path)}"
    kind = rng.choice(_GENERIC)
    data = path.read_bytes()
    if kind == "truncate":
        path.write_bytes(data[: rng.randrange(len(data))])
    elif kind == "flip":
        b = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        path.write_bytes(bytes(b))
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "garbage":
        path.write_bytes(rng.randbytes(rng.randint(1, 4096)))
    elif kind == "long-line":
        path.write_bytes(data + b"1" * rng.choice([200_000, 140_000]) + b"\n")
    elif kind == "utf16":
        path.write_bytes(data.decode("utf-8", "replace").encode("utf-16"))
    else:
        _replace(kind, path)
    return f"{name}: {kind}"


def _replace(kind: str, path: Path) -> None:
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    elif kind == "dev-zero":
        path.symlink_to("/dev/zero")
    elif kind == "loop":
        path.symlink_to(path.name)


def _leaves(obj, prefix=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, prefix + (k,))
    elif isinstance(obj, list) and obj and not isinstance(obj[0], (dict, list)):
        yield prefix, obj
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, prefix + (i,))
    else:
        yield prefix, obj


def _tamper_json(rng: random.Random, path: Path) -> str:
    obj = json.loads(path.read_text())
    leaves = list(_leaves(obj))
    where, _ = rng.choice(leaves)
    node = obj
    for k in where[:-1]:
        node = node[k]
    if rng.random() < 0.2:
        del node[where[-1]]
        what = "deleted"
    else:
        value = rng.choice(_BAD_VALUES)
        node[where[-1]] = value
        what = f"= {str(value)[:20]}"
    path.write_text(json.dumps(obj))
    return f"{'.'.join(map(str, where))} {what}"


def _tamper_csv(rng: random.Random, path: Path) -> str:
    lines = path.read_text().splitlines()
    body = [i for i, line in enumerate(lines) if line[:1].isdigit()]
    kind = rng.choice(["time-tiny", "time-huge", "nan-row", "time-back", "no-header", "text"])
    if kind in ("time-tiny", "time-huge"):
        scale = 1e-300 if kind == "time-tiny" else 1e300
        for i in body:
            t, rest = lines[i].split(",", 1)
            lines[i] = f"{float(t) * scale!r},{rest}"
    elif kind == "nan-row":
        i = rng.choice(body)
        lines[i] = lines[i].split(",")[0] + ",nan"
    elif kind == "time-back":
        i, j = rng.sample(body, 2)
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == "no-header":
        lines = [line for line in lines if line[:1].isdigit()]
    else:
        lines[rng.choice(body)] = "hello,world"
    path.write_text("\n".join(lines) + "\n")
    return kind


def _tamper_toml(rng: random.Random, path: Path) -> str:
    text = path.read_text()
    kind = rng.choice(["huge-steps", "negative", "deep", "unknown-key", "no-model", "no-data"])
    if kind == "huge-steps":
        text = text.replace("steps = 1000", "steps = 1" + "0" * 30)
    elif kind == "negative":
        text = text.replace("steps = 1000", "steps = -5")
    elif kind == "deep":
        text += "x = " + "[" * 600 + "]" * 600 + "\n"
    elif kind == "unknown-key":
        text += "[extra]\nflavour = 1\n"
    elif kind == "no-model":
        text = text.replace("model.json", "no-such-model.json")
    else:
        text = text.replace("data.csv", "no-such-data.csv")
    path.write_text(text)
    return kind


# --------------------------------------------------------------------------------------------
# The kernel cache
# --------------------------------------------------------------------------------------------
def damage_cache(kind: str, cache: Path) -> str:
    """Damage the kernel's entry in the cache folder ``cache`` (``kind`` of :data:`DAMAGES`)."""
    what, part = kind.rsplit("-", 1)
    (path,) = cache.glob(f"libsymfall-kernel-*.{part}")
    data = path.read_bytes()
    path.unlink()
    if what == "fifo":
        os.mkfifo(path)
    elif what == "zero":
        path.symlink_to("/dev/zero")
    elif what == "dir":
        path.mkdir()
        (path / "inside").write_text("x\n")
    elif what == "loop":
        path.symlink_to(path.name)
    elif what == "socket":
        make_socket(path)
    elif what == "truncate":
        path.write_bytes(data[: len(data) // 3])
    elif what == "flip":
        b = bytearray(data)
        b[len(b) // 2] ^= 0xFF
        path.write_bytes(bytes(b))
    elif what == "garbage":
        path.write_bytes(b'{"so": [' * 50)
    elif what == "empty":
        path.write_bytes(b"")
    elif what == "huge":
        with open(path, "wb") as fh:
            fh.truncate(65 << 20)  # sparse: past the bound, no disk
    return f"{path.name}: {what}"


def fresh_cache(warm: Path, into: Path) -> Path:
    """A copy of the warm cache home ``warm`` at ``into``; its ``symfall`` folder."""
    shutil.copytree(warm, into, symlinks=True)
    return into / "symfall"
