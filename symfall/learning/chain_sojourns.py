r"""Is the chain read on the innovations the data's bursts?  The sojourn check behind κ's
"determined" flag (:meth:`symfall.learning.chain_estimate.ChainEstimate.determined`).

The joint model (:mod:`symfall.learning.regimes`) labels the *innovations*.  Its rarer label can
be the bursts (the drive in its high part for as long as the velocity is high), or only the few
innovations that mark a burst's edges (the jump up, the jump down): a near-unit-root recursion
carries the velocity through the burst by its own memory, and the label then lasts 1/q ≈ 1–3
steps where the bursts last tens.  Both have a finite standard error; only the first makes κ
the persistence of the data's regimes.  So the count that matters is the *time* the data spend
in each part, n·w and n·(1 − w) samples, in J sojourns, not the innovations a label holds; and
whether the chain is that part's persistence is read on the velocities, where the bursts are:

* the data's sojourns: the split at the parts' weight w (the w-quantile of the fitted
  velocities, the parts' threshold), its uncensored runs
  (:func:`symfall.learning.dwell_laws.sojourns`): J_b bursts of mean duration D̄_b (n(1 − w) samples) and J_g gaps of mean D̄_g [steps];
* the joint model's: the fitted switching recursion simulated for S steps
  (:func:`symfall.learning.regime_bootstrap.simulate_switching`, with the fit's tracking noise;
  S = 20 n, at least :data:`MIN_STEPS` and at most :data:`MAX_STEPS`), read through the same
  split: its mean burst and gap durations, the recursion's filtering of the chain included
  (an iid drive's bursts of the velocity last several steps although 1/q ≈ 1).

κ counts as determined only when each part holds at least :data:`MIN_SOJOURNS` uncensored
sojourns (the mean of fewer has no usable standard error; the dwell laws ask as many) and the
model's mean sojourn of the rarer part (the bursts when w ≥ ½) agrees with the data's:
z = (D̄_model − D̄_data) / √(s²_data/J_data + s²_model/J_model) (the sojourns of a renewal
process are independent, so a mean of J has variance s²/J) with |z| ≤ :data:`Z_LIMIT` = 3.29,
the two-sided test at level 0.1 %.  The rarer part because κ is its persistence: with the parts'
weight w the model file's q = w(1 − κ), so κ = 1 − q/w and the mean burst 1/q = 1/(w(1 − κ)).
The other part's z is recorded beside it: with tracking noise the flicker of the velocity about
the split cuts the long gaps (measured: white noise of σ = 0.05 at κ = 0.9, 40 seeds, the gaps'
z has mean −0.8 and sd 1.2, the bursts' −0.35 and 0.9).  The test is conservative where the
chain carries the bursts (the model is fitted to the same data, so its means move with the
data's: sd of z 0.36 at κ = 0.9, 0.53 at κ = 0.6); at κ = 0 it is about N(0, 1) (sd 1.03 over 40
seeds), a false "not determined" once in a thousand fits.  Measured
(tests/learning/test_regimes.py): on chain-driven recursions of known κ (0, 0.6, 0.9; 20 000
steps, 56 seeds at κ = 0) the largest |z| of the bursts is 2.5; on the campaign example at
3.5 mm, 40 mM (40 000 samples, no tracking-noise model) the chain's label holds 46 innovations
of mean stay 1/q = 1.3 steps and the model's bursts last 21 steps against the data's
56.1 ± 0.54 (22 bursts), z = −33; at the other 3 and 3.5 mm conditions z = −12 to −42.

Units: durations in steps, velocities in the data's unit.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError
from .dwell_laws import MIN_SOJOURNS, sojourns
from .regime_bootstrap import simulate_switching

__all__ = ["Z_LIMIT", "MIN_STEPS", "MAX_STEPS", "SEED_KEY", "sojourn_check", "too_few_sojourns",
           "rarer_part", "sojourn_mismatch"]

#: |z| above which the model's mean sojourn of the rarer part disagrees with the data's: the
#: two-sided 0.1 % level, Φ⁻¹(1 − 0.001/2).
Z_LIMIT = 3.29
#: The fewest and the most steps of the model's simulation (20 times the data's in between).
MIN_STEPS = 200_000
MAX_STEPS = 2_000_000
#: The simulation's stream: ``SeedSequence(seed, spawn_key=(SEED_KEY,))``, apart from the
#: bootstrap's replicates (spawn keys 0, 1, …).
SEED_KEY = 1 << 30


def _mean_se(d: np.ndarray) -> tuple[int, float | None, float | None]:
    """(count, mean, standard error of the mean) of sojourn lengths (None where too few)."""
    n = int(d.size)
    if n == 0:
        return 0, None, None
    mean = float(d.mean())
    return n, mean, (float(d.std(ddof=1)) / math.sqrt(n) if n > 1 else None)


def _summary(segments, threshold: float) -> dict:
    gaps, bursts = sojourns(segments, threshold)
    nb, mb, sb = _mean_se(bursts)
    ng, mg, sg = _mean_se(gaps)
    return {"bursts": nb, "burst_mean": mb, "burst_se": sb,
            "gaps": ng, "gap_mean": mg, "gap_se": sg}


def _z(data: dict, model: dict, part: str) -> float | None:
    m, s = data[f"{part}_mean"], data[f"{part}_se"]
    mm, ms = model[f"{part}_mean"], model[f"{part}_se"]
    if None in (m, s, mm, ms):
        return None
    se = math.hypot(s, ms)
    return (mm - m) / se if se > 0 else (0.0 if mm == m else None)


def sojourn_check(fit, segments, weight: float, noise_ac=(0.0, 0.0, 0.0), seed: int = 0) -> dict:
    """The check (module docstring) of the joint fit ``fit`` to the velocity ``segments`` with
    the parts' weight ``weight`` (the share of samples in the low part) and the tracking noise's
    autocovariance ``noise_ac``: the split's ``threshold``, the data's and the model's sojourns
    (counts, mean durations [steps] and their standard errors), ``high_samples`` n(1 − w),
    each part's ``z`` and the ``limit``; ``model_error`` where the model cannot be simulated."""
    v = np.concatenate([np.asarray(s, dtype=float).ravel() for s in segments])
    threshold = float(np.quantile(v, float(weight)))
    out = {"threshold": threshold, "weight": float(weight),
           "high_samples": int(np.count_nonzero(v > threshold)), "samples": int(v.size),
           "data": _summary(segments, threshold), "limit": Z_LIMIT}
    steps = int(min(max(20 * v.size, MIN_STEPS), MAX_STEPS))
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(SEED_KEY,)))
    try:
        sim = simulate_switching(fit, [steps], noise_ac, rng)
    except SymfallError as exc:
        return {**out, "model": None, "z": None, "model_error": str(exc)}
    model = {**_summary(sim, threshold), "steps": steps}
    z = {part: _z(out["data"], model, part) for part in ("burst", "gap")}
    return {**out, "model": model, "z": z}


