"""``symfall bench``: benchmarks, printed (never timed assertions).

``symfall bench [NAME ...] [--steps N] [--repeat R] [--model MODEL.json] [--json]`` runs the
named benchmarks (default: all), each figure beside its baseline in the same run, with the
machine's load.  ``simulate``: ns per step of the python, casadi and c backends, of numpy +
scipy.signal.lfilter pipelines and of a plain hand-written C loop; the first compile and a
cached load of the C kernel; two trajectories against one; four on one thread in one call
against four calls (see ``symfall.simulation.bench``).  ``statistics``: a sweep task's statistics fused
into the simulation against the bare simulation, and ``pattern_statistics`` of an array in C
against the Python reference (``symfall.patterns.bench``; ``--steps`` / 2, at least 10⁵).
The fit and report timings are measured by ``benchmarks/bench_fit.py`` (it needs
scikit-learn) and ``benchmarks/bench_report.py`` in the repository.
"""

from __future__ import annotations

import argparse
import json

from ..errors import SymfallError

DESCRIPTION = __doc__
NAMES = ("simulate", "statistics")  # keep in step with benchmarks() (checked at run time)


def register(subparsers) -> None:
    """Add the ``bench`` sub-command."""
    p = subparsers.add_parser("bench", help="run the benchmarks and print their figures",
                              description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("names", nargs="*", metavar="NAME",
                   help=f"benchmarks to run: {', '.join(NAMES)} (default: all)")
    p.add_argument("--steps", type=int, default=2_000_000, metavar="N",
                   help="steps of the fast pipelines (default 2000000)")
    p.add_argument("--repeat", type=int, default=9, metavar="R",
                   help="best of R runs (default 9)")
    p.add_argument("--model", default=None, metavar="MODEL.json",
                   help="model with a mixture (default: a built-in demo model)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def benchmarks() -> dict:
    """name → benchmark function (options steps, repeat, model): the simulator's and the
    pattern statistics'."""
    from ..patterns.bench import bench_statistics
    from ..simulation.bench import BENCHMARKS

    def statistics(steps: int, repeat: int, model=None):
        return bench_statistics(steps=max(100_000, steps // 2), repeat=max(1, (repeat + 1) // 2),
                                model=model)

    return {**BENCHMARKS, "statistics": statistics}


def run(args) -> int:
    """Run ``symfall bench``."""
    table = benchmarks()

    unknown = [n for n in args.names if n not in table]
    if unknown:
        raise SymfallError(f"unknown benchmark {', '.join(unknown)}; choose from "
                           f"{', '.join(table)}")
    if args.steps < 1000:
        raise SymfallError(f"--steps must be >= 1000, got {args.steps}")
    if args.repeat < 1:
        raise SymfallError(f"--repeat must be >= 1, got {args.repeat}")
    model = None
    if args.model is not None:
        from ..model import load_model

        model = load_model(args.model)
    chosen = list(args.names) or list(table)
    results = [table[n](steps=args.steps, repeat=args.repeat, model=model) for n in chosen]
    if args.json:
        print(json.dumps([r.to_dict() for r in results], indent=2))
    else:
        print("\n".join(r.format() for r in results))
    return 0
