"""``symfall fit DATA -o MODEL.json``: learn the ADE from a velocity series, write the model file.

Exit status 0 when the model is admissible, 3 when the fit cannot drive the recursion (the model
file is still written, with ``"admissible": false`` and the reason), 2 for bad input (nothing is
written).
"""

from __future__ import annotations

import argparse

from ..vocabulary import DEFAULT_ALPHA_RATIO, PATH_POINTS, PATH_RATIO
from .arguments import add_input_arguments, print_input_line, read_options

DESCRIPTION = """\
Fit the paper's soft-Lasso model to a velocity or position series and write the model file
(schema symfall.model/1, docs/model-file.md), with 95% intervals and what the data do not
determine.  Two estimators run on the same data (docs/paper.md sections 8 and 9):
- likelihood (the model by default): the recursion (newmain) fitted by its Whittle likelihood,
  the tracking noise level in it: epsilon and omega^2 + epsilon*lambda from the motion's
  dynamics, lambda the recursion's own, k^2 from the variance identity, within the paper's
  admissible region (on its boundary, with a likelihood-ratio test, when the data's dynamics
  lie outside);
- paper: the quadric ADE (model-equation), by default the four terms v, v'', v v'', v''^2 by least
  squares with beta9 = 1 and E zeta = 0 on plain differences in step units, the completed square
  (omega^2, c, d, k^2) and epsilon from the epsilon equation, with the moments corrected for the
  white tracking noise estimated from the series (--tracking-noise auto).
The velocity distribution is split in two parts, stationarity tested.
"""

EPILOG = f"""\
tracking noise: auto (estimated from the high-frequency spectrum of the positions, or of the
velocities, with its standard error carried into every interval), none (the plain estimator),
or a level measured on a recording of a still ball with its unit: 0.3px or 0.004cm for
positions (--position-col), 0.08cm/s for velocities.  Parameters the data do not determine
(the tracking noise swamps v'') are named in the output.
terms all: the nine-term L1 fit (cvxpy) with the adaptive penalty alpha sum |b_j|/|b_j(LS)|
(units-free); alpha: a number >= 0, 'path' ({PATH_POINTS} values from alpha_max down to
{PATH_RATIO:g} alpha_max, minimum BIC), or the default {DEFAULT_ALPHA_RATIO:g} alpha_max.  The
selected model's coefficients are then refitted by least squares on the selected support (--debias, the default for a penalised fit: the penalty
selects, the refit estimates; on a series of a known ADE the penalised coefficients are 39-64% of
the true ones, the refit's within 0.11%), with 95% intervals (intervals.coefficients, the block
bootstrap's replicates, conditional on the support); --no-debias keeps the penalised ones.  A
nine-term fit that keeps terms outside the four takes omega^2, c, d, k^2 from the least-squares
refit on those four (with a warning).
Exit status: 0 admissible model, 3 inadmissible model (file written, reason given: only with
--estimator paper, or when the likelihood cannot be fitted), 2 bad input.
Reading: the columns, units, groups, frames, positions and trimming are in docs/input-format.md;
what was read is printed on stderr ('symfall: read ...') and recorded in the model's data.input.

Examples:
  symfall fit drops.csv -o model.json                       (columns t, v; or time_ms, v_cm_s, drop)
  symfall fit drops.csv --trim auto -o model.json           (drop each group's release transient)
  symfall fit tracker.csv --position-col y --fps 50 --scale 0.0125cm -o model.json
                                                            (Tracker frame,y in pixels of 0.0125 cm)
  symfall fit tracker.csv --position-col y --fps 50 --scale 0.0125cm --tracking-noise 0.3px -o m.json
                                                            (static error measured on a still ball)
"""


