"""Fault tests: Ctrl-C at the very end
or start of a run, sweeps' Dask scratch space, and messages that name the path and the cause.

The Ctrl-C tests run ``python -m symfall`` (or the console entry point) in a subprocess and
check that the status is 0 or 130 (never −2, killed by the signal), with the one
``symfall: error: interrupted`` line for 130 and no traceback.  The full-disk tests mount a small
tmpfs in a private mount namespace (``unshare``; root only, skipped elsewhere).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _listing import settled_listing

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def _env(**extra) -> dict:
    env = dict(os.environ, **extra)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _ended_well(proc: subprocess.CompletedProcess | subprocess.Popen, err: str) -> None:
    """Status 0, or 130 with the error line last; never killed by the signal; no traceback."""
    assert proc.returncode in (0, 130), (proc.returncode, err)
    assert "Traceback" not in err and "Exception ignored" not in err, err
    if proc.returncode == 130:
        assert err.strip().splitlines()[-1] == "symfall: error: interrupted", err


# --------------------------------------------------------------------------------------------
# 6. Ctrl-C: the status −2 case
# --------------------------------------------------------------------------------------------
#: A command that ends at once, then SIGINT after SIGINT while the process ends: the window in
#: which Python had reset its handler to the default (status −2, no error line).
STORM = """
import os, signal, sys, threading, time
import symfall.cli as cli

real_main = cli.main

def storm():
    while True:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.0002)

def main(argv=None):
    status = real_main(["epsilon", "--omega2", "0.05", "--lam", "0.1", "--k2", "2"])
    threading.Thread(target=storm, daemon=True).start()
    return status

cli.main = main
from symfall.__main__ import run
run()
"""


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_a_sigint_storm_as_the_command_ends_never_kills_by_the_signal():
    for _ in range(5):
        proc = subprocess.run([sys.executable, "-c", STORM], capture_output=True, text=True,
                              env=_env(), timeout=120)
        _ended_well(proc, proc.stderr)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_a_ctrl_c_after_the_error_line_keeps_its_status():
    """Found by the soak: a command failed (exit 2, its line printed), a Ctrl-C came as it
    ended, and the status became 130 under the other command's error line."""
    failing = STORM.replace('["epsilon", "--omega2", "0.05", "--lam", "0.1", "--k2", "2"]',
                            '["epsilon", "--omega2", "-1", "--lam", "0.1", "--k2", "2"]')
    for _ in range(5):
        proc = subprocess.run([sys.executable, "-c", failing], capture_output=True, text=True,
                              env=_env(), timeout=120)
        assert proc.returncode == 2, (proc.returncode, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("symfall: error:"), proc.stderr
        assert "interrupted" not in lines[0]


#: A Ctrl-C while the command line is still being imported (before its handler is in place).
EARLY = """
import sys

class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "symfall.commands.arguments":
            raise KeyboardInterrupt
        return None

sys.meta_path.insert(0, Interrupt())
from symfall.__main__ import run
run()
"""


def test_ctrl_c_while_the_command_line_is_imported_is_130_and_the_line():
    proc = subprocess.run([sys.executable, "-c", EARLY], capture_output=True, text=True,
                          env=_env(), timeout=120)
    assert proc.returncode == 130, (proc.returncode, proc.stderr)
    assert proc.stderr == "symfall: error: interrupted\n"


def test_the_console_script_is_the_entry_point_that_handles_it():
    text = (ROOT / "pyproject.toml").read_text()
    assert 'symfall = "symfall.__main__:run"' in text


def _quiet_seconds(argv, cwd) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "symfall", *argv], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return time.perf_counter() - t0


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_at_moments_around_the_end_of_simulate_stats_only(tmp_path, model_file):
    """The reported case: `simulate --stats-only` ended with −2 and no line once (at 8.5 s)."""
    argv = ["simulate", str(model_file), "--stats-only", "--steps", "4000000", "--seed", "1"]
    quiet = _quiet_seconds(argv, tmp_path)
    for k in range(10):
        proc = subprocess.Popen([sys.executable, "-m", "symfall", *argv], cwd=tmp_path,
                                env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True)
        time.sleep(max(0.0, quiet * (0.7 + 0.04 * k)))  # (reproducible moments, no random)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        _ended_well(proc, err)


# --------------------------------------------------------------------------------------------
# 6. Sweeps leave no dask-scratch-space behind
# --------------------------------------------------------------------------------------------
def _spec(tmp_path: Path, model_file: Path, steps: int, count: int) -> Path:
    spec = tmp_path / "s.toml"
    spec.write_text(f'[defaults]\nmodel = "{model_file}"\nsteps = {steps}\n'
                    f'[[grid]]\nfamily = "uniform"\nseed = {{ start = 0, count = {count} }}\n')
    return spec


