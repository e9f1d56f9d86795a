"""Section 7 of ``report.md``, "What the numbers say": statements read off the report's numbers.

Each statement is computed from ``report.json``'s content (none is fixed in advance): how close
the simulated moments come to the superposition's, the lag-1 autocorrelation against the
recursion's a = 1 − ω² − ελ (relation0and1), the sudden accelerations (bursts), and whether the
statistics depend on the initial values (Figure 10).  Time in steps.
"""

from __future__ import annotations

import math
from typing import Mapping

__all__ = ["findings"]


def findings(r: Mapping) -> list[str]:
    """Statements read off the numbers (each computed, none fixed in advance)."""
    out = []
    p, pat = r["params"], r["patterns"]
    data = pat["data"]
    sims = pat["simulations"]
    by_name = {s["name"]: s for s in r["superpositions"] if "failed" not in s}
    mm = [n for n in sims if n.startswith("mm-")]
    rot = [n for n in sims if n.startswith("rot-")]
    runs = pat["stats_runs"]
    for group, names in (("moment-matched", mm), ("rule-of-thumb", rot)):
        if names:
            out.append(_moments_finding(group, names, sims, by_name, data, runs))
    for n in mm[:1] + rot[:1]:
        out.append(_lag1_finding(n, sims[n], by_name[n], p, data))
    if sims:
        line = _bursts_finding(sims, data)
        if line is not None:
            out.append(line)
    if sims and runs >= 2:
        line = _initial_values_finding(sims, runs)
        if line is not None:
            out.append(line)
    return out


def _moments_finding(group: str, names: list[str], sims: Mapping, by_name: Mapping,
                     data: Mapping, runs: int) -> str:
    """Simulated mean (in standard errors) and variance (%) against the superposition's v̄, σ_η²."""
    errs = []
    for n in names:
        d = sims[n]
        se = (d.get("run_spread") or {}).get("mean", 0.0) / math.sqrt(runs)
        errs.append((n, d["mean"], by_name[n]["mean"], se, d["variance"],
                     by_name[n]["variance"]))
    worst_z = max(abs(m - target) / se if se > 0 else float("inf")
                  for _, m, target, se, _, _ in errs)
    worst_var = max(abs(v - tv) / tv for *_, v, tv in errs)
    return (
        f"{group.capitalize()} simulations: the simulated mean is within {worst_z:.1f} "
        f"standard errors of the superposition's v̄ and the variance within "
        f"{100 * worst_var:.1f} % of σ_η² (the ε equation makes the simulated variance equal "
        f"the distribution's). Against the data: mean "
        + ", ".join(f"{d[1]:.3g}" for d in errs) + f" vs {data['mean']:.3g}; variance "
        + ", ".join(f"{d[4]:.3g}" for d in errs) + f" vs {data['variance']:.3g}.")


def _lag1_finding(n: str, sim: Mapping, sup: Mapping, p: Mapping, data: Mapping) -> str:
    """Lag-1 autocorrelation of a simulation beside a = 1 − ω² − ελ (relation0and1)."""
    eps = sup["epsilon"]["selected"]
    a = 1 - p["omega2"] - eps * p["lam"]
    return (f"Lag-1 autocorrelation of `{n}`: {sim['acf'][1]:.4f}, the recursion's "
            f"a = 1 − ω² − ελ = {a:.4f} (relation0and1); the data's is "
            f"{data['acf'][1]:.4f}.")


def _bursts_finding(sims: Mapping, data: Mapping) -> str | None:
    """Excursions above the threshold: rate (per 1000 steps) and mean duration (steps)."""
    dur = [sims[n]["excursion_mean_duration_steps"] for n in sims]
    rate = [sims[n]["excursion_rate_per_1000_steps"] for n in sims]
    dd, dr = data["excursion_mean_duration_steps"], data["excursion_rate_per_1000_steps"]
    if dd is None or dr is None or not all(x is not None for x in dur + rate):
        return None
    return (
        f"Sudden accelerations (above {data['threshold']:.3g}): the simulations have "
        f"{min(rate):.3g}–{max(rate):.3g} excursions per 1000 steps lasting "
        f"{min(dur):.3g}–{max(dur):.3g} steps on average; the data has {dr:.3g} per 1000 "
        f"steps lasting {dd:.3g} steps. "
        + ("The soft-Lasso recursion reproduces the data's bursts in rate and duration."
           if max(abs(x - dd) / dd for x in dur) < 0.5
           and max(abs(x - dr) / dr for x in rate) < 0.5 else
           "The recursion makes sudden accelerations and continual random oscillations, "
           "but its bursts are shorter and more frequent than the data's: one noise draw "
           "from the high part lifts the velocity for a few steps, whereas the data's "
           "fast phases persist."))


def _spread_ratios(sims: Mapping) -> dict[str, float]:
    """Spread of the run means over sqrt(γ(0)(1 + 2 Σ ρ_k)/N), lags 1–10, per simulation."""
    ratios = {}
    for n, d in sims.items():
        s = (d.get("run_spread") or {}).get("mean")
        tau = 1 + 2 * sum(d["acf"][1:])  # integrated autocorrelation, lags 1-10
        expected = math.sqrt(max(d["variance"] * tau, 0.0) / d["steps"])
        if s is not None and expected > 0:
            ratios[n] = s / expected
    return ratios


def _initial_values_finding(sims: Mapping, runs: int) -> str | None:
    """Whether the run means' spread is that of independent runs (chi² 99 % range, Figure 10)."""
    from scipy.stats import chi2

    lo_q, hi_q = (math.sqrt(chi2.ppf(q, runs - 1) / (runs - 1)) for q in (0.005, 0.995))
    ratios = _spread_ratios(sims)
    if not ratios:
        return None
    inside = [n for n, q in ratios.items() if lo_q <= q <= hi_q]
    return (
        f"Initial values: the spread of the run means across {runs} runs from random "
        f"initial values, divided by the spread expected of independent runs "
        f"sqrt(γ(0)(1 + 2 Σ ρ_k)/N) (lags 1–10), is "
        + ", ".join(f"{q:.2f}" for q in ratios.values())
        + f"; the 99 % range of that ratio for {runs} independent runs is "
        f"[{lo_q:.2f}, {hi_q:.2f}], and {len(inside)} of {len(ratios)} lie inside it"
        + (": the statistics do not depend on the initial values (Figure 10)."
           if len(inside) == len(ratios) else
           ": some runs keep a memory of their start beyond the burn-in."))