def add_fit_arguments(p) -> None:
    """The fit's options (``fit`` and ``report``), defaults from FitOptions (written once)."""
    from ..learning.options import CHAINS, ESTIMATORS, VELOCITY_FROM, FitOptions

    d = FitOptions()
    have = {o for a in p._actions for o in a.option_strings}
    f = p.add_argument_group("fit")
    add = (lambda option, **kw: None if option in have else f.add_argument(option, **kw))
    add("--tracking-noise", metavar="auto|none|LEVEL", default=d.tracking_noise,
                   help="white tracking noise removed from the moments: auto (default, "
                        "estimated), none, or a measured level such as 0.3px, 0.004cm, 0.08cm/s")
    add("--terms", choices=("paper", "all"), default=d.terms,
                   help="the paper's four terms (default) or all nine library terms")
    add("--alpha", metavar="A|path", default=d.alpha,
                   help="L1 weight of the nine-term fit (see below; the four terms: 0)")
    add("--constraint", choices=("soft-lasso", "none"), default=d.constraint,
                   help="soft-lasso (default): E zeta = 0, the soft Lasso's premise "
                        "(docs/paper.md section 2); none: the plain least squares")
    add("--smooth", metavar="WINDOW,ORDER", default=None,
                   help="Savitzky-Golay smoothing before differencing (with --tracking-noise none)")
    add("--standardize", action="store_true",
                   help="penalize coefficients of unit-RMS columns (instead of the adaptive weights)")
    add("--debias", action=argparse.BooleanOptionalAction, default=d.debias,
                   help="refit least squares on the selected support, the selected model's "
                        "coefficients unbiased, with 95%% intervals (default for a penalised "
                        "fit, --terms all; at --alpha 0 the fit is least squares already); "
                        "--no-debias keeps the penalised, shrunken coefficients")
    add("--split", metavar="mixture|otsu|V", default=None,
                   help="the two-part split: a Gaussian mixture started from Otsu's threshold "
                        "(default), Otsu's threshold alone, or a threshold V (velocity)")
    add("--discretisation", choices=("paper", "consistent"), default=d.discretisation,
                   help="soft-Lasso discretisation recorded for the epsilon solve (default: paper)")
    add("--chain", choices=CHAINS, default=d.chain,
                   help="the regimes' chains recorded: markov the two-state one (parts.chain), "
                        "semi-markov also the parts' dwell laws (parts.dwell, for match --drive "
                        "semi-markov), none neither (the paper's method alone, about 3x faster; "
                        f"default {d.chain})")
    add("--estimator", choices=ESTIMATORS, default=d.estimator,
                   help="whose parameters the model carries (both are fitted and shown): "
                        "likelihood (default: the recursion's likelihood with the tracking noise) "
                        "or paper (the ADE, completed square and epsilon equation)")
    add("--velocity-from", choices=VELOCITY_FROM, default=d.velocity_from,
                   help="how a velocity column was made: measured (white noise on the velocity), "
                        "positions (central differences of tracked positions, as Tracker "
                        "exports v: their noise is correlated at lag 2), or auto (default: the "
                        "reading of higher likelihood, said in the output)")
    add("--replicates", metavar="B", type=int, default=d.replicates,
                   help=f"bootstrap replicates of the 95%% intervals (default {d.replicates}; 0: none)")
    add("--seed", metavar="S", type=int, default=d.seed,
                   help=f"seed of the intervals' bootstrap (default {d.seed})")


def fit_options(args):
    """The :class:`~symfall.learning.options.FitOptions` of the parsed arguments (checked)."""
    from ..learning.options import FitOptions

    return FitOptions(terms=args.terms, alpha=args.alpha, constraint=args.constraint,
                      tracking_noise=args.tracking_noise, smooth=args.smooth,
                      standardize=args.standardize, debias=args.debias, split=args.split,
                      discretisation=args.discretisation, replicates=args.replicates,
                      seed=args.seed, chain=args.chain, estimator=args.estimator,
                      velocity_from=args.velocity_from).checked()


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
    add_fit_arguments(p)
    p.add_argument("--chunk", metavar="ROWS", type=int, default=None,
                   help="read and fit the file in chunks of ROWS rows (a file too large for "
                        "memory: 10^8 samples in under 2 GB; one uniformly sampled trajectory of "
                        "velocities; the same numbers to rounding)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


def run(args) -> int:
    """Fit, write the model atomically, print the summary; exit 3 if inadmissible."""
    from ..errors import InadmissibleError
    from ..learning.estimator import estimate
    from ..model import save_model
    from ..series.reading import read_series
    from .show import format_model

    options = fit_options(args)
    if args.chunk is not None:
        return _run_chunked(args, options)
    series = read_series(args.data, **read_options(args))
    model = estimate(series, options).model
    save_model(model, args.output)
    print_input_line(series, args.quiet or getattr(args, "global_quiet", False))
    if not args.quiet:
        print(format_model(model, args.output))
    if not model.admissible:
        raise InadmissibleError(f"the fit is not admissible: {model.reason} (model written to {args.output})")
    return 0


def _run_chunked(args, options) -> int:
    """``symfall fit --chunk ROWS``: the chunked fit (:mod:`symfall.learning.chunked`)."""
    from ..checks import integer
    from ..errors import InadmissibleError
    from ..learning.chunked import estimate_stream
    from ..model import save_model
    from ..series.streaming import open_stream
    from .show import format_model

    integer(args.chunk, "--chunk", 1 << 12)
    with open_stream(args.data, **read_options(args)) as stream:
        model = estimate_stream(stream, options, chunk=args.chunk).model
        save_model(model, args.output)
        print_input_line(stream, args.quiet or getattr(args, "global_quiet", False))
    if not args.quiet:
        print(format_model(model, args.output))
    if not model.admissible:
        raise InadmissibleError(f"the fit is not admissible: {model.reason} (model written to "
                                f"{args.output})")
    return 0