def test_a_sweep_leaves_nothing_in_tmpdir(tmp_path, model_file):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    spec = _spec(tmp_path, model_file, 1000, 4)
    proc = subprocess.run([sys.executable, "-m", "symfall", "sweep", str(spec), "-o",
                           str(tmp_path / "r.csv"), "--workers", "2"], cwd=tmp_path,
                          env=_env(TMPDIR=str(tmp)), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert settled_listing(tmp) == []


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("to_group", [False, True])
def test_an_interrupted_sweep_leaves_nothing_in_tmpdir(tmp_path, model_file, to_group):
    """SIGINT to the process, and to its whole group as a terminal's Ctrl-C does (then the
    starting workers must not print tracebacks of their own)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    spec = _spec(tmp_path, model_file, 3_000_000, 400)
    proc = subprocess.Popen([sys.executable, "-m", "symfall", "sweep", str(spec), "-o",
                             str(tmp_path / "r.csv"), "--workers", "2"], cwd=tmp_path,
                            env=_env(TMPDIR=str(tmp)), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    time.sleep(2.5)  # in the cluster's start-up or the first tasks
    if to_group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "symfall: error: interrupted"
    assert settled_listing(tmp) == []


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("to_group, after_s", [(False, 1.0), (False, 2.5), (True, 1.5)])
def test_an_interrupted_bench_leaves_nothing_in_tmpdir(tmp_path, to_group, after_s):
    """Found by the soak: the compile benchmark's fresh interpreter (and its compiler) outlived
    a Ctrl-C to the process and left its build folder and cache folder in $TMPDIR."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "symfall", "bench", "simulate", "--steps",
                             "20000", "--repeat", "1"], cwd=tmp_path,
                            env=_env(TMPDIR=str(tmp), XDG_CACHE_HOME=str(tmp_path / "xdg")),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    time.sleep(after_s)  # in the compile benchmark's fresh interpreters
    if to_group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    _ended_well(proc, err)
    assert settled_listing(tmp) == []


# --------------------------------------------------------------------------------------------
# 4, 9. A full disk: the path and "No space left on device"; the kernel cache for this run only
# --------------------------------------------------------------------------------------------
def _can_mount() -> bool:
    if os.geteuid() != 0 or shutil.which("unshare") is None or shutil.which("mount") is None:
        return False
    probe = subprocess.run(["unshare", "--mount", "--propagation", "private", "sh", "-c",
                            "mount -t tmpfs -o size=64k tmpfs /mnt && umount /mnt"],
                           capture_output=True)
    return probe.returncode == 0


needs_mount = pytest.mark.skipif(not _can_mount(), reason="a private tmpfs needs root")


def _on_full_disk(tmp_path: Path, argv, free: int, size: str = "2m", files=None, env=None,
                  then=None, cwd=None) -> dict:
    spec = {"dir": str(tmp_path / "disk"), "size": size, "free": free, "argv": argv,
            "files": files or {}, "env": env or {}, "then": then, "cwd": str(cwd or tmp_path)}
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    proc = subprocess.run(["unshare", "--mount", "--propagation", "private", sys.executable,
                           str(HERE / "_fulldisk.py"), str(path)], capture_output=True,
                          text=True, env=_env(), timeout=900)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def _full_disk_error(out: dict, *words: str) -> str:
    assert out["returncode"] == 2, out
    lines = out["stderr"].strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("symfall: error:"), out["stderr"]
    for w in ("No space left on device", *words):
        assert w in lines[0], (w, lines[0])
    assert out["unchanged"], "a file that was there changed"
    assert not [n for n in out["names"] if n.startswith(".symfall-tmp")], out["names"]
    return lines[0]


@needs_mount
def test_simulate_onto_a_full_disk_says_no_space_and_the_path(tmp_path, model_file):
    """numpy's own message was "1000000 requested and 262128 written"."""
    out = _on_full_disk(tmp_path, ["simulate", str(model_file), "--steps", "1000000", "--seed",
                                   "1", "-o", "{dir}/out.npy"], free=300_000,
                        files={"thesis.tex": "my thesis\n", "out.npy": "an older output\n"})
    _full_disk_error(out, "/disk/out.npy")


@needs_mount
@pytest.mark.slow
def test_report_onto_a_full_disk_names_the_path(tmp_path):
    out = _on_full_disk(tmp_path, ["report", "-o", "{dir}/rep", "--replicates", "99",
                                   "--stats-steps", "1000", "--stats-runs", "2", "--quiet"],
                        free=200_000, files={"notes.md": "mine\n"})
    line = _full_disk_error(out, "-o", "/disk/rep")
    assert "rep" not in out["names"]
    assert ".symfall-tmp" not in line


@needs_mount
def test_codegen_onto_a_full_disk_names_the_path(tmp_path, model_file):
    out = _on_full_disk(tmp_path, ["codegen", str(model_file), "-o", "{dir}/c"], free=0,
                        files={"notes.md": "mine\n"})
    _full_disk_error(out, "-o", "/disk/c")


@needs_mount
def test_a_full_cache_disk_costs_one_run_its_cache_and_nothing_else(tmp_path, model_file):
    """The kernel is compiled for this run only (it still runs in C, with one warning saying
    why); once there is room, the next run caches it, without a word about a compiler."""
    argv = ["simulate", str(model_file), "--steps", "5", "--seed", "2"]
    out = _on_full_disk(tmp_path, argv, free=0, env={"XDG_CACHE_HOME": "{dir}/xdg"}, then=argv)
    assert out["returncode"] == 0, out["stderr"]
    lines = out["stderr"].splitlines()
    assert len(lines) == 1 and "cannot write the kernel cache" in lines[0], lines
    assert "No space left on device" in lines[0] and "for this run only" in lines[0]
    assert "no working C compiler" not in lines[0]
    assert out["then"]["returncode"] == 0 and out["then"]["stderr"] == ""
    assert out["then"]["stdout"] == out["stdout"]
