"""Benchmark: ``symfall sweep`` on a local Dask cluster with one and two workers, and a plain loop.

The sweep: ``--tasks`` tasks (default 200) of ``--steps`` steps (default 10⁶) each, one model
(fitted from the shipped benchmark series with ``symfall fit``), the uniform moment-matched
mixture, seeds 0 … tasks−1, burn-in 0, threshold the model's, W1 to the mixture.  Each task
simulates the recursion with the C kernel and computes its pattern statistics.

The runs of the same tasks:

* plain: one process, a Python loop ``simulate(model, steps, seed)`` +
  ``symfall.patterns.pattern_statistics`` (the model's mixture written by ``symfall match``;
  the statistics read ``symfall.sweep.task.STATS_CHUNK`` samples at a time, as in the sweep);
* raw processes, N = 2: the plain loop split over N processes of a process pool started (and
  warmed) before the clock starts: the speed-up this machine gives to N independent processes,
  the ceiling of the sweep's;
* sweep, 1 worker and 2 workers: :func:`symfall.sweep.run_sweep` on a ``LocalCluster`` of N
  single-threaded worker processes, results to a fresh Parquet directory.  The cluster is
  started before the clock starts (its start-up time is printed apart); the timed part is the
  whole ``run_sweep`` (spec validation, plugin registration, submission, collection, writing,
  compaction).

Prints tasks/s of each, the speed-up of two workers over one (target ≥ 1.7 on a machine with
two free cores) next to the raw processes' speed-up, and the overhead per task of the sweep with
one worker over the plain loop; checks that all give the same statistics (to 1e-12 relative).
BLAS runs single-threaded everywhere (OMP_NUM_THREADS=1 and friends, as Dask's workers set it).

Usage::

    python benchmarks/bench_sweep.py [--tasks 200] [--steps 1000000] [--workers 1,2]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy is imported; as in Dask's workers

import argparse
import contextlib
import io
import shutil
import sys
import tempfile
import time
from pathlib import Path


def make_model(directory: Path) -> tuple[Path, Path]:
    """(model.json fitted from the shipped series, a copy with its uniform mixture matched)."""
    from symfall.series.synthetic import benchmark_path
    from symfall.cli import main

    model = directory / "model.json"
    if main(["fit", str(benchmark_path()), "-o", str(model), "-q"]) != 0:
        raise SystemExit("symfall fit failed")
    matched = directory / "matched.json"
    shutil.copy(model, matched)
    with contextlib.redirect_stdout(io.StringIO()):  # the mixture summary is not a figure
        status = main(["match", "--model", str(matched), "--family", "uniform"])
    if status != 0:
        raise SystemExit("symfall match failed")
    return model, matched


def _loop(matched: str, seeds, steps: int) -> dict:
    """seed → statistics of the plain loop over ``seeds``."""
    from symfall.mixtures.superposition import superposition_from_dict
    from symfall.model import load_model
    from symfall.patterns import pattern_statistics
    from symfall import simulate
    from symfall.sweep.task import STATS_CHUNK

    model = load_model(matched)
    target = superposition_from_dict(model.mixture)
    threshold = model.parts["threshold"]
    out = {}
    for seed in seeds:
        v = simulate(model, steps=steps, seed=seed)
        s = pattern_statistics(v, threshold=threshold, target=target, windows=9,
                               chunk=STATS_CHUNK)
        out[seed] = (s.mean, s.variance, s.share_above, s.w1)
    return out


def plain_loop(matched: Path, tasks: int, steps: int) -> tuple[float, dict]:
    """Seconds of the plain loop in this process, and seed → statistics."""
    _loop(str(matched), [0], 1000)  # imports, kernel and CasADi functions before the clock
    t0 = time.perf_counter()
    out = _loop(str(matched), range(tasks), steps)
    return time.perf_counter() - t0, out


def raw_processes(matched: Path, tasks: int, steps: int, n: int) -> tuple[float, dict]:
    """Seconds of the plain loop split over ``n`` warmed pool processes, and the statistics."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_loop, [str(matched)] * n, [[0]] * n, [1000] * n))  # warm every process
        t0 = time.perf_counter()
        parts = list(pool.map(_loop, [str(matched)] * n,
                              [range(i, tasks, n) for i in range(n)], [steps] * n))
        wall = time.perf_counter() - t0
    return wall, {k: v for part in parts for k, v in part.items()}