def too_few_sojourns(check: dict) -> str | None:
    """Why the data's parts of the check ``check`` (:func:`sojourn_check`) are too short to read
    a persistence on (fewer than :data:`~symfall.learning.dwell_laws.MIN_SOJOURNS` uncensored
    sojourns of a part), or None."""
    d = check["data"]
    if min(d["bursts"], d["gaps"]) >= MIN_SOJOURNS:
        return None
    return (f"the data's parts (split at w = {check['weight']:.4g}) hold "
            f"{check['high_samples']} of {check['samples']} samples above the split, in "
            f"{d['bursts']} uncensored bursts and {d['gaps']} gaps (at least {MIN_SOJOURNS} "
            "of each for their persistence to be read)")


def rarer_part(check: dict) -> str:
    """The rarer part of the check ``check``: ``"burst"`` (above the split) when w ≥ ½, else
    ``"gap"``."""
    return "burst" if check["weight"] >= 0.5 else "gap"


def sojourn_mismatch(check: dict) -> str | None:
    """Why the joint model's sojourns of the rarer part of the check ``check``
    (:func:`sojourn_check`) are not the data's (its |z| above the limit, or the model cannot
    be simulated), or None."""
    if check.get("model") is None:
        return (f"the joint model cannot be simulated to check its sojourns against the data's "
                f"({check.get('model_error')})")
    d, m, part = check["data"], check["model"], rarer_part(check)
    z = check["z"][part]
    if z is not None and abs(z) <= check["limit"]:
        return None
    return (f"simulated ({m['steps']} steps, split at the parts' threshold) the joint model's "
            f"{part}s last {m[f'{part}_mean']:.3g} steps on average against the data's "
            f"{d[f'{part}_mean']:.3g} ± {d[f'{part}_se']:.2g} ({d[f'{part}s']} {part}s, z = "
            + (f"{z:+.1f}" if z is not None else "not defined")
            + f", beyond |z| = {check['limit']:.2f})")
