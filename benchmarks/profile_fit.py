"""Where a default fit's time goes, by stage: ``symfall fit`` of one file profiled (cProfile),
each stage's inclusive time read off the profile.

The stages are functions of the one fit core (:func:`symfall.learning.estimator.estimate`); the
time of each is its cumulative time in the profile (the profiler's own overhead, about 10-30 %
on Python-heavy stages, is in every figure alike).  They nest: the likelihood's batches and its
measurement choice are parts of the likelihood, the chain is part of the parts.

Usage::

    python benchmarks/profile_fit.py FILE [--n 1000000] [-- FIT OPTIONS ...]

Without ``FILE`` (or with ``--n N``) the series of ``benchmarks/bench_fit.py`` (a stationary
AR(2) of N samples, seed 0) is written to a temporary CSV first.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: (label, module file suffix, function name) of the stages, in the order a fit runs them.
STAGES = (
    ("whole fit (symfall.cli main)", "symfall/cli.py", "main"),
    ("reading the file", "symfall/series/reading.py", "read_series"),
    ("the likelihood (default model)", "symfall/learning/estimators.py", "likelihood_stage"),
    ("  its measurement choice", "symfall/learning/estimators.py", "choose_measurement"),
    ("  its unconstrained optimum", "symfall/learning/likelihood_fit.py", "_free_optimum"),
    ("  its constrained optimum", "symfall/learning/likelihood_fit.py", "_constrained_optimum"),
    ("  its batch-means errors", "symfall/learning/likelihood_fit.py", "_batch_se"),
    ("  its profile interval", "symfall/learning/likelihood_fit.py", "_profile_upper"),
    ("the paper's estimator and the rest", "symfall/learning/estimator.py", "fit_statistics"),
    ("  the two parts and the chain", "symfall/learning/estimator.py", "_parts"),
    ("    the parts' split", "symfall/series/parts.py", "two_parts"),
    ("    the chain (EM of the switching recursion)", "symfall/learning/regimes.py",
     "fit_switching_recursion"),
    ("      its forward-backward", "symfall/series/label_hmm.py", "forward_backward"),
    ("    the chain's sojourn check", "symfall/learning/chain_sojourns.py", "sojourn_check"),
    ("  the bootstrap intervals", "symfall/learning/estimator.py", "_intervals"),
    ("  stationarity", "symfall/learning/stationarity.py", "stationarity"),
    ("writing the model file", "symfall/model/file.py", "save_model"),
)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file", nargs="?", help="a series file (default: a synthetic CSV)")
    ap.add_argument("--n", type=int, default=1_000_000, help="samples of the synthetic series")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_fit import make_series  # the same series as the whole-process benchmark

    from symfall.cli import main as symfall_main

    with tempfile.TemporaryDirectory() as tmp:
        path = args.file
        if path is None:
            t, v = make_series(args.n, 0)
            path = str(Path(tmp, "series.csv"))
            with open(path, "w") as fh:
                fh.write("t,v\n")
                np.savetxt(fh, np.column_stack([t, v]), delimiter=",", fmt="%.17g")
        prof = cProfile.Profile()
        started = time.perf_counter()
        prof.enable()
        status = symfall_main(["fit", path, "-o", str(Path(tmp, "model.json")), "-q", *extra])
        prof.disable()
        wall = time.perf_counter() - started
    if status != 0:  # symfall said why on stderr (one line); a profile of a refusal is no figure
        return status
    stats = pstats.Stats(prof).stats
    print(f"symfall fit {path if args.file else f'<{args.n} samples>'} {' '.join(extra)}: "
          f"status {status}, {wall:.2f} s under the profiler")
    print(f"{'stage':<50} {'seconds':>8} {'share':>6} {'calls':>6}")
    for label, suffix, name in STAGES:
        hits = [(cc, ct) for (file, _, fn), (cc, _, _, ct, _) in stats.items()
                if fn == name and file.replace("\\", "/").endswith(suffix)]
        if not hits:
            print(f"{label:<50} {'-':>8}")
            continue
        calls, cum = sum(h[0] for h in hits), sum(h[1] for h in hits)
        print(f"{label:<50} {cum:8.2f} {100 * cum / wall:5.0f}% {calls:6d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
