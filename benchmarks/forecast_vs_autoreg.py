"""Benchmark: the fitted model's forecast (``symfall.forecast``, its Kalman filter) against
statsmodels' AutoReg, out of sample.

The shipped benchmark series (``symfall/data/benchmark.csv``, what ``symfall report`` reads by
default) is cut at 70 %: symfall fits its default model (the recursion's likelihood with the
tracking noise, ``replicates=0``, ``chain="none"``: the forecast uses neither) on the first part,
AutoReg its order p by Akaike's criterion (``ar_select_order``, lags up to ``--maxlag``, with a
constant) and then its coefficients by least squares on the same part.  Both forecast from every
origin t of the last 30 % whose target t + h lies there too, each conditioning on the whole
series up to t (the filter runs from the series' start; AutoReg reads its p last values); the
RMSE [cm/s] of h = 1 and h = 10 steps is printed beside the naive predictors, the mean of the
fit part and the last value.  ``--positions SIGMA_CM``: the same motion read as positions
z_n = Σ v dt with white tracking noise of SIGMA_CM cm, differenced by symfall's reader (the
model's measurement "position": its noise correlated at lag 2), both sides on those velocities.

AutoReg here is :mod:`symfall.report.forecast_check`'s, the report's yardstick: the AR(p) by
least squares in numpy, whose p and forecasts are statsmodels' ``AutoReg`` / ``ar_select_order``
to 1e-9 (tests/report/test_forecast_check.py); with statsmodels installed the benchmark prints
its own choice of p beside it.  Measured (2 cores): symfall 0.1617 / 0.8138 cm/s at 1 / 10
steps, AutoReg(p = 28) 0.1609 / 0.8015, the mean 1.248, the last value 0.181 / 1.002; read as
positions (``--positions 0.00125``, 0.1 px) symfall 0.1088 / 0.8121, AutoReg(p = 60) 0.1077 /
0.7804.

Usage::

    python benchmarks/forecast_vs_autoreg.py [--split 0.7] [--maxlag 60] [--steps 10]
                                             [--positions SIGMA_CM [--seed S]]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--split", type=float, default=0.7, help="share fitted (default 0.7)")
    parser.add_argument("--maxlag", type=int, default=60, help="AutoReg's largest p (60)")
    parser.add_argument("--steps", type=int, default=10, help="the longer horizon (10)")
    parser.add_argument("--positions", type=float, default=None, metavar="SIGMA_CM",
                        help="read the motion as positions z_n = sum v dt with white tracking "
                             "noise of SIGMA_CM cm, differenced by symfall (default: velocities)")
    parser.add_argument("--seed", type=int, default=0, help="seed of that noise (0)")
    args = parser.parse_args(argv)
    import symfall
    from symfall.report.forecast_check import forecast_numbers
    from symfall.series.arrays import series_from_arrays
    from symfall.series.positions import series_from_positions

    series = symfall.read_series(symfall.benchmark_path())
    positions = None
    if args.positions is not None:
        rng = np.random.Generator(np.random.PCG64(args.seed))
        z = np.cumsum(series.v) * series.dt + args.positions * rng.standard_normal(series.n)
        positions = (np.asarray(series.t), z)
        series = series_from_positions(*positions, unit="cm", sign="keep")
    y, n = np.asarray(series.v, dtype=float), series.n
    cut = int(round(args.split * n))
    H = args.steps
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if positions is None:
            part = series_from_arrays(series.t[:cut], y[:cut], sign="keep",
                                      velocity_unit=series.velocity_unit)
        else:  # the positions whose central differences are y[:cut]
            part = series_from_positions(*(a[:cut + 2] for a in positions), unit="cm",
                                         sign="keep")
        model = symfall.estimate(part, replicates=0, chain="none").model
    fit_s = time.perf_counter() - start
    pr = forecast_numbers(series, model, args.split, H, args.maxlag)
    p, rm = pr["autoreg_order"], pr["rmse"]
    lik = model.extra["estimators"]["likelihood"]
    how = "velocities" if positions is None else (
        f"positions with {args.positions:g} cm of white noise (seed {args.seed}), differenced")
    print(f"shipped benchmark read as {how}: {n} samples, dt {series.dt:.4g} s; fitted on the first "
          f"{cut} ({args.split:.0%}), judged on {pr['origins']} origins of the last {n - cut}")
    print(f"symfall: measurement {lik['measurement']}, drive "
          f"{'with memory' if lik['drive'].get('memory') else 'iid'} (fit {fit_s:.1f} s); "
          f"AutoReg: p = {p} by AIC (maxlag {args.maxlag}){_statsmodels_order(y[:cut], args)}")
    print(f"{'RMSE [' + series.velocity_unit + ']':<28}{'1 step':>10}{f'{H} steps':>10}")
    for key, name in (("model", "symfall (Kalman filter)"), ("autoreg", f"AutoReg(p={p})"),
                      ("mean", "mean of the fit part"), ("last", "last value")):
        print(f"{name:<28}{rm[key]['1']:>10.4f}{rm[key][str(H)]:>10.4f}")
    ratio = pr["ratio_to_autoreg"]
    print(f"symfall / AutoReg: {ratio['1']:.3f} at 1 step, {ratio[str(H)]:.3f} at {H} steps")
    return 0


def _statsmodels_order(train: np.ndarray, args) -> str:
    """statsmodels' own choice of p on the fit part, beside symfall's (the same by
    tests/report/test_forecast_check.py), or a note that statsmodels is not installed."""
    try:
        from statsmodels.tsa.ar_model import ar_select_order
    except ImportError:
        return "; statsmodels not installed: its own p not checked"
    lags = ar_select_order(train, maxlag=args.maxlag, ic="aic", trend="c").ar_lags
    return f"; statsmodels' ar_select_order: p = {max(lags) if lags else 0}"


if __name__ == "__main__":
    sys.exit(main())
