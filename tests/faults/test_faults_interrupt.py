"""Ctrl-C: report, sweep and bench end with status 130 soon after SIGINT, with the one
``symfall: error: interrupted`` line, and leave no partial output behind (the simulator's own
test is in test_faults_kernel.py).  How soon is measured by benchmarks/bench_interrupt.py (0.1 to
0.5 s at load 2.7 on the 2-core build machine), not asserted: the bound here,
:data:`INTERRUPT_BOUND_S`, is generous enough for a loaded machine."""

from __future__ import annotations

import csv
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

#: Seconds from SIGINT to the exit the tests allow: 10x and more the time measured on a quiet
#: machine (benchmarks/bench_interrupt.py), since a loaded one took 1.1-1.7 s.
INTERRUPT_BOUND_S = 10.0


def _interrupt(argv, cwd: Path, after_s: float, after_line: str | None = None
               ) -> tuple[int, str, float]:
    """Start ``symfall ARGV``; send SIGINT ``after_s`` s after its stderr shows ``after_line``
    (or after its start); return (status, stderr, seconds from the signal to the exit)."""
    proc = subprocess.Popen([sys.executable, "-m", "symfall", *map(str, argv)], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen = []
    if after_line is not None:
        for line in proc.stderr:
            seen.append(line)
            if after_line in line:
                break
    time.sleep(after_s)
    assert proc.poll() is None, f"ended before the signal: {''.join(seen)}{proc.stderr.read()}"
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=3 * INTERRUPT_BOUND_S)
    finally:
        proc.kill()
    return proc.returncode, "".join(seen) + proc.stderr.read(), time.perf_counter() - sent


def _interrupted(status: int, err: str, elapsed: float) -> None:
    assert status == 130, err
    assert err.strip().splitlines()[-1] == "symfall: error: interrupted", err
    assert "Traceback" not in err, err
    assert elapsed < INTERRUPT_BOUND_S, elapsed


def test_report_interrupted_while_drawing_leaves_nothing(tmp_path):
    """SIGINT a second into the figures stage: the staging folder is gone, no report."""
    status, err, elapsed = _interrupt(
        ["report", "-o", "rep", "--replicates", "99", "--stats-steps", "2000000",
         "--stats-runs", "8"], tmp_path, 1.0, after_line="model files")
    _interrupted(status, err, elapsed)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_sweep_interrupted_keeps_only_whole_rows(tmp_path, model_file):
    spec = tmp_path / "s.toml"
    spec.write_text(f'[defaults]\nmodel = "{model_file.name}"\nsteps = 3_000_000\n'
                    '[[grid]]\nfamily = ["uniform"]\nseed = { start = 0, count = 400 }\n')
    status, err, elapsed = _interrupt(["sweep", spec, "-o", "r.csv"], tmp_path, 8.0)
    _interrupted(status, err, elapsed)
    results = tmp_path / "r.csv"
    rows = list(csv.reader(results.open())) if results.exists() else []
    if rows:  # rows are whole: a rerun resumes from them
        assert all(len(row) == len(rows[0]) for row in rows)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name not in ("r.csv",)) == \
        sorted([spec.name, model_file.name])


def test_bench_interrupted(tmp_path):
    status, err, elapsed = _interrupt(["bench", "--json"], tmp_path, 5.0)
    _interrupted(status, err, elapsed)
    assert sorted(p.name for p in tmp_path.iterdir()) == []
