"""``symfall sweep``: a grid or list of simulations with pattern statistics, on Dask.

``symfall sweep SWEEP.toml -o RESULTS.parquet|RESULTS.csv [--scheduler ADDRESS] [--workers N]
[--chunk C] [--batch K] [--dry-run] [--no-progress]``

SWEEP.toml (docs/sweeps.md; example docs/sweep-example.toml) lists tasks: ``[[grid]]`` tables
expand to the cartesian product of their lists, ``[[task]]`` tables are single tasks, over model
files (paths relative to the spec), families, superpositions (moment-matched, rule-of-thumb,
model), overrides of ω², λ, c, d, ε, initial values, seeds, steps, burn-in and discretisation.
The whole spec is checked first: a bad spec is one error line, exit status 2, nothing written.

Each task simulates the recursion with the C kernel, in chunks, and computes the pattern
statistics; its row (inputs, statistics, status, error, wall time, worker) is written as it
completes, keyed by the SHA-256 of its inputs.  A rerun with the same RESULTS skips the tasks
already done (failed ones are run again).  By default the tasks run on a local Dask cluster, one
single-threaded worker process per core (``--workers N`` to change); ``--scheduler
tcp://HOST:8786`` submits them to an existing cluster instead.  A progress line (done, running,
failed, rate) is drawn on stderr and a summary table printed at the end.  Exit status 0 when
every task succeeded, 1 when some failed ("N of M tasks failed"), 2 for bad input.

Needs the optional extra: pip install 'symfall[distributed]'.
"""

from __future__ import annotations

import argparse
import sys

from ..checks import integer
from .arguments import add_cluster_arguments

DESCRIPTION = __doc__


def register(subparsers) -> None:
    """Add the ``sweep`` sub-command."""
    p = subparsers.add_parser(
        "sweep", help="run a grid or list of simulations with pattern statistics on Dask",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", metavar="SWEEP.toml", help="the sweep spec (TOML)")
    p.add_argument("-o", "--output", required=True, metavar="RESULTS",
                   help="results: RESULTS.parquet (a directory of part files) or RESULTS.csv")
    add_cluster_arguments(p)
    p.add_argument("--chunk", type=int, default=1 << 20, metavar="C",
                   help="steps simulated and samples summarised at a time (bounds each task's "
                        "memory; default 1048576)")
    p.add_argument("--batch", type=int, default=None, metavar="K",
                   help="tasks per Dask task (default: about 4e6 steps of work, at least 8 "
                        "per worker thread); a batch's rows are written when it completes")
    p.add_argument("--dry-run", action="store_true",
                   help="check the spec and the results, print how many tasks would run, stop")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress line and no summary table")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``symfall sweep``; returns the exit status."""
    from .. import sweep as sw

    sw.require_dask()
    if args.workers is not None:
        integer(args.workers, "--workers", 1)
    integer(args.chunk, "--chunk", 1)
    if args.batch is not None:
        integer(args.batch, "--batch", 1)
    spec = sw.load_spec(args.spec)
    if args.dry_run:
        store = sw.open_store(args.output)
        done = {r["key"] for r in store.rows() if r["status"] == "ok"}
        todo = sum(1 for t in spec.tasks if t.key not in done)
        merged = f" ({spec.duplicates} duplicates merged)" if spec.duplicates else ""
        print(f"{len(spec.tasks)} tasks{merged}: {len(spec.tasks) - todo} done in "
              f"{args.output}, {todo} to run")
        return 0
    result = sw.run_sweep(spec, args.output, scheduler=args.scheduler, workers=args.workers,
                          chunk=args.chunk, batch=args.batch,
                          progress=not args.no_progress)
    if result.failed:
        print(f"symfall: {result.failed} of {result.total} tasks failed (their errors are in "
              f"the error column of {args.output})", file=sys.stderr)
        return 1
    return 0
