"""``symfall campaign``: many data files and conditions fitted in parallel on Dask, compared in
one report.

``symfall campaign SPEC.toml -o DIR [--workers N] [--scheduler ADDRESS] [--dry-run]
[--no-progress]``

SPEC.toml (docs/campaigns.md) lists ``[[run]]`` tables, each with ``data = "FILE"`` (relative to
the spec), its reading options under the names ``symfall fit`` uses (``position_col``, ``fps``,
``scale``, ``group``, ``trim``, …; ``tracking_noise`` when it was measured) and the conditions of
the experiment as free keys (``fluid = "CPyCl"``, ``concentration_mM = 60``, ``ball_mm = 3``);
``[defaults]`` gives what every run shares, including the settings (``family``, ``steps``,
``seed``, ``burst_runs``, ``burst_steps``, ``replicates``).  The whole spec is checked first: a
bad spec is one error line, exit status 2, nothing written.

Every run is fitted with the default method (the tracking noise estimated and removed), matched
(the moment-matched superposition, iid and regime-switching noise), simulated, and its pattern
and burst statistics computed, as a Dask task: on a local cluster (one single-threaded worker
process per core, ``--workers N``) or an existing one (``--scheduler tcp://HOST:8786``).  Each
run's row is written into DIR once, atomically, as it finishes; a rerun does only the runs
without a row (and those that failed).  At the end DIR holds campaign.parquet and campaign.csv
(one row a run), campaign.md and campaign.html (each parameter against each varied condition,
the runs that failed and why), figures/ and models/.  Exit status 0 when every run has a fitted
row, 1 when some failed or are not admissible, 2 for bad input, 130 on Ctrl-C (the rows written
stay).

Needs the optional extra: pip install 'symfall[distributed]'.
"""

from __future__ import annotations

import argparse
import sys

from ..checks import integer
from .arguments import add_cluster_arguments

DESCRIPTION = __doc__


def register(subparsers) -> None:
    """Add the ``campaign`` sub-command."""
    p = subparsers.add_parser(
        "campaign", help="fit, match and simulate many data files on Dask; one report",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", metavar="SPEC.toml", help="the campaign spec (TOML)")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="the campaign's folder (new, or one a campaign wrote: it is resumed)")
    add_cluster_arguments(p)
    p.add_argument("--dry-run", action="store_true",
                   help="check the spec and the folder, say how many runs would run, stop")
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``symfall campaign``; returns the exit status."""
    from ..campaign.driver import pending_runs, run_campaign
    from ..campaign.folder import CampaignFolder
    from ..campaign.spec import load_spec
    from ..sweep.driver import require_dask

    require_dask()
    if args.workers is not None:
        integer(args.workers, "--workers", 1)
    spec = load_spec(args.spec)
    if args.dry_run:  # (a folder that does not exist is not created)
        with CampaignFolder(args.output, keys=[r.key for r in spec.runs],
                            write=False) as folder:
            todo = len(pending_runs(spec, folder.records()))
        print(f"{_runs(len(spec.runs))}: {len(spec.runs) - todo} done in {args.output}, "
              f"{todo} to run")
        return 0
    result = run_campaign(spec, args.output, scheduler=args.scheduler, workers=args.workers,
                          progress=not args.no_progress)
    if not args.no_progress:
        earlier = result.skipped
        print(f"symfall campaign: {_runs(result.total)}: {result.ran} made now"
              + (f", {earlier} found done" if earlier else "")
              + f"; {result.failed} failed, {result.inadmissible} not admissible "
              f"({result.wall_s:.1f} s); report {args.output}/campaign.html", file=sys.stderr)
    if result.failed or result.inadmissible:
        print(f"symfall: {result.failed + result.inadmissible} of {result.total} runs have no "
              f"fitted model (why: {args.output}/campaign.md, section 4)", file=sys.stderr)
        return 1
    return 0


def _runs(n: int) -> str:
    """``1 run``, ``2 runs``."""
    return f"{n} run{'' if n == 1 else 's'}"
