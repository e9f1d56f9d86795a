"""``symfall data``: the data sets symfall ships.

``symfall data benchmark -o FILE.csv [--seed S] [--samples N]`` writes the synthetic benchmark
series (a sphere settling in a wormlike micellar fluid; model in :mod:`symfall.series.synthetic`):
columns ``t`` (s) and ``v`` (cm/s) at 50 frames/s, after ``#`` header lines that say it is
synthetic, the model, its parameters, the seed and the symfall version.  With the default seed
and samples it reproduces the series shipped inside the package byte for byte.
``symfall data path`` prints the path of the shipped series (the default input of the commands).
``symfall data campaign -o DIR [--samples N]`` writes an example campaign
(:mod:`symfall.series.campaign_data`): the shipped series and eleven synthetic series of other
ball diameters and surfactant concentrations, with the spec ``DIR/campaign.toml`` for
``symfall campaign``.
"""

from __future__ import annotations

import argparse

DESCRIPTION = __doc__


def register(subparsers) -> None:
    """Add the ``data`` sub-command."""
    from .arguments import Parser  # parser class whose errors are one line

    p = subparsers.add_parser(
        "data", help="the shipped synthetic benchmark series (write it, locate it)",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="dataset", metavar="DATASET", parser_class=Parser)
    b = sub.add_parser(
        "benchmark", help="write the synthetic micellar settling series as CSV",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    b.add_argument("-o", "--output", required=True, metavar="FILE.csv",
                   help="output CSV (written atomically)")
    b.add_argument("--seed", type=int, default=None, metavar="S",
                   help="seed of the generator (default: the shipped series' seed)")
    b.add_argument("--samples", type=int, default=None, metavar="N",
                   help="number of samples at 50 frames/s (default: the shipped series' 40000)")
    b.set_defaults(func=run_benchmark)
    q = sub.add_parser("path", help="print the path of the shipped benchmark series")
    q.set_defaults(func=run_path)
    c = sub.add_parser(
        "campaign", help="write an example campaign: the benchmark and eleven other conditions",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="the folder to write (new, empty, or an earlier example unchanged)")
    c.add_argument("--samples", type=int, default=None, metavar="N",
                   help="samples of each generated series (default 40000)")
    c.set_defaults(func=run_campaign)
    p.set_defaults(func=run_missing)


def run_missing(args) -> int:
    from ..errors import SymfallError

    raise SymfallError("data needs a data set: `symfall data benchmark -o FILE.csv`, `symfall "
                       "data campaign -o DIR` or `symfall data path`")


def run_benchmark(args) -> int:
    from ..series import synthetic as bd

    seed = bd.BENCHMARK_SEED if args.seed is None else args.seed
    samples = bd.DEFAULT_SAMPLES if args.samples is None else args.samples
    path = bd.write_benchmark(args.output, samples=samples, seed=seed)
    print(f"wrote {path} ({samples} samples, seed {seed}; SYNTHETIC micellar settling series)")
    return 0


def run_path(args) -> int:
    from ..series.synthetic import benchmark_path

    print(benchmark_path())
    return 0


def run_campaign(args) -> int:
    from ..series import synthetic as bd
    from ..series.campaign_data import campaign_conditions, write_campaign_example

    samples = bd.DEFAULT_SAMPLES if args.samples is None else args.samples
    spec = write_campaign_example(args.output, samples)
    print(f"wrote {spec} (the shipped series and {len(campaign_conditions())} SYNTHETIC series "
          f"of {samples} samples); run it with: symfall campaign {spec} -o RESULTS")
    return 0
