"""``symfall predict MODEL.json DATA --steps H [-o OUT.csv|OUT.npy]``: the fitted model's forecast.

The model's Kalman filter (:mod:`symfall.learning.kalman`: the likelihood's recursion φ1, φ2, its
drive σ_u² with the memory κ, r, under the tracking noise σ as the model's data were read, around
v̄) runs over each trajectory of DATA, read with the options of ``symfall fit``, and forecasts the
observed velocity 1 … H steps ahead of every sample: the model's conditional mean given the
trajectory up to that sample.  ``--tracking-noise LEVEL`` replaces the model's fitted noise
level by a measured one (``none``: no noise, and no floor near the Nyquist frequency: the data
taken for the motion itself).

Printed: the RMSE one step and H steps ahead on the file, beside the naive predictors (the
model's mean v̄, the last value), in the data's velocity unit.  ``-o`` writes the forecasts
atomically: ``.npy`` an array (n, H), row i the velocities h = 1 … H steps after sample i;
``.csv`` a header ``t,group,v,h1,…,hH`` (``group`` only with groups) and one row a sample,
``%.17g``.
"""

from __future__ import annotations

import argparse
import io

from ..errors import SymfallError
from .arguments import add_input_arguments, print_input_line, read_options
from .simulate import FLOAT_FORMAT  # the simulator's number format: round-trips a double

DESCRIPTION = __doc__


def register(subparsers) -> None:
    """Add the ``predict`` sub-command."""
    p = subparsers.add_parser(
        "predict", help="forecast a series with the fitted model's Kalman filter",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model_file", metavar="MODEL.json",
                   help="model file of symfall fit (its likelihood's parameters)")
    p.add_argument("data", metavar="DATA", help="velocity or position series, read as by fit")
    p.add_argument("--steps", "-n", type=int, default=10, metavar="H",
                   help="forecast horizon in steps (samples), H >= 1 (default 10)")
    p.add_argument("-o", "--output", default=None, metavar="OUT",
                   help="write the forecasts to OUT.npy (n, H) or OUT.csv")
    p.add_argument("--tracking-noise", metavar="auto|none|LEVEL", default="auto",
                   help="the tracking noise the filter assumes: auto (default: the model's "
                        "fitted level), none, or a measured level such as 0.3px or 0.004cm "
                        "(positions), 0.08cm/s (velocities)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    add_input_arguments(p)
    p.set_defaults(func=run)


def format_csv(series, pred) -> str:
    """CSV of the forecasts: ``t,group,v,h1,…`` (``group`` with groups only), ``%.17g``."""
    groups = bool(series.groups)
    head = ["t", *(["group"] if groups else []), "v", *(f"h{h + 1}" for h in range(pred.shape[1]))]
    buf = io.StringIO()
    buf.write(",".join(head) + "\n")
    for i, row in enumerate(pred.tolist()):
        lead = [FLOAT_FORMAT % series.t[i]]
        if groups:
            lead.append(str(series.groups[series.group_index[i]]))
        lead.append(FLOAT_FORMAT % series.v[i])
        buf.write(",".join(lead + [FLOAT_FORMAT % x for x in row]) + "\n")
    return buf.getvalue()


def format_scores(scores: dict) -> str:
    """The RMSE table: 1 step and H steps ahead, the model beside the mean and the last value."""
    H, unit = scores["steps"], scores["unit"] or "velocity unit"
    horizons = sorted({1, H})
    lines = [f"forecast RMSE [{unit}] over each trajectory's origins (measurement "
             f"{scores['measurement']}):",
             f"  {'predictor':<24}" + "".join(f"{f'{h} step' + ('s' if h > 1 else ''):>12}"
                                              for h in horizons)]
    names = {"model": "symfall (Kalman filter)", "mean": "mean (model's vbar)",
             "last": "last value"}
    for key, name in names.items():
        lines.append(f"  {name:<24}" + "".join(f"{scores['rmse'][key][h - 1]:>12.5g}"
                                             for h in horizons))
    lines.append(f"  {'model innovation sd':<24}" + "".join(
        f"{scores['innovation_sd'][h - 1]:>12.5g}" for h in horizons))
    lines.append("  pairs (origin, target): " + ", ".join(
        f"{scores['pairs'][h - 1]} at {h}" for h in horizons))
    return "\n".join(lines)


def run(args) -> int:
    """Run ``symfall predict``."""
    import numpy as np

    from ..checks import integer
    from ..io import atomic_write, atomic_write_text, check_output_file
    from ..learning.kalman import forecast_scores, model_state_space
    from ..model import load_model
    from ..series.noise import given_sigma, parse_tracking_noise
    from ..series.reading import read_series

    steps = integer(args.steps, "--steps", 1)
    out = args.output
    if out is not None and not out.lower().endswith((".npy", ".csv")):
        raise SymfallError(f"cannot tell the format of {out}: use a .npy or .csv extension")
    options = read_options(args)
    spec = parse_tracking_noise(args.tracking_noise)
    model = load_model(args.model_file)
    ss = model_state_space(model)
    series = read_series(args.data, **options)
    if spec.mode != "auto":
        sigma = 0.0 if spec.mode == "none" else given_sigma(spec, series, ss.measurement)[0]
        ss = model_state_space(model, sigma**2, floor=spec.mode != "none")
    if out is not None:
        check_output_file(out)  # before the work: the data or the model file is refused
    scores = forecast_scores(ss, series, steps)
    if out is not None:
        pred = scores["forecast"]
        if out.lower().endswith(".npy"):
            atomic_write(out, lambda fh: np.save(fh, pred))
        else:
            atomic_write_text(out, format_csv(series, pred))
    quiet = args.quiet or getattr(args, "global_quiet", False)
    print_input_line(series, quiet)
    if not args.quiet:
        print(format_scores(scores))
    return 0
