"""``symfall patterns``: pattern statistics of a trajectory.

``symfall patterns [TRAJ] [--json] [-o OUT.json] [--threshold V] [--model MODEL.json]
[--noise-sd S] [--min-dwell D] [--windows W] [--chunk C]``

TRAJ is a ``.npy`` (shape (N,) or (M, N), read memory-mapped in chunks) or a ``.csv`` (one
trajectory per column, or the ``v`` column of a ``t,v`` series), e.g. written by
``symfall simulate``; default: the shipped benchmark series.  Prints mean, variance,
autocorrelation to lag 10, the share of time above the split threshold (sudden accelerations),
the rate (per 1000 steps) and mean duration (steps) of those excursions, the Wasserstein-1
distance to the target distribution, and the spread across windows and across runs.  With
``--model``, the threshold defaults to the model's ``parts.threshold`` and the target is its
``mixture``; otherwise the threshold is Otsu's.

The burst rate and mean duration are the statistic robust to tracking noise
(:func:`symfall.patterns.bursts.burst_runs`): hysteresis about the threshold with the band
2 σ_e, σ_e the sd of the velocity reading's noise (``--noise-sd``, default the model's fitted
tracking noise, else 0), and a minimum dwell of ``--min-dwell`` steps (default 3).  The plain
single-threshold runs, which count the noise's crossings, are printed beside them as
*excursions*.
"""

from __future__ import annotations

import argparse

DESCRIPTION = __doc__
#: The default ``--min-dwell`` (:data:`symfall.patterns.bursts.MIN_DWELL`, kept here so that
#: the parser is built without importing numpy).
MIN_DWELL_DEFAULT = 3


def register(subparsers) -> None:
    """Add the ``patterns`` sub-command."""
    p = subparsers.add_parser(
        "patterns", help="pattern statistics of a trajectory (level, memory, sudden accelerations, W1)",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("traj", nargs="?", metavar="TRAJ",
                   help=".npy or .csv trajectory (default: the shipped benchmark series)")
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")
    p.add_argument("-o", "--output", metavar="OUT.json", help="also write the JSON here (atomically)")
    p.add_argument("--threshold", type=float, metavar="V",
                   help="split threshold (velocity); default the model's parts.threshold, else Otsu's")
    p.add_argument("--model", metavar="MODEL.json",
                   help="model file: its parts.threshold and its mixture (the W1 target)")
    p.add_argument("--noise-sd", type=float, metavar="S",
                   help="sd of the velocity reading's tracking noise (velocity units): the bursts' "
                        "hysteresis band is 2 S; default the model's fitted noise, else 0")
    p.add_argument("--min-dwell", type=int, default=MIN_DWELL_DEFAULT, metavar="D",
                   help=f"minimum dwell of a burst or a gap (steps; default {MIN_DWELL_DEFAULT})")
    p.add_argument("--windows", type=int, default=9, metavar="W",
                   help="consecutive windows per trajectory for the long-time spread (default 9)")
    p.add_argument("--chunk", type=int, default=1 << 20, metavar="C",
                   help="samples read at a time (bounds the memory; default 1048576)")
    p.set_defaults(func=run)


def _model_inputs(path):
    """(threshold, W1 target, velocity noise sd σ_e) of a model file."""
    from ..errors import SymfallError
    from ..model import load_model
    from ..patterns.bursts import velocity_noise_sd

    model = load_model(path)
    sd = velocity_noise_sd(model)
    thr = model.parts.get("threshold") if isinstance(model.parts, dict) else None
    target = None
    mixture = model.mixture
    if mixture is not None:
        from ..mixtures.superposition import superposition_from_dict

        target = superposition_from_dict(mixture)
    if thr is None and target is None:
        raise SymfallError(f"{path} has neither parts.threshold nor a mixture")
    return thr, target, sd


def format_text(stats) -> str:
    """The statistics as a few lines a person reads at a glance."""
    d = stats.to_dict()

    def g(x, fmt=".4g"):
        return "n/a" if x is None else format(x, fmt)

    acf = " ".join(g(x, ".3f") for x in d["acf"][1:])
    lines = [
        f"trajectories: {d['runs']} x {d['steps']} steps",
        f"mean {g(d['mean'])}   variance {g(d['variance'])}",
        f"acf lags 1-{len(d['acf']) - 1}: {acf}",
        f"threshold {g(d['threshold'])} ({d['threshold_rule']}): share above {g(d['share_above'])}, "
        f"{d['excursions']} excursions, {g(d['excursion_rate_per_1000_steps'])} per 1000 steps, "
        f"mean duration {g(d['excursion_mean_duration_steps'])} steps (plain: every crossing)",
        f"bursts (hysteresis band {g(d['burst_band'])}, minimum dwell {d['burst_min_dwell']} "
        f"steps): {d['bursts']}, {g(d['burst_rate_per_1000_steps'])} per 1000 steps, "
        f"mean duration {g(d['burst_mean_duration_steps'])} steps",
        f"W1 to target: {g(d['w1'])}" + ("" if d["w1"] is None
                                          else f" (grid error <= {g(2 * d['w1_bin_width'], '.2g')})"),
        f"spread over {d['windows']} windows (std): mean {g(d['window_spread']['mean'])}, "
        f"variance {g(d['window_spread']['variance'])}, share above {g(d['window_spread']['share_above'])}",
    ]
    if d["run_spread"] is not None:
        r = d["run_spread"]
        lines.append(f"spread over runs (std): mean {g(r['mean'])}, variance {g(r['variance'])}, "
                     f"share above {g(r['share_above'])}, lag-1 acf {g(r['lag1'])}")
    return "\n".join(lines)


def run(args) -> int:
    """Run ``symfall patterns``."""
    import json

    from ..io import atomic_write_json
    from ..patterns.bursts import robust_band
    from ..patterns.statistics import pattern_statistics

    traj = args.traj
    if traj is None:
        from ..series.synthetic import benchmark_path

        traj = benchmark_path()
    threshold, target, rule, sd = args.threshold, None, None, args.noise_sd
    if args.model is not None:
        model_thr, target, model_sd = _model_inputs(args.model)
        if threshold is None and model_thr is not None:
            threshold, rule = model_thr, "model"
        sd = model_sd if sd is None else sd
    band = robust_band(0.0 if sd is None else sd)
    stats = pattern_statistics(traj, threshold=threshold, target=target, windows=args.windows,
                               chunk=args.chunk, threshold_rule=rule, burst_band=band,
                               burst_min_dwell=args.min_dwell)
    d = stats.to_dict()
    d["source"] = str(traj)
    if args.output:
        atomic_write_json(args.output, d)
    print(json.dumps(d, indent=2) if args.json else format_text(stats))
    return 0
