"""``symfall codegen``: a model's simulator as standalone C (no Python, no CasADi).

``symfall codegen MODEL.json -o DIR [--discretisation paper|consistent] [--with-stats]`` writes
into DIR the CasADi-generated coefficient function and step with the driver loop
(``symfall_kernel.c``), the headers, the model's parameters (``symfall_model.h``), an example
``main.c`` and a ``Makefile``; the same model gives the same files, byte for byte.  With
``--with-stats`` the kernel also carries the pattern statistics in one streaming pass
(``symfall_run_stats``, declared in ``symfall_stats.h``).  Build and run:

    cc -std=c99 -Wall -Wextra -Werror -O2 *.c -lm -o example
    ./example N SEED

prints N velocities, one per line, identical to
``symfall simulate MODEL.json --steps N --seed SEED --backend c``.
"""

from __future__ import annotations

import argparse
import sys

DESCRIPTION = __doc__


def register(subparsers) -> None:
    """Add the ``codegen`` sub-command."""
    p = subparsers.add_parser(
        "codegen", help="export a model's simulator as standalone C",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model_file", metavar="MODEL.json", help="model file with a mixture")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="directory to write (created if missing)")
    p.add_argument("--discretisation", choices=("paper", "consistent"), default=None,
                   help="overrides the model's (ε is solved again if needed)")
    p.add_argument("--with-stats", action="store_true",
                   help="also export the pattern statistics (symfall_run_stats, symfall_stats.h)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``symfall codegen``."""
    from ..simulation.export import export_c
    from ..model import load_model

    model = load_model(args.model_file)
    paths = export_c(model, args.output, args.discretisation, source=args.model_file,
                     with_stats=args.with_stats)
    print(f"wrote {len(paths)} files to {args.output}: "
          + ", ".join(p.name for p in paths), file=sys.stderr)
    return 0
