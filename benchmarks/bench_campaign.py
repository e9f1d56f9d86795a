"""Benchmark: ``symfall campaign`` of 12 runs of 40 000 samples on one and on two local workers.

The campaign is ``symfall data campaign``'s example (the shipped benchmark and eleven generated
series of other ball diameters and concentrations, 40 000 samples each, with the default
settings: the report's 10⁵ simulated steps and 8 × 10⁵ burst steps per run).  Each run is a
fresh ``python -m symfall campaign SPEC -o DIR --workers N`` into a new folder (interpreter,
cluster start and imports included, as a user sees it); the two kinds alternate, ``--repeat``
times each, with the load average printed before each run.  Prints every run, the medians,
their ratio beside the target (two workers at most 0.65× one worker's wall time), met or
missed by how much, and checks that both kinds wrote the same table (but for the bookkeeping
columns).

Usage::

    python benchmarks/bench_campaign.py [--repeat 3] [--samples 40000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The target: two workers' wall time at most this share of one worker's.
TARGET = 0.65
#: Columns that say where and when a row was made, not what it is.
VOLATILE = ("wall_s", "worker", "finished_at", "read")


def run_campaign(spec: Path, out: Path, workers: int) -> float:
    """Wall seconds of one ``symfall campaign spec -o out --workers N --no-progress``."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "symfall", "campaign", str(spec), "-o", str(out),
                           "--workers", str(workers), "--no-progress"], capture_output=True,
                          text=True)
    took = time.perf_counter() - t0
    if proc.returncode not in (0, 1):  # 1: a run without a fitted model, still a campaign
        raise SystemExit(f"symfall campaign failed ({proc.returncode}):\n{proc.stderr}")
    return took


def same_tables(a: Path, b: Path) -> bool:
    import pandas as pd

    ta, tb = (pd.read_parquet(d / "campaign.parquet").drop(columns=list(VOLATILE))
              for d in (a, b))
    return ta.equals(tb)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each kind (default 3)")
    parser.add_argument("--samples", type=int, default=40_000, help="samples of each series")
    args = parser.parse_args(argv)
    from symfall.series.campaign_data import write_campaign_example

    times: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        spec = write_campaign_example(Path(tmp) / "data", args.samples)
        print(f"symfall campaign: 12 runs of {args.samples} samples; "
              f"{len(os.sched_getaffinity(0))} usable cores")
        for r in range(args.repeat):
            for workers in (1, 2):
                load = os.getloadavg()[0]
                took = run_campaign(spec, Path(tmp) / f"w{workers}-{r}", workers)
                times[workers].append(took)
                print(f"  run {r + 1} {workers} worker{'s' if workers > 1 else ' '} "
                      f"{took:7.2f} s   (load before: {load:.2f})", flush=True)
        same = same_tables(Path(tmp) / "w1-0", Path(tmp) / "w2-0")
    one, two = statistics.median(times[1]), statistics.median(times[2])
    ratio = two / one
    rounds = ", ".join(f"{b / a:.2f}" for a, b in zip(times[1], times[2]))
    verdict = "met" if ratio <= TARGET else f"missed by {ratio / TARGET:.2f}x ({ratio - TARGET:+.2f})"
    print(f"two workers / one, round by round: {rounds}")
    print(f"median: 1 worker {one:.2f} s, 2 workers {two:.2f} s: {ratio:.2f}x; target <= "
          f"{TARGET}x: {verdict}; load now {os.getloadavg()[0]:.2f}")
    print("the same table from both" if same else "DIFFERENT TABLES")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