def sweep(spec: Path, out: Path, workers: int) -> tuple[float, float, dict]:
    """(cluster start-up seconds, run_sweep seconds, seed → statistics) with N local workers."""
    import distributed

    from symfall.sweep import local_cluster, read_results, run_sweep

    t0 = time.perf_counter()
    cluster = local_cluster(workers)  # the cluster `symfall sweep --workers N` starts
    client = distributed.Client(cluster)
    startup = time.perf_counter() - t0
    try:
        t1 = time.perf_counter()
        res = run_sweep(spec, out, client=client, progress=False)
        wall = time.perf_counter() - t1
    finally:
        client.close()
        cluster.close()
    if res.failed:
        raise SystemExit(f"{res.failed} tasks failed")
    rows = read_results(out)
    stats = {r["seed"]: (r["mean"], r["variance"], r["share_above"], r["w1"]) for r in rows}
    return startup, wall, stats


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        abs(x - y) <= 1e-12 * max(abs(x), abs(y), 1e-300) for k in a for x, y in zip(a[k], b[k]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--repeat", type=int, default=2,
                    help="rounds of all runs, interleaved; the best time of each is reported")
    args = ap.parse_args(argv)
    counts = [int(x) for x in args.workers.split(",")]
    n_tasks = args.tasks

    with tempfile.TemporaryDirectory(prefix="symfall-bench-sweep-") as tmp:
        d = Path(tmp)
        model, matched = make_model(d)
        spec = d / "sweep.toml"
        spec.write_text(f"""[defaults]
model = "{model.name}"
steps = {args.steps}
[[grid]]
family = "uniform"
superposition = "moment-matched"
seed = {{ start = 0, count = {n_tasks} }}
""")
        print(f"{n_tasks} tasks of {args.steps} steps; {os.cpu_count()} CPUs "
              f"({len(os.sched_getaffinity(0))} usable); best of {args.repeat} interleaved rounds")
        best: dict[str, float] = {}
        startup: dict[int, float] = {}
        agree = True
        for r in range(args.repeat):
            plain_s, plain = plain_loop(matched, n_tasks, args.steps)
            times = {"plain": plain_s}
            for n in (k for k in counts if k > 1):
                times[f"raw{n}"], stats = raw_processes(matched, n_tasks, args.steps, n)
                agree &= same(stats, plain)
            for n in counts:
                up, times[f"sweep{n}"], stats = sweep(spec, d / f"results-{r}-{n}.parquet", n)
                startup[n] = min(up, startup.get(n, up))
                agree &= same(stats, plain)
            print(f"round {r + 1}: " + ", ".join(f"{k} {v:.2f} s" for k, v in times.items()))
            for k, v in times.items():
                best[k] = min(v, best.get(k, v))

        def rate(name):
            return n_tasks / best[name]

        print(f"plain loop (simulate + pattern_statistics, one process): {best['plain']:.2f} s, "
              f"{rate('plain'):.2f} tasks/s, {1000 * best['plain'] / n_tasks:.1f} ms/task")
        for n in (k for k in counts if k > 1):
            print(f"raw processes, {n}: {best[f'raw{n}']:.2f} s, {rate(f'raw{n}'):.2f} tasks/s, "
                  f"speed-up {rate(f'raw{n}') / rate('plain'):.2f} over one process "
                  "(this machine's ceiling)")
        for n in counts:
            print(f"sweep, {n} worker{'s' if n > 1 else ''}: {best[f'sweep{n}']:.2f} s, "
                  f"{rate(f'sweep{n}'):.2f} tasks/s (cluster start-up {startup[n]:.2f} s, "
                  "not included)")
        if 1 in counts:
            over = (best["sweep1"] - best["plain"]) / n_tasks
            print(f"overhead per task, sweep with 1 worker over the plain loop: "
                  f"{1000 * over:.2f} ms ({100 * over / (best['plain'] / n_tasks):.1f} %)")
        if 1 in counts and 2 in counts:
            speedup = rate("sweep2") / rate("sweep1")
            print(f"speed-up 2 workers / 1 worker: {speedup:.2f} (target >= 1.7: "
                  f"{'met' if speedup >= 1.7 else 'NOT met'}; raw processes on this machine: "
                  f"{rate('raw2') / rate('plain'):.2f})")
        print(f"same statistics in every run (1e-12 relative): {'yes' if agree else 'NO'}")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
