"""``symfall report``: the main job — the whole method on one series, as a Markdown report.

``symfall report [--data CSV [--time-col T] [--velocity-col V|--position-col Y] [--group G]
[--fps F] [--scale LENGTH] [--trim auto|SECONDS] …] [-o DIR] [--models DIR] [--seed S] [--replicates B]
[--tracking-noise auto|none|LEVEL] [fit options] [--stats-steps N] [--stats-runs M]
[--supports A,B,C,D] [--figures LIST] [--codegen] [--quiet]`` fits the series as ``symfall fit``
does (the same options and defaults: the paper's four terms, E ζ = 0, the tracking noise
estimated), derives the parameters, builds the six superpositions of Examples 1 and 2 with their
ε, simulates them with the generated-C backend, and writes ``DIR/report.md``, ``DIR/report.html``,
``DIR/report.json``, Figures 1–14 in ``DIR/figures/`` and the model files in ``--models``
(default ``DIR/models``; with ``--codegen`` also their simulator as C, one kernel for all, in
``models/c/``).  Default data: the shipped synthetic benchmark series, whose parts are
compared with the paper's and whose rule of thumb is the paper's (supports [1, 4] and [7, 9]);
for any other series the rule-of-thumb supports are read off its own two parts unless
``--supports`` gives them.  Progress goes to stderr, one line a stage.  Folders are replaced as a
whole at the end, never left half-written; an existing folder is replaced only when it is empty
or holds a previous output (``report.json``, ``fit.json``), never a folder of other files.

Regenerate the committed output::

    symfall report -o reports/default --models models
"""

from __future__ import annotations

import argparse

DESCRIPTION = __doc__


def register(subparsers) -> None:
    """Add the ``report`` sub-command."""
    from ..report.settings import BOOTSTRAP_REPLICATES, DEFAULT_SEED
    from .arguments import add_input_arguments
    from .fit import add_fit_arguments

    p = subparsers.add_parser(
        "report", help="the main job: fit, ε, six superpositions, simulations, Figures 1-14",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", metavar="CSV",
                   help="the series: velocities or positions against time or frames, one or "
                        "several groups (the options under 'reading the data', as symfall fit); "
                        "default the shipped benchmark")
    add_input_arguments(p, title="reading the data (with --data, as symfall fit)")
    p.add_argument("--supports", metavar="A,B,C,D", default=None,
                   help="the rule of thumb's supports [A, B] and [C, D] in the data's velocity "
                        "unit (default: the paper's [1, 4] and [7, 9] for the shipped benchmark, "
                        "else each part's central 95 %% of the data, rounded)")
    p.add_argument("--figures", metavar="LIST", default=None, type=_figure_list,
                   help="the figures to draw, e.g. 1,2,12 (default all fourteen; the pattern "
                        "statistics and what the numbers say come with Figure 12, the "
                        "persistent bursts with Figure 13, the out-of-sample comparison with "
                        "Figure 14)")
    p.add_argument("-o", "--output", metavar="DIR", default="symfall-report",
                   help="report folder (default ./symfall-report); an existing one is replaced as a "
                        "whole only if it is empty or a previous symfall output, unchanged (its "
                        "manifest), else refused")
    p.add_argument("--models", metavar="DIR", default=None,
                   help="folder for the model files (default DIR/models); the same rule as -o")
    p.add_argument("--codegen", action="store_true",
                   help="also write the superpositions' simulator as standalone C in "
                        "MODELS/c/ (one shared kernel, a parameters header per model)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED,
                   help=f"seed of every random thing, the fit's intervals included (default "
                        f"{DEFAULT_SEED}, as symfall fit)")
    p.add_argument("--replicates", type=int, default=BOOTSTRAP_REPLICATES,
                   help=f"bootstrap replicates of the fit's intervals (default "
                        f"{BOOTSTRAP_REPLICATES}, as symfall fit)")
    add_fit_arguments(p)
    p.add_argument("--stats-steps", type=int, default=100_000,
                   help="steps per run of each superposition's pattern statistics (default 100000)")
    p.add_argument("--stats-runs", type=int, default=8,
                   help="runs (random initial values) per superposition (default 8)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def _figure_list(text: str) -> set[int]:
    """``--figures 1,2,12``: figure numbers from 1 to :data:`~symfall.vocabulary.REPORT_FIGURES`."""
    from ..vocabulary import REPORT_FIGURES

    try:
        want = {int(x) for x in text.split(",") if x.strip()}
    except ValueError:
        want = set()
    if not want or not want <= set(range(1, REPORT_FIGURES + 1)):
        raise argparse.ArgumentTypeError(f"must be figure numbers from 1 to {REPORT_FIGURES}, "
                                         f"comma-separated, got {text!r}")
    return want


def run(args) -> int:
    """Run ``symfall report``; returns the exit status."""
    from ..report.pipeline import run_report
    from ..report.superpositions import parse_supports

    from .arguments import read_options
    from .fit import fit_options

    supports = parse_supports(args.supports) if args.supports is not None else None
    run_report(data=args.data, out_dir=args.output, models_dir=args.models, seed=args.seed,
               replicates=args.replicates, stats_steps=args.stats_steps,
               stats_runs=args.stats_runs, progress=not args.quiet,
               fit_options=fit_options(args), supports=supports,
               read_options=read_options(args), figures=args.figures, codegen=args.codegen)
    return 0
