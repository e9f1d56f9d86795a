"""Benchmark: the wall time of ``symfall report`` (default arguments, the shipped benchmark
series) with its figures and pattern statistics in worker processes, and serially.

Each run is a fresh ``python -m symfall report -o DIR --quiet`` (interpreter start and imports
included, as a user sees it); the serial runs set ``SYMFALL_REPORT_WORKERS=1``, the parallel
ones leave it out (one worker process per usable core) unless ``--workers N`` is given.  The two
kinds alternate, ``--repeat`` times each, so a change in the machine's load touches both alike;
the load average (``os.getloadavg()``, 1 min) is printed before each run.  Prints every run,
the median of each kind, the ratio parallel / serial, and checks that both kinds wrote the same
figures, byte for byte, and the same ``report.json`` but for its ``seconds``.

Usage::

    python benchmarks/bench_report.py [--repeat 3] [--workers N] [-- extra report arguments]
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


def run_report(out: Path, workers: str | None, extra: list[str]) -> float:
    """Wall seconds of one ``symfall report -o out --quiet`` (``workers``: the variable)."""
    env = dict(os.environ)
    env.pop("SYMFALL_REPORT_WORKERS", None)
    if workers is not None:
        env["SYMFALL_REPORT_WORKERS"] = workers
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "symfall", "report", "-o", str(out), "--quiet",
                           *extra], env=env, capture_output=True, text=True)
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
    parser.add_argument("extra", nargs="*", help="more symfall report arguments (after --)")
    args = parser.parse_args(argv)
    kinds = {"parallel": args.workers, "serial": "1"}
    times: dict[str, list[float]] = {k: [] for k in kinds}
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"symfall report, default arguments {' '.join(args.extra)}; {cores} usable cores")
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        for r in range(args.repeat):
            for kind, workers in kinds.items():
                load = os.getloadavg()[0]
                took = run_report(Path(tmp) / f"{kind}{r}", workers, args.extra)
                times[kind].append(took)
                print(f"  run {r + 1} {kind:8s} {took:6.2f} s   (load before: {load:.2f})",
                      flush=True)
        diffs = same_output(Path(tmp) / "parallel0", Path(tmp) / "serial0")
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"median: parallel {med['parallel']:.2f} s, serial {med['serial']:.2f} s, "
          f"parallel/serial {med['parallel'] / med['serial']:.2f}; "
          f"load now {os.getloadavg()[0]:.2f}")
    if diffs:
        print("DIFFERENT OUTPUT: " + ", ".join(diffs))
        return 1
    print("same figures (bytes) and report.json (but for seconds) in both")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
