"""Tutorial: from a tracker file to a soft-Lasso report, step by step.

You filmed a sphere falling through a wormlike micellar solution and tracked it with Tracker
(Open Source Physics): the export is a CSV with a metadata line ("mass A"), then the time t in
seconds and the sphere's height y in pixels, image y pointing up.  This script goes from that
file to a model file, a report and a fit in Python, with no hand preprocessing.  Run it from the
repository:

    python docs/tutorial.py                  # the full report (12 s measured on 2 cores)
    python docs/tutorial.py --quick          # small settings (a few seconds), as the tests do
    python docs/tutorial.py --data MY.csv --scale 0.01cm

Every `symfall ...` line below is printed before it runs; typed in a shell it does the same
thing.  The outputs go into the working folder (--workdir, default ./tutorial-output).
docs/input-format.md explains the input options, docs/interpretation.md what the numbers mean.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The example tracker export shipped with the tests: 600 frames at 50 frames/s, y in pixels.
TRACKER_FILE = ROOT / "tests" / "series" / "data" / "tracker-t-y.csv"


def symfall(*words: str) -> None:
    """Run one ``symfall`` command line (in this process), as a shell would."""
    from symfall.cli import main

    print("$ symfall " + " ".join(shlex.quote(w) for w in words), flush=True)
    status = main(list(words))
    if status != 0:
        sys.exit(f"the command above failed with exit status {status}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", default=str(TRACKER_FILE), help="a Tracker-style CSV (t, y)")
    parser.add_argument("--scale", default="0.0125cm",
                        help="length of one pixel with its unit (default 0.0125cm)")
    parser.add_argument("--workdir", default="tutorial-output", help="where the outputs go")
    parser.add_argument("--quick", action="store_true",
                        help="small settings: 99 bootstrap replicates, short statistics, "
                             "Figures 1 and 12 only")
    args = parser.parse_args(argv)
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)

    # ---------------------------------------------------------------------------------------
    # 1. Look at the file.  The first line is Tracker's metadata, then a header and the data.
    #    symfall skips the metadata line (with one warning saying so).
    # ---------------------------------------------------------------------------------------
    print("".join(Path(args.data).read_text().splitlines(keepends=True)[:4]))

    # ---------------------------------------------------------------------------------------
    # 2. Fit.  The file holds positions, not velocities: --position-col y says so, and the
    #    velocity is their central difference (per drop, when there are several).  --scale
    #    gives one pixel's length, so the velocity is in cm/s.  y points up, so the velocities
    #    of a fall are negative: symfall fits the speed -v and warns.  --trim auto drops the
    #    release transient at the start of each drop (where the sphere still accelerates).
    #    The chosen columns and units are printed.  The fit is the paper's (four terms, least
    #    squares, E ζ = 0) with the moments corrected for the tracker's white noise, whose
    #    level is estimated from the positions (give it, measured on a still ball, with
    #    --tracking-noise 0.3px); every parameter comes with its 95 % interval.
    # ---------------------------------------------------------------------------------------
    reading = ["--position-col", "y", "--scale", args.scale, "--trim", "auto"]
    model_file = work / "model.json"
    symfall("fit", args.data, *reading, "-o", str(model_file))

    # 3. Read the model: the fitted equation, the tracking noise, ω², c, d, k², λ, ε, v̄ with
    #    their intervals (and what the data do not determine), the two parts, the
    #    stationarity diagnostic (docs/interpretation.md says what each means).
    symfall("show", str(model_file))

    # ---------------------------------------------------------------------------------------
    # 4. The report: the whole method on this series.  The rule-of-thumb supports are read off
    #    the data's two parts (give your own with --supports A,B,C,D, in cm/s); the data is not
    #    compared with the paper's numbers (only the shipped benchmark is).  The report fits
    #    exactly as step 2 does (the same options and defaults), so its numbers are step 2's.
    # ---------------------------------------------------------------------------------------
    small = (["--replicates", "50", "--stats-steps", "1000", "--stats-runs", "2",
              "--figures", "1,12"] if args.quick else [])
    report_dir = work / "report"
    symfall("report", "--data", args.data, *reading, *small, "-o", str(report_dir), "--quiet")
    result = json.loads((report_dir / "report.json").read_text())
    p = result["params"]
    unit = result["data"]["units"]["velocity"]
    print(f"report: {report_dir / 'report.md'}")
    print(f"v̄ = {p['vbar']:.4g} {unit}, ω² = {p['omega2']:.4g} per step², "
          f"k² = {p['k2']:.4g}, stationary: {result['stationary']}")
    print("rule-of-thumb supports:", result["rule_of_thumb"]["supports"],
          f"({result['rule_of_thumb']['source']})")

    # ---------------------------------------------------------------------------------------
    # 5. The same fit in Python (a notebook): a pandas DataFrame, SoftLasso in the manner of
    #    scikit-learn.  pandas reads the file (skipping Tracker's metadata line); the columns
    #    are named in fit() with the command line's words.
    # ---------------------------------------------------------------------------------------
    import pandas as pd

    import symfall as sf

    df = pd.read_csv(args.data, skiprows=1)
    est = sf.SoftLasso().fit(df, time_col="t", position_col="y", scale=args.scale, trim="auto")
    print(est.summary())
    print(est.conf_int())  # the 95 % intervals as a DataFrame
    v = est.simulate(2000, seed=1)  # 2000 steps of the recursion, moment-matched uniform
    print(f"simulated: mean {v.mean():.4g} {est.velocity_unit_}, the data's "
          f"{est.params_['vbar']:.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
