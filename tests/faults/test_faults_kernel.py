"""Faults of the compiled C kernel: a corrupt cache, Ctrl-C inside the C loop, a bad $CC.

Each test reproduces a reported failure (a SIGBUS from a truncated cached library, a minute of
ignored Ctrl-C, a traceback) and checks the fixed behaviour.  The command-line tests run
``python -m symfall`` in a subprocess with a private cache directory (``XDG_CACHE_HOME``).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from _sim_models import make_model  # noqa: E402

from symfall.ownership import temp_name
from symfall import compiling as build  # noqa: E402
from symfall.simulation import kernel as ckernel  # noqa: E402
from symfall.patterns.fused import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TAG = "symfall-fault-tiny"
TINY = {"tiny.c": "int symfall_tiny(int x) { return 2 * x + 1; }\n"}
TINY_FLAGS = ("-std=c99", "-O1", "-fPIC", "-shared")


def _c_available() -> bool:
    try:
        ckernel.load_kernel()
        return True
    except build.CompilerUnavailable:
        return False


needs_cc = pytest.mark.skipif(not _c_available(), reason="no working C compiler")


def _env(cache: Path | None = None, **extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                     else "")
    if cache is not None:
        env["XDG_CACHE_HOME"] = str(cache)
    env.update(extra)
    return env


def _symfall(args, env, timeout=300, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "symfall", *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def _one_line(stderr: str, start: str) -> str:
    assert "Traceback" not in stderr, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(start), stderr
    return lines[0]


@pytest.fixture(scope="module")
def model_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("model") / "model.json"
    p.write_text(json.dumps(make_model("uniform", "paper")))
    return p


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory, model_file) -> Path:
    """A cache directory holding the compiled kernel (one compile for the module's CLI tests)."""
    cache = tmp_path_factory.mktemp("warm-cache")
    proc = _symfall(["simulate", model_file, "--steps", "5", "--seed", "1"], _env(cache))
    assert proc.returncode == 0, proc.stderr
    return cache


@pytest.fixture()
def tiny_cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    return tmp_path / "xdg" / "symfall"


def _tiny_build():
    return build.compile_shared(TINY, "tiny.c", TAG, flags=TINY_FLAGS)


def _no_warnings(fn):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn()
    assert not caught, [str(w.message) for w in caught]
    return out


def _entry(cache: Path) -> tuple[Path, Path]:
    sidecars = sorted(cache.glob(f"lib{TAG}-*.json"))
    libs = sorted(cache.glob(f"lib{TAG}-*.so"))
    assert len(sidecars) == 1 and len(libs) == 1, os.listdir(cache)
    return libs[0], sidecars[0]


# ---- 1. a self-checking cache ----------------------------------------------------------------
@pytest.mark.slow  # compiles the kernel into fresh caches, in subprocesses
@needs_cc
def test_truncated_cached_kernel_is_rebuilt_not_loaded(tmp_path, model_file):
    """The reported failure: a truncated cached .so killed every later run with SIGBUS."""
    cache = tmp_path / "xdg"
    args = ["simulate", model_file, "--steps", "20", "--seed", "4"]
    first = _symfall(args, _env(cache))
    assert first.returncode == 0 and first.stderr == "", first.stderr
    (lib,) = (cache / "symfall").glob("libsymfall-kernel-*.so")
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 2])  # truncated in place, as a crash or full disk leaves it
    second = _symfall(args, _env(cache))
    assert second.returncode == 0, (second.returncode, second.stderr)
    line = _one_line(second.stderr, "symfall: warning: cached kernel")
    assert "corrupt" in line and line.endswith("rebuilt")
    assert second.stdout == first.stdout
    third = _symfall(args, _env(cache))  # the rebuilt entry is good: loaded without a word
    assert third.returncode == 0 and third.stderr == "" and third.stdout == first.stdout


@needs_cc
def test_cache_entry_records_its_hash_compiler_and_flags(tiny_cache):
    path, compiled = _no_warnings(_tiny_build)
    assert compiled
    lib, sidecar = _entry(tiny_cache)
    assert path == lib
    record = json.loads(sidecar.read_text())
    digest = hashlib.sha256(lib.read_bytes()).hexdigest()
    assert record["so"] == lib.name and record["sha256"] == digest
    assert digest[:16] in lib.name  # content-addressed: a record never describes another file
    assert record["cc"] == build.compiler_command() and record["flags"] == list(TINY_FLAGS)
    assert sorted(os.listdir(tiny_cache)) == sorted([lib.name, sidecar.name])  # no temporaries
    again, compiled = _no_warnings(_tiny_build)
    assert again == lib and not compiled


