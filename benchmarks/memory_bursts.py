"""Why the drive's regimes take their persistent share from the parts (docs/paper.md §10).

The shipped benchmark is cut at ``--split`` (default 70 %); symfall's default fit on the first
part gives the recursion (φ1, φ2), the drive's memory (κ, the likelihood's own r), the split's
parts and threshold and the tracking noise.  The drive's regimes (``symfall match --drive
memory``) are then simulated here in numpy with their chain's states kept:
x_{n+1} = φ1 x_n + φ2 x_{n−1} + u_n, u_n = c_{s_n} + e_n, c the chain's centred level (var r σ_u²),
e white of variance (1 − r) σ_u², σ_u² such that the recursion's variance is the parts' σ_η²
(what the model's k² makes it), the chain by the simulator's own ``chain_states``, Gaussian
within a regime (the recursion sums many draws), read as the data were (the fitted tracking
noise added), the bursts counted with the report's
statistic (``symfall.patterns.bursts.burst_runs``, band 2 σ_e, minimum dwell 3); once with r
the parts' read through the recursion (the model's), once with the likelihood's r, each also
with the chain held in its low regime (no level shifts: the bursts the slow regime's own
oscillation makes), beside the held-out data's.

Measured (2 cores, seed 1, 10⁶ steps each, 14 s): held-out data 0.667 bursts per 1000 steps
lasting 53.4 steps (sd of v 1.248 cm/s); r from the parts (0.067) 0.794 lasting 42.1 (1.212), its
chain held low 0.213 lasting 7.6 (0.859); the likelihood's r (0.036) 1.351 lasting 27.1 (1.228),
held low 0.707 lasting 8.4 (0.992).  With the likelihood's r half the bursts are the slow
regime's oscillation (its sd 0.99 cm/s against the data's slow part's 0.84); with the parts' r
a quarter.  Run::

    python benchmarks/memory_bursts.py [--split 0.7] [--steps 1000000] [--seed 1]
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--split", type=float, default=0.7, help="share fitted (default 0.7)")
    parser.add_argument("--steps", type=int, default=1_000_000, help="steps simulated (10⁶)")
    parser.add_argument("--seed", type=int, default=1, help="the simulation's seed (1)")
    args = parser.parse_args(argv)
    from scipy.signal import lfilter

    import symfall
    from symfall.errors import SymfallError
    from symfall.learning.estimator import estimate
    from symfall.learning.kalman import state_space
    from symfall.learning.options import FitOptions
    from symfall.mixtures.chain import chain_states
    from symfall.mixtures.memory_drive import memory_chain, memory_parts, regime_share
    from symfall.patterns.bursts import MIN_DWELL, burst_runs, reading_noise, robust_band
    from symfall.report.validation import split_series

    series = symfall.read_series(symfall.benchmark_path())
    train, held = split_series(series, args.split)
    fit = estimate(train, FitOptions(replicates=0, chain="none")).model
    try:
        kappa, parts = memory_chain(fit)["kappa"], memory_parts(fit)
    except SymfallError as exc:
        print(f"symfall: error: {exc}", file=sys.stderr)
        return 2
    values = fit.extra["estimators"]["likelihood"]["values"]
    phi1, phi2 = values["phi1"], values["phi2"]
    w, thr = parts["weight"], float(fit.parts["threshold"])
    noise = reading_noise(fit, float(series.dt))
    band = robust_band(noise["velocity_sd"])
    rng = np.random.Generator(np.random.PCG64(args.seed))
    n, burn = args.steps, 5000
    print(f"fit on the first {args.split:.0%}: κ = {kappa:.4f}, w = {w:.4f}, threshold "
          f"{thr:.4g}, band {band:.3g} cm/s; chain mean stays {1 / (w * (1 - kappa)):.1f} steps "
          f"high, {1 / ((1 - w) * (1 - kappa)):.0f} low")
    d = burst_runs(held, thr, band, MIN_DWELL)
    print(f"{'series':44s} {'bursts/1000':>11s} {'mean dur':>9s} {'sd of v':>8s}")
    print(f"{'held-out data':44s} {d.rate:11.3f} {d.mean_duration:9.1f} "
          f"{np.std(np.concatenate(held)):8.3f}")
    sigma2 = (w * parts["var1"] + (1 - w) * parts["var2"]
              + w * (1 - w) * (parts["m2"] - parts["m1"]) ** 2)  # σ_η², the parts' variance
    for r, which in ((regime_share(fit), "r from the parts"), (values["r"], "the likelihood's r")):
        # σ_u² as the model's k² makes it: the recursion's variance σ_η² (the variance identity)
        su2 = sigma2 / state_space(phi1, phi2, 1.0, 0.0, kappa=kappa, r=r).P0[0, 0]
        delta = math.sqrt(r * su2 / (w * (1 - w)))
        chain = ~chain_states(rng.random(n + burn), w, kappa)  # high; the simulator's chain
        for name, high in ((f"{which} {r:.3f}", chain),
                           (f"{which}, chain held low", np.zeros(n + burn, dtype=bool))):
            level = np.where(high, w * delta, -(1 - w) * delta)
            drive = level + math.sqrt((1 - r) * su2) * rng.standard_normal(n + burn)
            x = lfilter([1.0], [1.0, -phi1, -phi2], drive)[burn:]
            y = float(fit.params["vbar"]) + x + noise["velocity_sd"] * rng.standard_normal(n)
            b = burst_runs(y, thr, band, MIN_DWELL)
            print(f"{name:44s} {b.rate:11.3f} {b.mean_duration:9.1f} {np.std(y):8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
