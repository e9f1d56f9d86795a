"""``symfall report``: the main job — the whole method on one series, as a Markdown report.

``symfall report [--data CSV [--time-col T] [--velocity-col V] [--group G]] [-o DIR] [--models DIR] [--seed S] [--replicates B]
[--stats-steps N] [--stats-runs M] [--quiet]`` fits the paper's four-term ADE, derives the
parameters, builds the six superpositions of Examples 1 and 2 with their ε, simulates them with
the generated-C backend, and writes ``DIR/report.md``, ``DIR/report.json``, Figures 1–12 in
``DIR/figures/`` and the model files with their exported C in ``--models`` (default
``DIR/models``).  Default data: the shipped synthetic benchmark series.  Progress goes to stderr,
one line a stage.  Folders are replaced as a whole at the end, never left half-written; an
existing folder is replaced only when it is empty or holds a previous output (``report.json``,
``fit.json``), never a folder of other files.

Regenerate the committed output::

    symfall report -o reports/default --models models
"""

from __future__ import annotations

import argparse

DESCRIPTION = __doc__


def register(subparsers) -> None:
    """Add the ``report`` sub-command."""
    from ..report.pipeline import BOOTSTRAP_REPLICATES, DEFAULT_SEED
    from .arguments import add_max_gap_argument

    p = subparsers.add_parser(
        "report", help="the main job: fit, ε, six superpositions, simulations, Figures 1-12",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", metavar="CSV",
                   help="velocity series (columns t [s] and v); default the shipped benchmark")
    p.add_argument("--time-col", metavar="NAME", help="time column [s] (as symfall fit)")
    p.add_argument("--velocity-col", metavar="NAME", help="velocity column (as symfall fit)")
    p.add_argument("--group", metavar="NAME", help="trajectory column (as symfall fit)")
    add_max_gap_argument(p)
    p.add_argument("--constraint", choices=("soft-lasso", "none"), default="soft-lasso",
                   help="the fit's constraint: soft-lasso (default; E zeta = 0) or none")
    p.add_argument("--smooth", metavar="auto|none|WINDOW,ORDER", default="auto",
                   help="derivatives of the fit: auto (default; Savitzky-Golay chosen from the "
                        "series' own tracking-noise estimate), none (central differences) or a "
                        "window,order")
    p.add_argument("-o", "--output", metavar="DIR", default="symfall-report",
                   help="report folder (default ./symfall-report); an existing one is replaced as a "
                        "whole only if it is empty or a previous symfall output, unchanged (its "
                        "manifest), else refused")
    p.add_argument("--models", metavar="DIR", default=None,
                   help="folder for the model files and their C (default DIR/models); the same "
                        "rule as -o")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED,
                   help=f"seed of every random thing (default {DEFAULT_SEED})")
    p.add_argument("--replicates", type=int, default=BOOTSTRAP_REPLICATES,
                   help=f"bootstrap replicates (default {BOOTSTRAP_REPLICATES})")
    p.add_argument("--stats-steps", type=int, default=100_000,
                   help="steps per run of each superposition's pattern statistics (default 100000)")
    p.add_argument("--stats-runs", type=int, default=8,
                   help="runs (random initial values) per superposition (default 8)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def _smooth(text: str):
    """``--smooth``: "auto", "none" (plain differences) or "WINDOW,ORDER"."""
    from ..series.differences import parse_smooth

    return None if text.strip().lower() == "none" else parse_smooth(text)


def run(args) -> int:
    """Run ``symfall report``; returns the exit status."""
    from ..report.pipeline import run_report

    run_report(data=args.data, out_dir=args.output, models_dir=args.models, seed=args.seed,
               replicates=args.replicates, stats_steps=args.stats_steps,
               stats_runs=args.stats_runs, progress=not args.quiet, time_col=args.time_col,
               velocity_col=args.velocity_col, group_col=args.group, max_gap=args.max_gap,
               constraint=args.constraint, smooth=_smooth(args.smooth))
    return 0
