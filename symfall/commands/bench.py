"""``symfall bench``: benchmarks, printed (never timed assertions).

``symfall bench [NAME ...] [--steps N] [--repeat R] [--model MODEL.json] [--json]`` runs the
named benchmarks (default: all).  ``simulate``: ns per step of the python, casadi and c backends,
of a numpy + scipy.signal.lfilter pipeline and of a plain hand-written C loop; the first compile
and a cached load of the C kernel; two trajectories against one (see ``symfall.bench``).
"""

from __future__ import annotations

import argparse
import json

from ..errors import SymfallError

DESCRIPTION = __doc__
NAMES = ("simulate",)  # keep in step with symfall.bench.BENCHMARKS (checked at run time)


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


def run(args) -> int:
    """Run ``symfall bench``."""
    from ..simulation.bench import BENCHMARKS, run_benchmarks

    unknown = [n for n in args.names if n not in BENCHMARKS]
    if unknown:
        raise SymfallError(f"unknown benchmark {', '.join(unknown)}; choose from "
                           f"{', '.join(BENCHMARKS)}")
    if args.steps < 1000:
        raise SymfallError(f"--steps must be >= 1000, got {args.steps}")
    if args.repeat < 1:
        raise SymfallError(f"--repeat must be >= 1, got {args.repeat}")
    model = None
    if args.model is not None:
        from ..model import load_model

        model = load_model(args.model)
    results = run_benchmarks(args.names or None, steps=args.steps, repeat=args.repeat,
                             model=model)
    if args.json:
        print(json.dumps([r.to_dict() for r in results], indent=2))
    else:
        print("\n".join(r.format() for r in results))
    return 0
