"""Benchmark: how a campaign's wall time grows with its runs (10, 100, 1000) and workers (1, 2).

Each campaign is a fresh ``python -m symfall campaign SPEC -o DIR --workers W --no-progress``
into a new folder, as a user runs it (interpreter, imports, the local cluster's start, the
table and the report at the end included).  Its runs are short: series of ``--samples``
samples from the benchmark's generator (one file a run, each its own seed, the conditions of
the example campaign in turn) with small settings (``--steps``, 20 bootstrap replicates, two
burst runs), so that the campaign's own cost shows.

Printed for each (runs, workers): the wall time, the runs' own time (the sum of the table's
``wall_s``: each run's fit, matching and simulations on its worker), the share of the
workers' time that is not the runs' own, and where that went (:func:`phases`: the start-up
before the first run, a worker's idle time between its runs, the products after the last).  The per-run overhead is the slope: the extra wall
time of a run, ``(T(N₂) − T(N₁)) / (N₂ − N₁)``, between the two largest campaigns, times the
workers, over the mean run's own time, minus one (target ≤ 10 %).  The fixed part (start-up
and the products at the end) is the intercept.  ``--figure PNG`` draws wall time against runs,
log-log, with the ideal lines (the fixed part plus the runs' own time over the workers).

Usage::

    python benchmarks/bench_campaign_scaling.py [--runs 10 100 1000] [--workers 1 2]
        [--samples 2000] [--figure docs/figures/campaign-scaling.png]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: The target: a run's overhead beyond its own work at most this share of it.
TARGET = 0.10


def write_campaign(folder: Path, runs: int, samples: int, steps: int) -> Path:
    """``runs`` generated series and a spec over them; the spec's path."""
    from symfall.series.campaign_data import (FIRST_SEED, benchmark_csv_text, campaign_conditions,
                                              condition_parameters, generate_benchmark)

    folder.mkdir(parents=True, exist_ok=True)
    conditions = campaign_conditions()
    lines = ['title = "scaling benchmark"', "[defaults]", 'fluid = "synthetic"',
             f"steps = {steps}", f"burst_steps = {steps}", "burst_runs = 2", "replicates = 20",
             "seed = 7"]
    for i in range(runs):
        ball, conc = conditions[i % len(conditions)]
        name = f"drop{i:04d}.csv"
        path = folder / name
        if not path.exists():
            series = generate_benchmark(samples, seed=FIRST_SEED + i,
                                        params=condition_parameters(ball, conc))
            path.write_text(benchmark_csv_text(series))
        lines += ["", "[[run]]", f'data = "{name}"', f"ball_mm = {ball}",
                  f"concentration_mM = {conc}", f"drop = {i}"]
    spec = folder / f"campaign-{runs}.toml"
    spec.write_text("\n".join(lines) + "\n")
    return spec


def phases(table, started: float, ended: float) -> dict[str, float]:
    """Where a campaign's wall time went, from its table's ``finished_at`` and ``wall_s``
    [s]: ``start`` (the command's start to the first run's start: interpreter, imports, the
    cluster), ``idle`` (the workers' time between their runs, summed over workers, per worker
    on average), ``end`` (the last run's end to the command's end: the table, the models, the
    report)."""
    import pandas as pd

    end = pd.to_datetime(table["finished_at"], utc=True).map(lambda x: x.timestamp()).to_numpy()
    begin = end - table["wall_s"].to_numpy()
    idle = []
    for worker in sorted(set(table["worker"])):
        mask = (table["worker"] == worker).to_numpy()
        b, e = np.sort(begin[mask]), np.sort(end[mask])
        idle.append(float(np.clip(b[1:] - e[:-1], 0, None).sum()))
    return {"start": float(begin.min() - started), "idle": float(np.mean(idle)),
            "end": float(ended - end.max())}


