"""Benchmark: ``symfall fit`` on 10⁶ samples, end to end, against a plain scikit-learn Lasso.

Both sides start from the same CSV file (t, v).  The time compared is the *default* fit's
(``symfall fit FILE``, everything its model file holds) against scikit-learn's Lasso of the
library.  The coefficients are compared on one problem both solve (symfall with
:data:`LIKE_FOR_LIKE`, run once more): with the library columns θ_j of (model-equation)
(step-unit derivatives v' = (v_{n+1} − v_{n−1})/2, v'' = v_{n+1} − 2v_n + v_{n−1}), their RMS s_j
and b9 = 1,

    minimise (1/(2n)) ‖Θ b‖² + α Σ_{j≠9} s_j |b_j|
        = scikit-learn's Lasso objective (1/(2n)) ‖y − X w‖² + α ‖w‖₁, y = −θ9,
          X = the other 8 over their RMS, b_j = w_j / s_j,

at the same α (fit_intercept=False).  Each side runs as its own process, timed from start to
end (interpreter start, imports and CSV reading included); the best of ``--repeat`` runs is
reported.  symfall also does everything else its model file holds (the recursion's likelihood,
the intervals, the two-part split and the regimes' chain, the stationarity diagnostic, the
SHA-256 of the data); it keeps the penalised coefficients (``--no-debias``) so that both sides
report the same minimiser.

Prints both times and the largest relative coefficient difference (target 1e-4).  The reference
scikit-learn script runs coordinate descent to ``tol=1e-12`` (a script that must agree with
another solver to 1e-4 needs a tight tolerance).  For context, unless ``--no-variants``, two more
plain scripts are timed on the same CSV and reported beside it, each with its own coefficient
difference: scikit-learn's defaults (``tol=1e-4``: faster, but it stops far from the minimiser)
and ``precompute=True`` at ``tol=1e-12`` (coordinate descent on the Gram matrix, symfall's own
strategy).
scikit-learn is not a symfall dependency: ``pip install scikit-learn`` to run this benchmark.

Usage::

    python benchmarks/bench_fit.py [--n 1000000] [--repeat 3] [--seed 0] [--alpha-ratio 1e-3]
                                   [--no-variants]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

SKLEARN_SCRIPT = r'''
import json, sys
import numpy as np
from sklearn.linear_model import Lasso
path, alpha = sys.argv[1], float(sys.argv[2])
options = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {"tol": 1e-12, "max_iter": 200000}
data = np.loadtxt(path, delimiter=",", skiprows=1)
v = data[:, 1]
dv = 0.5 * (v[2:] - v[:-2])
ddv = v[2:] - 2.0 * v[1:-1] + v[:-2]
v = v[1:-1]
X = np.column_stack([v, dv, ddv, v * dv, v * ddv, dv * ddv, v * v, dv * dv])
y = -(ddv * ddv)
rms = np.sqrt(np.mean(X * X, axis=0))  # unit-RMS columns: symfall's --standardize scale
model = Lasso(alpha=alpha, fit_intercept=False, **options).fit(X / rms, y)
print(json.dumps({"coef": (model.coef_ / rms).tolist(), "n_iter": int(model.n_iter_)}))
'''

NAMES = ("v", "dv", "ddv", "v*dv", "v*ddv", "dv*ddv", "v^2", "dv^2")
#: symfall's options that make its problem scikit-learn's: all nine terms, no tracking-noise
#: correction of the moments, no E ζ = 0 constraint, the unit-RMS penalty scale (not the
#: adaptive weights), the penalised coefficients kept (not refitted on their support).
LIKE_FOR_LIKE = ("--terms", "all", "--tracking-noise", "none", "--constraint", "none",
                 "--standardize", "--no-debias")


def make_series(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A stationary AR(2) velocity series (v̄ = 2, roots 0.8 ± 0.4i), dt = 0.01 s (synthetic)."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(seed)
    x = lfilter([1.0], [1.0, -1.6, 0.8], 0.05 * rng.normal(size=n + 1000))[1000:]
    return np.arange(n) * 0.01, 2.0 + x


def alpha_for(v: np.ndarray, ratio: float) -> float:
    """ratio × α_max on the unit-RMS scale, α_max = max_j |(1/n) θ_jᵀ θ9| / rms(θ_j) (the
    smallest α giving an empty support)."""
    dv = 0.5 * (v[2:] - v[:-2])
    ddv = v[2:] - 2.0 * v[1:-1] + v[:-2]
    w = v[1:-1]
    cols = [w, dv, ddv, w * dv, w * ddv, dv * ddv, w * w, dv * dv]
    t9 = ddv * ddv
    return ratio * max(abs(float(c @ t9)) / t9.size / math.sqrt(float(c @ c) / c.size)
                       for c in cols)


def relative_difference(ours: np.ndarray, theirs: np.ndarray) -> tuple[float, float]:
    """(largest |a − b| / max(|a|, |b|) over the nonzero coefficients, ‖a − b‖/‖b‖)."""
    scale = np.maximum(np.abs(ours), np.abs(theirs))
    on = scale > 0
    rel = float(np.max(np.abs(ours - theirs)[on] / scale[on])) if on.any() else 0.0
    return rel, float(np.linalg.norm(ours - theirs) / max(np.linalg.norm(theirs), 1e-300))


def timed(cmd: list[str], env=None) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
    dt = time.perf_counter() - t0
    if out.returncode not in (0, 3):
        raise SystemExit(f"command failed ({out.returncode}): {' '.join(cmd)}\n{out.stderr}")
    return dt, out.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="samples (default 10^6)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per side; the best is reported")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--alpha-ratio", type=float, default=1e-3, help="alpha as a fraction of alpha_max")
    ap.add_argument("--no-variants", action="store_true",
                    help="time only the reference scikit-learn script (not the default-tol and "
                         "precompute=True variants)")
    args = ap.parse_args(argv)
    try:
        import sklearn  # noqa: F401
    except ImportError:
        print("scikit-learn is not installed: `pip install scikit-learn` to run this benchmark "
              "(it is not a symfall dependency)")
        return 1

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t, v = make_series(args.n, args.seed)
        csv = tmp / "series.csv"
        with open(csv, "w") as fh:
            fh.write("# synthetic: stationary AR(2), v = 2 + x, x_n = 1.6 x_{n-1} - 0.8 x_{n-2} + 0.05 e_n\n")
            fh.write("t,v\n")
            np.savetxt(fh, np.column_stack([t, v]), delimiter=",", fmt="%.17g")
        v_read = np.loadtxt(csv, delimiter=",", skiprows=2)[:, 1]
        alpha = alpha_for(v_read, args.alpha_ratio)
        script = tmp / "sklearn_lasso.py"
        script.write_text(SKLEARN_SCRIPT)
        (tmp / "plain.csv").write_text(csv.read_text().split("\n", 1)[1])  # sklearn: no comment line
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        model_path = tmp / "model.json"
        # timed: the default fit, everything its model file holds; checked against
        # scikit-learn's minimiser: the same objective (LIKE_FOR_LIKE), run once, untimed
        sym_cmd = [sys.executable, "-m", "symfall", "fit", str(csv), "-o",
                   str(tmp / "default.json"), "-q"]
        same_cmd = [sys.executable, "-m", "symfall", "fit", str(csv), "-o", str(model_path),
                    "--alpha", repr(alpha), *LIKE_FOR_LIKE, "-q"]
        skl_cmd = [sys.executable, str(script), str(tmp / "plain.csv"), repr(alpha)]
        variants = {} if args.no_variants else {
            "sklearn defaults (tol 1e-4)": {},
            "sklearn precompute=True": {"tol": 1e-12, "max_iter": 200000, "precompute": True},
        }
        sym_times, skl_times = [], []
        var_times: dict[str, list[float]] = {k: [] for k in variants}
        var_out: dict[str, str] = {}
        for _ in range(args.repeat):  # interleaved rounds: a passing load hits every side alike
            sym_times.append(timed(sym_cmd, env)[0])
            dt, out = timed(skl_cmd)
            skl_times.append(dt)
            for name, opts in variants.items():
                dt_v, var_out[name] = timed(skl_cmd + [json.dumps(opts)])
                var_times[name].append(dt_v)
        same_time, _ = timed(same_cmd, env)
        skl = json.loads(out)
        model = json.loads(model_path.read_text())
        ours = np.array([model["fit"]["coefficients"][k] for k in NAMES])
        theirs = np.array(skl["coef"])
        rel, norm_rel = relative_difference(ours, theirs)

    print(f"samples            {args.n}   (CSV {csv.name}, alpha = {alpha:.6g} = {args.alpha_ratio:g} alpha_max)")
    print(f"symfall fit        {min(sym_times):.3f} s  (the default fit, best of {args.repeat}: "
          f"{', '.join(f'{x:.3f}' for x in sym_times)})")
    print(f"  like for like    {same_time:.3f} s  (symfall fit --alpha A {' '.join(LIKE_FOR_LIKE)}, "
          "once: the coefficients below)")
    print(f"scikit-learn Lasso {min(skl_times):.3f} s  (best of {args.repeat}: "
          f"{', '.join(f'{x:.3f}' for x in skl_times)}; {skl['n_iter']} coordinate-descent sweeps)")
    print(f"speed-up           {min(skl_times) / min(sym_times):.2f}x")
    print("coefficients       " + "  ".join(f"{k}={a:.8g}/{b:.8g}" for k, a, b in zip(NAMES, ours, theirs)))
    print(f"support            symfall {model['fit']['support']}, "
          f"sklearn {[k for k, b in zip(NAMES, theirs) if b != 0] + ['ddv^2']}")
    print(f"max relative coefficient difference {rel:.3g}  (norm-relative {norm_rel:.3g}; target 1e-4)")
    for name in variants:
        coef = np.array(json.loads(var_out[name])["coef"])
        v_rel, _ = relative_difference(ours, coef)
        ts = var_times[name]
        print(f"  context: {name:<28} {min(ts):.3f} s  (best of {args.repeat}; "
              f"{json.loads(var_out[name])['n_iter']} sweeps; max relative difference from "
              f"symfall {v_rel:.3g})")
    fast = min(sym_times) <= min(skl_times)
    print(f"target time  symfall <= scikit-learn reference: {'met' if fast else 'NOT met'}")
    if "sklearn precompute=True" in variants:
        pre = min(var_times["sklearn precompute=True"])
        print(f"target time  symfall <= 0.5 x scikit-learn precompute=True: "
              f"{'met' if min(sym_times) <= 0.5 * pre else 'NOT met'} "
              f"(ratio {min(sym_times) / pre:.2f})")
    print(f"target coefficients  max relative difference <= 1e-4: {'met' if rel <= 1e-4 else 'NOT met'}")
    return 0 if rel <= 1e-4 and fast else 1


if __name__ == "__main__":
    sys.exit(main())
