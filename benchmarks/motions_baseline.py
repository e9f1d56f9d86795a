"""Baseline: today's default ``symfall.fit`` on one motion read three ways, at three noise levels.

For each test motion of ``tests/_motions.py`` (the benchmark's model on a 1 ms sub-grid, the
two-state oscillation, the sphere in a wormlike micellar fluid; 20 000 frames at 50 frames/s
each) and each tracking noise σ ∈ {0, 0.05, 0.1} px at 0.0125 cm/px (one noise draw, scaled),
the three readings of :func:`_motions.observe` (the positions ``frame, y`` [px]; a velocity
column with white noise σ_v = σ_p/(√2 Δt); the central differences of the noisy positions) are
fitted with the default options (the paper's estimator, tracking noise estimated, 200
bootstrap replicates).  Printed per fit: whether the model is admissible (else why not), ε,
ω² [1/step²] and k² with their 95 % intervals, ω² + ελ (what the recursion identifies, λ
[1/step] from the data), the estimated noise σ̂ ± its s.e. in the reading's unit (cm for
positions, cm/s for a velocity column) beside the true one, and the parameters the fit calls
undetermined.  A baseline for another estimator: the same motion should give the same
numbers however it was read.

Usage::

    python benchmarks/motions_baseline.py [--frames 20000] [--seed 1] [--noise-seed 5]
                                          [--replicates 200] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import _motions as M  # noqa: E402  (the test helper: tests/ is not a package)

LEVELS_PX = (0.0, 0.05, 0.1)


def _interval(model, name):
    iv = (model.extra.get("intervals") or {}).get(name)
    return None if iv is None else [float(iv[0]), float(iv[1])]


def fit_row(readings, reading: str, replicates: int) -> dict:
    """One fit's figures (a JSON-ready dict)."""
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = readings.fit(reading, replicates=replicates)
    p, noise = model.params, model.extra.get("tracking_noise") or {}
    eps, om2, lam = p.get("epsilon"), p.get("omega2"), p.get("lam")
    true_sigma, unit = readings.true_noise(reading)
    return {
        "generator": readings.motion.name, "reading": reading, "noise_px": readings.noise_px,
        "admissible": bool(model.admissible), "reason": model.reason,
        "epsilon": eps, "epsilon_ci": _interval(model, "epsilon"),
        "omega2": om2, "omega2_ci": _interval(model, "omega2"),
        "k2": p.get("k2"), "k2_ci": _interval(model, "k2"), "lam": lam,
        "s": None if None in (eps, om2, lam) else om2 + eps * lam,
        "sigma": noise.get("sigma"), "sigma_se": noise.get("sigma_se"),
        "sigma_unit": unit, "sigma_true": true_sigma, "observed": noise.get("observed"),
        "undetermined": (model.extra.get("intervals") or {}).get("undetermined"),
        "warnings": sorted({str(w.message).split(":")[0][:60] for w in caught}),
        "seconds": time.perf_counter() - start,
    }


def _num(x, digits=4):
    return "-" if x is None else f"{x:.{digits}g}"


def _ci(x, iv, digits=3):
    if x is None:
        return "-"
    inside = "" if iv is None else f" [{iv[0]:.{digits}g}, {iv[1]:.{digits}g}]"
    return f"{x:.{digits}g}{inside}"


def print_table(rows) -> None:
    head = ("generator", "reading", "px", "adm", "epsilon [95%]", "omega2 [95%]", "k2 [95%]",
            "om2+eps*lam", "sigma_hat +- se (true)", "undetermined")
    lines = [head]
    for r in rows:
        sig = (f"{_num(r['sigma'], 3)} +- {_num(r['sigma_se'], 2)} {r['sigma_unit']} "
               f"({r['sigma_true']:.3g})")
        undet = ",".join(r["undetermined"] or []) if r["admissible"] else (r["reason"] or "")[:60]
        lines.append((r["generator"], r["reading"], f"{r['noise_px']:g}",
                      "yes" if r["admissible"] else "NO", _ci(r["epsilon"], r["epsilon_ci"]),
                      _ci(r["omega2"], r["omega2_ci"]), _ci(r["k2"], r["k2_ci"]),
                      _num(r["s"]), sig, undet))
    widths = [max(len(str(line[i])) for line in lines) for i in range(len(head))]
    for k, line in enumerate(lines):
        print("  ".join(str(c).ljust(w) for c, w in zip(line, widths)).rstrip())
        if k == 0:
            print("  ".join("-" * w for w in widths))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=M.FRAMES)
    ap.add_argument("--seed", type=int, default=1, help="seed of the motions")
    ap.add_argument("--noise-seed", type=int, default=5, help="seed of the tracking noise")
    ap.add_argument("--replicates", type=int, default=200,
                    help="bootstrap replicates (symfall's default)")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    rows = []
    for name, generator in M.GENERATORS.items():
        motion = generator(seed=args.seed, frames=args.frames)
        for px in LEVELS_PX:
            readings = M.observe(motion, px, args.noise_seed)
            for reading in M.READINGS:
                rows.append(fit_row(readings, reading, args.replicates))
                print(f"fitted {name} {reading} {px:g} px in {rows[-1]['seconds']:.1f} s",
                      file=sys.stderr)
    print(f"motions seed {args.seed}, noise seed {args.noise_seed}, {args.frames} frames at "
          f"{M.FPS:g} fps, pixel {M.PIXEL_CM} cm; omega2 in 1/step^2, lam in 1/step; default "
          f"symfall.fit ({args.replicates} replicates)")
    print_table(rows)
    notes = sorted({w for r in rows for w in r["warnings"]})
    if notes:
        print("\nwarnings seen: " + "; ".join(notes))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
