"""Benchmark: how long after Ctrl-C (SIGINT) a command has ended, docs/outputs.md's "within a second".

The fault tests (tests/faults/test_faults_interrupt.py, test_faults_kernel.py) check that an
interrupted command exits with status 130, one error line and nothing half-written, with a
bound generous enough for a loaded machine; the time itself is measured here, never asserted.
Each case starts ``python -m symfall ...`` in a fresh folder, waits until it is busy, sends
SIGINT and times the exit; ``--repeat`` runs of each, the load average (1 min) printed beside
each run, and the worst and median of each case.

Usage::

    python benchmarks/bench_interrupt.py [--repeat 3] [--case report|sweep|bench|simulate]
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "mm-uniform.json"

#: (name, arguments, seconds to wait, the stderr line to wait for first or None).
CASES = {
    "report": (["report", "-o", "rep", "--replicates", "99", "--stats-steps", "2000000",
                "--stats-runs", "8"], 1.0, "model files and their exported C"),
    "sweep": (["sweep", "s.toml", "-o", "r.csv"], 8.0, None),
    "bench": (["bench", "--json"], 5.0, None),
    "simulate": (["simulate", str(MODEL), "--steps", "10", "--burn-in", "3000000000",
                  "-o", "out.npy"], 3.0, None),
}


def _sweep_spec(folder: Path) -> None:
    (folder / "s.toml").write_text(
        f'[defaults]\nmodel = "{MODEL}"\nsteps = 3_000_000\n'
        '[[grid]]\nfamily = ["uniform"]\nseed = { start = 0, count = 400 }\n')


def interrupt_once(case: str) -> tuple[float, int]:
    """(seconds from SIGINT to the exit, exit status) of one run of ``case``."""
    argv, wait_s, line = CASES[case]
    with tempfile.TemporaryDirectory(prefix="symfall-bench-interrupt-") as tmp:
        folder = Path(tmp)
        if case == "sweep":
            _sweep_spec(folder)
        proc = subprocess.Popen([sys.executable, "-m", "symfall", *argv], cwd=folder,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if line is not None:
            for text in proc.stderr:
                if line in text:
                    break
        time.sleep(wait_s)
        if proc.poll() is not None:
            raise SystemExit(f"{case}: ended before the signal ({proc.returncode})")
        sent = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        took = time.perf_counter() - sent
        proc.stderr.close()
        return took, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--case", choices=sorted(CASES), action="append")
    args = parser.parse_args()
    for case in args.case or list(CASES):
        times = []
        for k in range(args.repeat):
            load = os.getloadavg()[0]
            took, status = interrupt_once(case)
            times.append(took)
            print(f"{case:9s} run {k + 1}: {took:.3f} s from SIGINT to exit (status {status}), "
                  f"load {load:.2f}", flush=True)
        print(f"{case:9s} median {statistics.median(times):.3f} s, worst {max(times):.3f} s")


if __name__ == "__main__":
    main()
