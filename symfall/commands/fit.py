"""``symfall fit DATA -o MODEL.json``: learn the ADE from a velocity series, write the model file.

Exit status 0 when the model is admissible, 3 when the fit cannot drive the recursion (the model
file is still written, with ``"admissible": false`` and the reason), 2 for bad input (nothing is
written).
"""

from __future__ import annotations

import argparse

from .arguments import add_input_arguments, print_input_line, read_options

DESCRIPTION = """\
Learn the quadric ADE  b1 v + b2 v' + ... + b9 v''^2 = 0  (b9 = 1) from a velocity series with
an L1 fit (cvxpy), reformulate it as the paper's soft-Lasso model (omega^2, c, d, k^2), split the
velocity distribution in two parts, test stationarity, and write the model file
(schema symfall.model/1, see docs/model-file.md).  Derivatives are in step units
(v'_n = (v_{n+1}-v_{n-1})/2, v''_n = v_{n+1}-2v_n+v_{n-1}), within each trajectory.
"""

EPILOG = """\
alpha: a number >= 0 (absolute L1 weight), 'path' (31 log-spaced values from alpha_max down to
1e-6 alpha_max, minimum BIC on the least-squares refit of each support), or the default
1e-3 alpha_max, where alpha_max = max_j |G_j9| is the smallest alpha that zeroes every free term.
constraint: soft-lasso adds m.b = 0 (m the column means of the library), i.e. E zeta = 0; a
nine-term fit that keeps terms outside v, ddv, v*ddv, ddv^2 takes omega^2, c, d, k^2 from the
least-squares refit on those four (with a warning; the coefficients stay the nine-term fit's).
Exit status: 0 admissible model, 3 inadmissible model (file written, reason given), 2 bad input.
Reading: the columns, units, groups, frames, positions and trimming are in docs/input-format.md;
what was read is printed on stderr ('symfall: read ...') and recorded in the model's data.input.

Examples:
  symfall fit drops.csv -o model.json                       (columns t, v; or time_ms, v_cm_s, drop)
  symfall fit drops.csv --trim auto -o model.json           (drop each group's release transient)
  symfall fit tracker.csv --position-col y --fps 50 --scale 0.0125cm -o model.json
                                                            (Tracker frame,y in pixels of 0.0125 cm)
"""


def register(subparsers) -> None:
    """Add the ``fit`` sub-command."""
    p = subparsers.add_parser(
        "fit", help="learn the ADE from a velocity series and write a model file",
        description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("data", metavar="DATA", help="velocity or position series (CSV, ;, tab or whitespace; # comments)")
    p.add_argument("-o", "--output", metavar="MODEL.json", required=True, help="model file to write")
    add_input_arguments(p)
    g = p.add_argument_group("derivatives")
    g.add_argument("--smooth", metavar="auto|WINDOW,ORDER",
                   help="Savitzky-Golay smoothing of the velocity before differencing: a "
                        "window,order, or auto (chosen from the series' own white tracking-noise "
                        "estimate); with --position-col it smooths the velocity of the positions")
    f = p.add_argument_group("fit")
    f.add_argument("--alpha", metavar="A|path", default=None, help="L1 weight (see below)")
    f.add_argument("--terms", choices=("all", "paper"), default="all",
                   help="all nine library terms (default) or the paper's four (v, ddv, v*ddv, ddv^2)")
    f.add_argument("--standardize", action="store_true", help="penalize coefficients of unit-RMS columns")
    f.add_argument("--debias", action="store_true", help="refit least squares on the selected support")
    f.add_argument("--split", metavar="V", type=float, help="two-part split threshold (default: Otsu)")
    f.add_argument("--constraint", choices=("none", "soft-lasso"), default="none",
                   help="soft-lasso: also require the sample mean of Theta b to be zero, the soft "
                        "Lasso's E zeta = 0 (docs/paper.md §2); none (default): the plain fit")
    f.add_argument("--discretisation", choices=("paper", "consistent"), default="paper",
                   help="soft-Lasso discretisation recorded for the epsilon solve (default: paper)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


def run(args) -> int:
    """Fit, write the model atomically, print the summary; exit 3 if inadmissible."""
    from ..series.differences import parse_smooth
    from ..errors import InadmissibleError
    from ..learning.estimator import fit_series
    from ..model import save_model
    from ..series.reading import read_series
    from .show import format_model

    smooth = parse_smooth(args.smooth)
    series = read_series(args.data, **read_options(args))
    model = fit_series(
        series, smooth=smooth, alpha=args.alpha, terms=args.terms, standardize=args.standardize,
        debias=args.debias, split=args.split, discretisation=args.discretisation,
        constraint=args.constraint,
    )
    save_model(model, args.output)
    print_input_line(series, args.quiet or getattr(args, "global_quiet", False))
    if not args.quiet:
        print(format_model(model, args.output))
    if not model.admissible:
        raise InadmissibleError(f"the fit is not admissible: {model.reason} (model written to {args.output})")
    return 0
