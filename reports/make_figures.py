"""Draw the report's figures from model files (the same code ``symfall report`` uses).

Usage::

    python reports/make_figures.py [--models models] [-o reports/default/figures]
                                   [--figure N ...] [--data CSV] [--seed S]

``--models`` is a folder written by ``symfall report`` (``fit.json`` and the six superposition
files ``rot-wigner.json`` … ``mm-triangular.json``); the series is found from ``fit.json``'s
``data`` record (its path or, by SHA-256, the shipped benchmark) unless ``--data`` is given.
Figures: 1 the series, 2 the (v, v'') scatter, 3 the histogram, 4–9 the six simulations,
10 nine initial values, 11 6500 iterations in nine windows, 12 the pattern statistics.
With the seed of the report (``reports/default/report.json``), the figures are the report's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    from symfall.errors import SymfallError
    from symfall.report.figures import series_for_model
    from symfall.model import load_model
    from symfall.report import DEFAULT_SEED, SUPERPOSITIONS, draw_figures

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", default=str(ROOT / "models"), help="folder of the model files")
    p.add_argument("-o", "--output", default=str(ROOT / "reports" / "default" / "figures"),
                   help="folder for the PNG files (created)")
    p.add_argument("--figure", type=int, action="append", choices=range(1, 14), metavar="N",
                   help="a figure to draw, 1-13 (repeatable; default all)")
    p.add_argument("--data", help="the velocity series (default: from fit.json)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"seed (default {DEFAULT_SEED})")
    args = p.parse_args(argv)
    try:
        folder = Path(args.models)
        fit_model = load_model(folder / "fit.json")
        models = {name: load_model(folder / f"{name}.json")
                  for name, *_ in SUPERPOSITIONS if (folder / f"{name}.json").is_file()}
        series = series_for_model(fit_model, args.data)
        out = Path(args.output)
        out.mkdir(parents=True, exist_ok=True)
        drawn = draw_figures(series, fit_model, models, out, seed=args.seed,
                             which=set(args.figure) if args.figure else None)
    except SymfallError as exc:
        print(f"symfall: error: {exc}", file=sys.stderr)
        return 2
    for number, name in sorted(drawn.files.items(), key=lambda kv: int(kv[0])):
        print(f"Figure {number}: {out / Path(name).name}")
    for number, why in drawn.skipped.items():
        print(f"Figure {number}: skipped ({why})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
