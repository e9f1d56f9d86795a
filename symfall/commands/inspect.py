"""``symfall inspect DATA [reading options]``: what a fit would read from a file, without a fit.

The columns used and their units, the file's other columns, each trajectory (group) with its
rows, samples, time span, gaps and velocity range, and the read line; ``--plot FILE`` draws the
velocity against the time as read, one colour and legend entry per trajectory
(:mod:`symfall.series.inspection`, the same as ``symfall.inspect_series(...)`` in Python).  The
reading options are ``symfall fit``'s, with the same refusals: a file ``inspect`` cannot read,
the fit cannot either.
"""

from __future__ import annotations

import argparse
import json

from .arguments import add_input_arguments, read_options

DESCRIPTION = """\
Read a velocity or position series exactly as symfall fit would (the same options, the same
refusals) and print what was read, without fitting: the columns used and their units, the
file's other columns, each trajectory (a drop, a particle) with its rows as read, its samples
once resampled, its time span, its gaps (steps more than 1 % longer than the median step, the
samples missing there, the longest gap in steps) and its velocity range, then the read line.
"""

EPILOG = """\
Time in seconds, the velocity in the data's unit (after --scale and --fps).  Exit status 0 when
the file reads, 2 when it does not (one line: the error the fit would give).
Reading: the columns, units, groups, frames, positions and trimming are in docs/input-format.md.

Examples:
  symfall inspect tracks.csv --position-col y --fps 50 --scale 0.0125cm
  symfall inspect tracks.csv --position-col y --fps 50 --scale 0.0125cm --plot tracks.png
  symfall inspect drops.csv --json
"""


def register(subparsers) -> None:
    """Add the ``inspect`` sub-command."""
    p = subparsers.add_parser(
        "inspect", help="show what a data file would be read as (columns, units, groups, "
                        "gaps, velocity range), without a fit",
        description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("data", metavar="DATA",
                   help="velocity or position series (CSV, ;, tab or whitespace; # comments)")
    p.add_argument("--plot", metavar="FILE",
                   help="also draw the velocity against time, one colour per trajectory, and "
                        "its histogram (.png, .svg or .pdf)")
    p.add_argument("--json", action="store_true", help="print the inspection as JSON")
    add_input_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Read the data, print what was read, draw the plot when asked."""
    from ..series.inspection import inspect_series, plot_format

    if args.plot:
        plot_format(args.plot)  # a plot that cannot be written is refused before the reading
    info = inspect_series(args.data, **read_options(args))
    if args.plot:
        info.save_plot(args.plot)
    if args.json:
        print(json.dumps(info.to_dict(), indent=2))
    else:
        print(info.as_text())
        if args.plot:
            print(f"plot       {args.plot}")
    return 0