def run_campaign(spec: Path, out: Path, workers: int) -> tuple[float, float, int, dict]:
    """(wall seconds, the runs' own seconds, rows ok, :func:`phases`) of one ``symfall
    campaign``."""
    import pandas as pd

    started = time.time()
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "symfall", "campaign", str(spec), "-o", str(out),
                           "--workers", str(workers), "--no-progress"], capture_output=True,
                          text=True)
    took = time.perf_counter() - t0
    ended = time.time()
    if proc.returncode not in (0, 1):  # 1: a run without a fitted model, still a campaign
        raise SystemExit(f"symfall campaign failed ({proc.returncode}):\n{proc.stderr}")
    table = pd.read_parquet(out / "campaign.parquet")
    for _, row in table[table["status"] == "failed"].iterrows():  # what a lost run says
        print(f"    failed: {row['name']}: {str(row['error'])[:160]}", flush=True)
    return (took, float(table["wall_s"].sum()), int((table["status"] == "ok").sum()),
            phases(table, started, ended))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--samples", type=int, default=2000, help="samples of each series")
    parser.add_argument("--steps", type=int, default=5000,
                        help="simulated steps (and burst steps) of each run")
    parser.add_argument("--figure", type=Path, help="write the log-log figure here (PNG)")
    args = parser.parse_args(argv)
    runs = sorted(set(args.runs))
    results: dict[tuple[int, int], tuple[float, float, int]] = {}
    print(f"symfall campaign scaling: runs {runs}, workers {args.workers}, {args.samples} "
          f"samples and {args.steps} steps a run; {len(os.sched_getaffinity(0))} usable cores")
    print(f"{'runs':>6} {'workers':>7} {'wall s':>9} {'runs own s':>10} {'own/run s':>9} "
          f"{'not own':>8} {'start s':>7} {'idle s':>7} {'end s':>6} {'load':>5}")
    with tempfile.TemporaryDirectory(prefix="bench-campaign-scaling-") as tmp:
        data = Path(tmp) / "data"
        for n in runs:
            spec = write_campaign(data, n, args.samples, args.steps)
            for w in args.workers:
                load = os.getloadavg()[0]
                res = run_campaign(spec, Path(tmp) / f"out-{n}-{w}", w)
                results[n, w] = res
                wall, own, ok, ph = res
                print(f"{n:>6} {w:>7} {wall:>9.2f} {own:>10.2f} {own / n:>9.3f} "
                      f"{1 - own / (wall * w):>8.1%} {ph['start']:>7.1f} {ph['idle']:>7.1f} "
                      f"{ph['end']:>6.1f} {load:>5.2f}  ({ok} ok)", flush=True)
    verdicts = []
    if len(runs) >= 2:
        n1, n2 = runs[-2], runs[-1]
        for w in args.workers:
            (t1, o1, _, _), (t2, o2, _, _) = results[n1, w], results[n2, w]
            slope = (t2 - t1) / (n2 - n1)
            own = (o2 - o1) / (n2 - n1)
            overhead = slope * w / own - 1
            fixed = t2 - slope * n2
            verdict = "met" if overhead <= TARGET else f"missed by {overhead - TARGET:+.1%}"
            verdicts.append(overhead <= TARGET)
            print(f"{w} worker{'s' if w > 1 else ''}: a run adds {slope * 1e3:.1f} ms of wall "
                  f"time ({own * 1e3:.1f} ms its own work / {w}), overhead {overhead:+.1%} "
                  f"(target <= {TARGET:.0%}: {verdict}); fixed part {fixed:.1f} s")
    if len(args.workers) >= 2 and runs:
        n = runs[-1]
        a, b = args.workers[0], args.workers[1]
        print(f"{b} workers / {a} at {n} runs: {results[n, b][0] / results[n, a][0]:.2f}x")
    print(f"load now {os.getloadavg()[0]:.2f}")
    if args.figure is not None:
        draw(results, runs, args.workers, args.figure)
        print(f"figure: {args.figure}")
    return 0


def draw(results, runs, workers, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(5.6, 4.0), dpi=110)
    for i, w in enumerate(workers):
        colour = f"C{i}"
        wall = np.array([results[n, w][0] for n in runs])
        own = np.array([results[n, w][1] for n in runs])
        ax.loglog(runs, wall, "o-", color=colour, label=f"{w} worker{'s' if w > 1 else ''}")
        fixed = wall[0] - own[0] / w
        ax.loglog(runs, fixed + own / w, ":", color=colour,
                  label=f"{w}: fixed part + runs' own time / {w}")
    ax.set_xlabel("runs in the campaign")
    ax.set_ylabel("wall time [s]")
    ax.set_title("symfall campaign: wall time against runs", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