def _truncate(lib, sidecar):
    lib.write_bytes(lib.read_bytes()[:100])


def _flip(lib, sidecar):
    data = bytearray(lib.read_bytes())
    data[len(data) // 2] ^= 0xFF
    lib.write_bytes(bytes(data))


def _empty(lib, sidecar):
    lib.write_bytes(b"")


def _bad_json(lib, sidecar):
    sidecar.write_text('{"so": ')


def _not_an_object(lib, sidecar):
    sidecar.write_text("[1, 2]")


def _foreign_cc(lib, sidecar):
    rec = json.loads(sidecar.read_text())
    rec["cc"] = ["some-other-cc"]
    sidecar.write_text(json.dumps(rec))


def _foreign_flags(lib, sidecar):
    rec = json.loads(sidecar.read_text())
    rec["flags"] = ["-O0"]
    sidecar.write_text(json.dumps(rec))


def _elsewhere(lib, sidecar):
    rec = json.loads(sidecar.read_text())
    rec["so"] = "../../elsewhere.so"
    sidecar.write_text(json.dumps(rec))


def _library_missing(lib, sidecar):
    lib.unlink()


def _sidecar_missing(lib, sidecar):
    sidecar.unlink()
    old = time.time() - 3600  # an orphan of a crash, not a concurrent writer's fresh file
    os.utime(lib, (old, old))


@needs_cc
@pytest.mark.parametrize("damage", [_truncate, _flip, _empty, _bad_json, _not_an_object,
                                    _foreign_cc, _foreign_flags, _elsewhere, _library_missing,
                                    _sidecar_missing])
def test_a_bad_cache_entry_is_rebuilt_with_one_warning(tiny_cache, damage):
    _tiny_build()
    lib, sidecar = _entry(tiny_cache)
    good = lib.read_bytes()
    damage(lib, sidecar)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path, compiled = _tiny_build()
    messages = [str(w.message) for w in caught]
    assert len(messages) == 1 and re.match(r"cached kernel .* is corrupt \(.+\); rebuilt$",
                                           messages[0]), messages
    assert "\n" not in messages[0]
    assert compiled
    lib2, sidecar2 = _entry(tiny_cache)
    assert path == lib2 and lib2.read_bytes() == good
    assert json.loads(sidecar2.read_text())["sha256"] == hashlib.sha256(good).hexdigest()
    assert _no_warnings(_tiny_build) == (lib2, False)


@needs_cc
def test_a_fresh_library_without_its_record_is_rebuilt_silently(tiny_cache):
    """A concurrent first run may have written the .so and not yet its record: no warning."""
    _tiny_build()
    lib, sidecar = _entry(tiny_cache)
    sidecar.unlink()
    path, compiled = _no_warnings(_tiny_build)
    assert compiled and _entry(tiny_cache) == (path, sidecar)


@needs_cc
@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_cache_files_honour_the_umask(tiny_cache, umask, mode):
    old = os.umask(umask)
    try:
        _tiny_build()
    finally:
        os.umask(old)
    lib, sidecar = _entry(tiny_cache)
    assert oct(lib.stat().st_mode & 0o777) == oct(mode)
    assert oct(sidecar.stat().st_mode & 0o777) == oct(mode)


@needs_cc
def test_a_cache_write_killed_midway_is_cleaned_by_the_next_build(tiny_cache):
    """A temporary file of an atomic write left in the cache a day ago goes; a fresh one stays."""
    tiny_cache.mkdir(parents=True, exist_ok=True)
    old = time.time() - 25 * 3600
    stale = tiny_cache / temp_name("libtiny.so")
    fresh = tiny_cache / temp_name("libtiny.so")
    lookalike = tiny_cache / ".symfall-tmp-libtiny.so.abc123.tmp"  # a user's: not sealed
    for p in (stale, fresh, lookalike):
        p.write_bytes(b"half")
    os.utime(stale, (old, old))
    os.utime(lookalike, (old, old))
    _tiny_build()
    assert not stale.exists() and fresh.exists() and lookalike.exists()


@needs_cc
def test_build_folder_has_the_prefix_and_sweeps_stale_ones(tiny_cache, tmp_path, monkeypatch):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    stale = tmp / temp_name("build-crashed", "", hidden=False)
    stale.mkdir()
    (stale / ".symfall-tmp").write_text("1\n")  # the marker of symfall.temporaries.make_temp_dir
    old = time.time() - 2 * 86400
    os.utime(stale / ".symfall-tmp", (old, old))
    seen = []
    real_run = subprocess.run

    def spy(cmd, *args, **kwargs):
        seen.append((cmd, kwargs.get("cwd"), sorted(os.listdir(tmp))))
        return real_run(cmd, *args, **kwargs)

    monkeypatch.setattr(build.subprocess, "run", spy)
    _tiny_build()
    assert len(seen) == 1
    cmd, cwd, listing = seen[0]
    assert Path(cwd).parent == tmp and Path(cwd).name.startswith("symfall-tmp-build-")
    assert stale.name not in listing and Path(cwd).name in listing
    assert os.listdir(tmp) == []  # the build folder is removed afterwards


@pytest.mark.slow  # compiles the kernel into fresh caches, in subprocesses
@needs_cc
def test_concurrent_first_runs_compile_once_each_and_agree(tmp_path, model_file):
    cache = tmp_path / "xdg"
    outs = [tmp_path / f"v{i}.npy" for i in range(3)]
    procs = [subprocess.Popen([sys.executable, "-m", "symfall", "simulate", str(model_file),
                               "--steps", "300", "--seed", "7", "-o", str(o)], env=_env(cache),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for o in outs]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0 and err == "", err
    want = np.load(outs[0])
    for o in outs[1:]:
        np.testing.assert_array_equal(np.load(o), want)
    names = os.listdir(cache / "symfall")
    assert len(names) == 2 and {Path(n).suffix for n in names} == {".so", ".json"}, names
    check = subprocess.run([sys.executable, "-c", "import symfall.simulation.kernel as ck; "
                            "print(ck.load_kernel().info.compiled)"], env=_env(cache),
                           capture_output=True, text=True, timeout=300)
    assert check.returncode == 0 and check.stdout.strip() == "False" and check.stderr == ""


# ---- 2. Ctrl-C inside the C loop -------------------------------------------------------------
@needs_cc
def test_kernel_exports_the_interrupt_flag(model_file):
    kernel = ckernel.load_kernel()
    setup_args = dict(random_init=False, v0=4.0, v1=4.0, burn_in=0, steps=100, seed=1)
    model = json.loads(model_file.read_text())
    want = simulate(model, steps=100, seed=1)
    from symfall.simulation.setup import setup_from_model

    s = setup_from_model(model)
    kernel._lib.symfall_interrupt()
    try:
        with pytest.raises(RuntimeError, match="interrupted"):
            kernel.run(s.discretisation, s.params, s.family, s.mixture_vector, **setup_args)
    finally:
        kernel._lib.symfall_clear_interrupt()
    got = kernel.run(s.discretisation, s.params, s.family, s.mixture_vector,
                     **dict(setup_args, v0=s.vbar, v1=s.vbar))
    np.testing.assert_array_equal(got[0], want)


#: The Ctrl-C test's own process: one KeyboardInterrupt in the main thread at 0.5 s, while a C
#: call of 6·10⁹ steps runs; then a long call runs to its end (the flag was cleared).
_CTRL_C_SCRIPT = """
import _thread, json, signal, sys, threading, time
import numpy as np
from symfall import simulate
signal.signal(signal.SIGINT, signal.default_int_handler)  # (see the test's docstring)
model = json.loads(open(sys.argv[1]).read())
threading.Timer(0.5, _thread.interrupt_main).start()
t0 = time.perf_counter()
try:
    simulate(model, steps=10, seed=1, burn_in=3_000_000_000, trajectories=2)
    print("not interrupted", time.perf_counter() - t0)
except KeyboardInterrupt:
    print("interrupted", time.perf_counter() - t0)
v = simulate(model, steps=10, seed=1, burn_in=1_500_000)
print("cleared", bool(np.array_equal(v, simulate(model, steps=1_500_010, seed=1)[-10:])))
"""


@needs_cc
def test_keyboard_interrupt_stops_a_long_kernel_call(model_file):
    """Ctrl-C (KeyboardInterrupt in the main thread) stops a C call of 6·10⁹ steps at once,
    and the kernel's flag is cleared after it.

    Python's own SIGINT handler is installed first, as an interactive interpreter has it: a
    process started with SIGINT ignored (a job put in the background by a non-interactive
    shell, as CI's may be) keeps it ignored, and ``_thread.interrupt_main`` then does nothing:
    the call ran its 6·10⁹ steps to the end (13.6 s) in two clean-clone CI runs.  Run in a
    process of its own, as a user's Ctrl-C comes to one."""
    proc = subprocess.run([sys.executable, "-c", _CTRL_C_SCRIPT, str(model_file)], env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    first, second = proc.stdout.splitlines()[-2:]
    word, seconds = first.rsplit(" ", 1)
    assert word == "interrupted", proc.stdout
    assert float(seconds) < 10.0  # 0.5 s and a moment quiet; generous under load
    assert second == "cleared True", proc.stdout


def _long_burn_in(env) -> int:
    """The largest burn-in the simulate command accepts, up to 3e9 (someone may cap it)."""
    text = _symfall(["simulate", "--help"], env).stdout
    m = re.search(r"--burn-in K.*?(?:at most|<=|max(?:imum)?)\s*([\d_,e.]+)", text, re.S)
    return min(3_000_000_000, int(float(m.group(1).replace(",", "").replace("_", "")))) if m \
        else 3_000_000_000


@pytest.mark.slow  # compiles the kernel into fresh caches, in subprocesses
@needs_cc
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_during_the_c_loop_exits_130_at_once(tmp_path, model_file, warm_cache):
    env = _env(warm_cache)
    out = tmp_path / "out.npy"
    burn = _long_burn_in(env)
    proc = subprocess.Popen([sys.executable, "-m", "symfall", "simulate", str(model_file),
                             "--steps", "10", "--burn-in", str(burn), "-o", str(out)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)  # imports, model, cached kernel: inside the loop by now
        assert proc.poll() is None, proc.communicate()
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30.0)  # (benchmarks/bench_interrupt.py times it)
        elapsed = time.perf_counter() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, (proc.returncode, err)
    assert elapsed < 10.0  # 0.01-0.02 s quiet (benchmarks/bench_interrupt.py); loaded, longer
    assert err.splitlines()[0].startswith("symfall: error:") and "Traceback" not in err
    assert not out.exists()


# ---- 3. no tracebacks for a bad $CC ----------------------------------------------------------
@pytest.mark.parametrize("cc", ["nonexistent-cc", '"unterminated'])
def test_bench_without_a_compiler_is_one_error_line(tmp_path, cc):
    proc = _symfall(["bench", "--steps", "1000", "--repeat", "1"], _env(tmp_path / "xdg", CC=cc),
                    timeout=300)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    line = _one_line(proc.stderr, "symfall: error:")
    assert "$CC" in line and "compiler" in line
    assert proc.stdout == ""


def test_unparsable_cc_is_compiler_unavailable(monkeypatch):
    monkeypatch.setenv("CC", '"unterminated')
    with pytest.raises(build.CompilerUnavailable, match=r"\$CC"):
        build.compiler_command()
    monkeypatch.setenv("CC", '""')  # an empty program name
    with pytest.raises(build.CompilerUnavailable, match=r"\$CC"):
        build.compiler_command()


def test_simulate_with_an_unparsable_cc_falls_back_with_one_warning(tmp_path, model_file):
    """As with a missing compiler: the casadi backend, one warning line naming $CC, no traceback."""
    out = tmp_path / "x.npy"
    proc = _symfall(["simulate", model_file, "--steps", "10", "--seed", "2", "-o", out],
                    _env(tmp_path / "xdg", CC='"unterminated'))
    assert proc.returncode == 0, proc.stderr
    line = _one_line(proc.stderr, "symfall: warning:")
    assert "$CC" in line and "casadi" in line
    model = json.loads(model_file.read_text())
    np.testing.assert_array_equal(np.load(out), simulate(model, steps=10, seed=2,
                                                         backend="casadi"))
