"""Benchmark: the wall time of ``symfall report`` (default arguments, the shipped benchmark
series) with its figures and pattern statistics in worker processes, and serially.

Each run is a fresh ``python -m symfall report -o DIR --quiet`` (interpreter start and imports
included, as a user sees it); the serial runs set ``SYMFALL_REPORT_WORKERS=1``, the parallel
ones leave it out (one worker process per usable core) unless ``--workers N`` is given.  The two
kinds alternate, ``--repeat`` times each, so a change in the machine's load touches both alike;
the load average (``os.getloadavg()``, 1 min) is printed before each run.  Prints every run,
the median of each kind, the ratio parallel / serial, and checks that both kinds wrote the same
figures, byte for byte, and the same ``report.json`` but for its ``seconds``.

``--baseline PYTHON`` adds a third kind, run alternately with the others: ``PYTHON -m symfall
report`` of another installation (the commit the target is stated against, 9f24058, installed
in its own virtual environment: ``git worktree add ../base 9f24058``, ``python -m venv
../venv-base``, ``../venv-base/bin/pip install ../base``), and prints the ratio of this report
to it beside the target (at most 0.4×), met or missed by how much.

Usage::

    python benchmarks/bench_report.py [--repeat 3] [--workers N] [--baseline PYTHON]
                                      [-- extra report arguments]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


#: The target: this report's wall time at most this share of the baseline's.
TARGET = 0.4


def run_report(out: Path, workers: str | None, extra: list[str],
               python: str = sys.executable) -> float:
    """Wall seconds of one ``symfall report -o out --quiet`` (``workers``: the variable)."""
    env = dict(os.environ)
    env.pop("SYMFALL_REPORT_WORKERS", None)
    if workers is not None:
        env["SYMFALL_REPORT_WORKERS"] = workers
    if python != sys.executable:
        env.pop("PYTHONPATH", None)  # the baseline's own installation
    t0 = time.perf_counter()
    proc = subprocess.run([python, "-m", "symfall", "report", "-o", str(out), "--quiet",
                           *extra], env=env, capture_output=True, text=True,
                          cwd=tempfile.gettempdir())
    took = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"symfall report failed ({proc.returncode}):\n{proc.stderr}")
    return took


def same_output(a: Path, b: Path) -> list[str]:
    """What differs between two report folders: figures (bytes) and report.json (no seconds)."""
    diffs = []
    figs_a = sorted(p.name for p in (a / "figures").iterdir())
    figs_b = sorted(p.name for p in (b / "figures").iterdir())
    if figs_a != figs_b:
        diffs.append(f"figure files {figs_a} != {figs_b}")
    for name in set(figs_a) & set(figs_b):
        if (a / "figures" / name).read_bytes() != (b / "figures" / name).read_bytes():
            diffs.append(f"figures/{name}")
    ja, jb = (json.loads((d / "report.json").read_text()) for d in (a, b))
    ja.pop("seconds", None)
    jb.pop("seconds", None)
    if ja != jb:
        diffs.append("report.json")
    return diffs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each kind (default 3)")
    parser.add_argument("--workers", default=None,
                        help="SYMFALL_REPORT_WORKERS of the parallel runs (default: unset)")
    parser.add_argument("--baseline", default=None, metavar="PYTHON",
                        help="the interpreter of a baseline installation, run alternately")
    parser.add_argument("extra", nargs="*", help="more symfall report arguments (after --)")
    args = parser.parse_args(argv)
    kinds = {"parallel": (args.workers, sys.executable), "serial": ("1", sys.executable)}
    if args.baseline:
        kinds["baseline"] = (None, args.baseline)
    times: dict[str, list[float]] = {k: [] for k in kinds}
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"symfall report, default arguments {' '.join(args.extra)}; {cores} usable cores")
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        for r in range(args.repeat):
            for kind, (workers, python) in kinds.items():
                load = os.getloadavg()[0]
                took = run_report(Path(tmp) / f"{kind}{r}", workers, args.extra, python)
                times[kind].append(took)
                print(f"  run {r + 1} {kind:8s} {took:6.2f} s   (load before: {load:.2f})",
                      flush=True)
        diffs = same_output(Path(tmp) / "parallel0", Path(tmp) / "serial0")
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"median: parallel {med['parallel']:.2f} s, serial {med['serial']:.2f} s, "
          f"parallel/serial {med['parallel'] / med['serial']:.2f}; "
          f"load now {os.getloadavg()[0]:.2f}")
    if args.baseline:
        _against_baseline(times)
    if diffs:
        print("DIFFERENT OUTPUT: " + ", ".join(diffs))
        return 1
    print("same figures (bytes) and report.json (but for seconds) in both")
    return 0


def _against_baseline(times: dict[str, list[float]]) -> None:
    """Each run beside the baseline's of the same round, the ratio of the medians, the target."""
    pairs = [a / b for a, b in zip(times["parallel"], times["baseline"])]
    med = statistics.median(times["parallel"]) / statistics.median(times["baseline"])
    print("this / baseline, round by round: " + ", ".join(f"{x:.2f}" for x in pairs))
    verdict = "met" if med <= TARGET else f"missed by {med / TARGET:.2f}x ({med - TARGET:+.2f})"
    print(f"this report {statistics.median(times['parallel']):.2f} s against the baseline's "
          f"{statistics.median(times['baseline']):.2f} s: {med:.2f}x; target <= {TARGET}x: "
          f"{verdict}")


if __name__ == "__main__":
    raise SystemExit(main())
