"""Fault tests: a kernel-cache entry that is not a regular file never hangs a
run, is never read past its bound, and is replaced with one warning naming the entry; only a
failing compiler is "no working C compiler"; an unwritable cache costs one run its cache only.

The library tests compile a one-line C file into a private cache (``XDG_CACHE_HOME``); the
command-line tests run ``python -m symfall simulate`` on the real kernel with a timeout far above
the quiet time (a hang would be forever).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from _sim_models import make_model

from symfall import compiling as build
from symfall.simulation import kernel as ckernel

ROOT = Path(__file__).resolve().parents[2]
TAG = "symfall-fault-cache"
TINY = {"tiny.c": "int symfall_tiny(int x) { return 2 * x + 1; }\n"}
TINY_FLAGS = ("-std=c99", "-O1", "-fPIC", "-shared")
#: A hang is forever; a quiet run of these commands takes about 1 s (10x and more).
TIMEOUT_S = 60


def _c_available() -> bool:
    try:
        ckernel.load_kernel()
        return True
    except ckernel.CompilerUnavailable:
        return False


needs_cc = pytest.mark.skipif(not _c_available(), reason="no working C compiler")


@pytest.fixture()
def cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    return tmp_path / "xdg" / "symfall"


def _build():
    return build.compile_shared(TINY, "tiny.c", TAG, flags=TINY_FLAGS)


def _entry(cache: Path) -> tuple[Path, Path]:
    (lib,) = cache.glob(f"lib{TAG}-*.so")
    (record,) = cache.glob(f"lib{TAG}-*.json")
    return lib, record


def _warned(fn):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn()
    return out, [str(w.message) for w in caught]


def _fifo(p: Path) -> None:
    os.mkfifo(p)


def _dev_zero(p: Path) -> None:
    p.symlink_to("/dev/zero")


def _folder(p: Path) -> None:
    p.mkdir()


def _full_folder(p: Path) -> None:
    p.mkdir()
    (p / "inside").write_text("x\n")


def _loop(p: Path) -> None:
    p.symlink_to(p.name)


def _socket(p: Path) -> None:
    cwd = os.getcwd()
    os.chdir(p.parent)  # (a socket's path may be at most 107 bytes)
    try:
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.bind(p.name)
        s.close()
    finally:
        os.chdir(cwd)


def _huge(p: Path) -> None:
    with open(p, "wb") as fh:
        fh.truncate(build.LIBRARY_LIMIT + 1)  # sparse: no disk, but past the bound


@needs_cc
@pytest.mark.parametrize("which", ["library", "record"])
@pytest.mark.parametrize("damage, says", [
    (_fifo, "a FIFO"), (_dev_zero, "a symbolic link"), (_folder, "a folder"),
    (_full_folder, "a folder"), (_loop, "a symbolic link"), (_socket, "a socket"),
    (_huge, "more than a cache entry holds"),
])
def test_a_cache_entry_that_is_not_a_regular_file_is_replaced_with_one_warning(
        cache, which, damage, says):
    _build()
    lib, record = _entry(cache)
    good = lib.read_bytes()
    target = lib if which == "library" else record
    target.unlink()
    damage(target)
    (path, compiled), messages = _warned(_build)
    assert len(messages) == 1, messages
    line = messages[0]
    assert re.match(r"cached kernel .* is corrupt \(.+\); rebuilt$", line) and "\n" not in line
    assert target.name in line and says in line, line
    assert compiled and path == lib and lib.read_bytes() == good
    assert json.loads(record.read_text())["so"] == lib.name
    assert lib.is_file() and not lib.is_symlink() and record.is_file()
    if damage is _full_folder:  # a folder with something in it is moved aside, not deleted
        (aside,) = cache.glob(target.name + ".moved-aside-*")
        assert (aside / "inside").read_text() == "x\n" and "moved" in line
    (again, compiled), messages = _warned(_build)
    assert again == lib and not compiled and messages == []


def _env(cache_home: Path, **extra) -> dict:
    env = dict(os.environ, XDG_CACHE_HOME=str(cache_home), **extra)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.fixture(scope="module")
def model_path(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("m") / "model.json"
    p.write_text(json.dumps(make_model("uniform")))
    return p


@pytest.fixture(scope="module")
def warm_home(tmp_path_factory, model_path) -> Path:
    """A cache home holding the compiled kernel (one compile for the module)."""
    home = tmp_path_factory.mktemp("warm") / "xdg"
    proc = _simulate(model_path, home)
    assert proc.returncode == 0, proc.stderr
    return home


def _simulate(model: Path, cache_home: Path, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "symfall", "simulate", str(model), "--steps",
                           "5", "--seed", "3"], env=_env(cache_home, **env), capture_output=True,
                          text=True, timeout=TIMEOUT_S)


@pytest.mark.slow
@needs_cc
@pytest.mark.parametrize("which", ["library", "record"])
@pytest.mark.parametrize("damage", [_fifo, _dev_zero, _folder, _loop])
def test_simulate_on_a_damaged_cache_entry_neither_hangs_nor_falls_back(tmp_path, model_path,
                                                                        warm_home, which, damage):
    """The issue's reproductions: a FIFO hung every simulate for good, /dev/zero was read until
    memory ran out, a folder or loop sent every later run to the casadi backend."""
    home = tmp_path / "xdg"
    shutil.copytree(warm_home, home)
    first = _simulate(model_path, home)
    assert first.returncode == 0 and first.stderr == "", first.stderr
    cache = home / "symfall"
    (lib,) = cache.glob("libsymfall-kernel-*.so")
    (record,) = cache.glob("libsymfall-kernel-*.json")
    target = lib if which == "library" else record
    target.unlink()
    damage(target)
    second = _simulate(model_path, home)
    assert second.returncode == 0 and second.stdout == first.stdout, second.stderr
    lines = second.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("symfall: warning: cached kernel"), lines
    assert target.name in lines[0] and "no working C compiler" not in lines[0]
    third = _simulate(model_path, home)
    assert third.returncode == 0 and third.stderr == "" and third.stdout == first.stdout


@needs_cc
def test_a_cache_folder_that_is_a_file_costs_this_run_its_cache_only(tmp_path, model_path):
    home = tmp_path / "xdg"
    home.mkdir()
    (home / "symfall").write_text("not a folder\n")
    proc = _simulate(model_path, home)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "cannot write the kernel cache" in lines[0], lines
    assert "for this run only" in lines[0] and "no working C compiler" not in lines[0]
    assert (home / "symfall").read_text() == "not a folder\n"
    (home / "symfall").unlink()  # fixed: the next run caches again, silently after that
    assert _simulate(model_path, home).returncode == 0
    again = _simulate(model_path, home)
    assert again.returncode == 0 and again.stderr == "" and again.stdout == proc.stdout


def test_no_working_c_compiler_only_when_the_compiler_fails(tmp_path, model_path):
    proc = _simulate(model_path, tmp_path / "xdg", CC="definitely-not-a-compiler")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("symfall: warning: no working C compiler")
    assert "casadi" in lines[0]


def test_a_library_that_does_not_load_is_not_blamed_on_the_compiler():
    exc = ckernel.CompilerUnavailable("cannot load the C kernel x.so: bad ELF", compiler=False)
    assert exc.summary == "cannot load the C kernel x.so: bad ELF"
    assert ckernel.CompilerUnavailable("cc failed").summary == "no working C compiler (cc failed)"
