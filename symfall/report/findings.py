"""Section 7 of ``report.md``, "What the numbers say": statements read off the report's numbers.

Each statement is computed from ``report.json``'s content (none is fixed in advance): how close
the simulated moments come to the superposition's, the lag-1 autocorrelation against the
recursion's a = 1 − ω² − ελ (relation0and1), the integrated autocorrelation time τ estimated
(Sokal's window) beside the recursion's exact one, the sudden accelerations (bursts) explained by
their durations measured in correlation times, and the initial-value test (Figure 10; the
numbers come from :mod:`symfall.report.memory_section`).  Time in steps.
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
    for make in (_correlation_time_finding, _bursts_finding, _initial_values_finding):
        line = make(sims, data, runs) if sims else None
        if line is not None:
            out.append(line)
    if "10" not in (r.get("figures") or {}):  # cite only a figure the report drew
        out = [line.replace("Initial values (Figure 10)", "Initial values") for line in out]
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
            f"a = 1 − ω² − ελ = {a:.4f} (the recursion's lag-1 relation); the data's is "
            f"{data['acf'][1]:.4f}.")


def _span(values, fmt: str = ".3g") -> str:
    """``lo–hi`` (one number when they agree in print)."""
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return lo if lo == hi else f"{lo}–{hi}"


def _times(sims: Mapping) -> dict[str, Mapping]:
    """The simulations' ``correlation_time`` entries (those that have one)."""
    return {n: d["correlation_time"] for n, d in sims.items() if d.get("correlation_time")}


def _correlation_time_finding(sims: Mapping, data: Mapping, runs: int) -> str | None:
    """τ̂ (Sokal's window) against the recursion's exact τ; the run means' spread with that τ."""
    times = _times(sims)
    if not times:
        return None
    name = "mm-triangular" if "mm-triangular" in times else next(iter(times))
    t = times[name]
    est = t["estimate"]
    devs = [abs(c["estimate"]["tau"] - c["exact"]) / c["estimate"]["se"] for c in times.values()
            if c["estimate"]["se"]]
    line = (f"Integrated autocorrelation time τ = 1 + 2 Σ_k ρ_k, summed over Sokal's automatic "
            f"window (the least W ≥ 5 τ̂(W), and at least the lag where the recursion's acf "
            f"envelope ρ^k falls below 1e-3, since that acf oscillates): `{name}` τ̂ = {est['tau']:.2f} ± {est['se']:.2f} "
            f"steps (W = {est['window']} lags), its recursion's exact τ = {t['exact']:.2f} "
            f"(AR(2) with φ1 = {t['phi1']:.4f}, φ2 = {t['phi2']:.4f}, spectral radius "
            f"{t['spectral_radius']:.3f}); the sum cut at lag 10 gives {est['tau_lag10']:.2f}")
    if devs:
        exact = _span([c["exact"] for c in times.values()])
        line += (f"; over the {len(times)} simulations the estimate is within "
                 f"{max(devs):.1f} standard errors of the exact τ ({exact} steps)")
    d = (data.get("correlation_time") or {}).get("estimate")
    if d:
        line += (f". The data's τ̂ = {d['tau']:.3g} ± {d['se']:.2g} steps (W = {d['window']}"
                 + ("" if d["window_found"] else ", no window found: a lower bound") + ")")
    spread = _spread_ratio_clause(sims, runs) if runs >= 2 else None
    return line + (f". {spread}" if spread else ".")


def _spread_ratio_clause(sims: Mapping, runs: int) -> str | None:
    """The run means' spread over sqrt(γ(0) τ / N) (exact τ) against its chi² 99 % range."""
    from scipy.stats import chi2

    ratios = []
    for d in sims.values():
        s = (d.get("run_spread") or {}).get("mean")
        t = d.get("correlation_time")
        if s is None or not t:
            continue
        expected = math.sqrt(max(d["variance"] * t["exact"], 0.0) / d["steps"])
        if expected > 0:
            ratios.append(s / expected)
    if not ratios:
        return None
    lo_q, hi_q = (math.sqrt(chi2.ppf(q, runs - 1) / (runs - 1)) for q in (0.005, 0.995))
    inside = sum(lo_q <= q <= hi_q for q in ratios)
    return (f"The spread of the run means across {runs} runs over the spread "
            f"sqrt(γ(0) τ/N) that τ predicts is " + ", ".join(f"{q:.2f}" for q in ratios)
            + f" ({inside} of {len(ratios)} inside the 99 % range [{lo_q:.2f}, {hi_q:.2f}] of "
            f"{runs} independent runs).")


def _bursts_finding(sims: Mapping, data: Mapping, runs: int) -> str | None:
    """Bursts above the threshold (robust to tracking noise, :mod:`symfall.patterns.bursts`;
    the simulations' read as the data were): rate (per 1000 steps) and mean duration (steps),
    and that duration in correlation times (the explanation, computed)."""
    dur = [sims[n]["burst_mean_duration_steps"] for n in sims]
    rate = [sims[n]["burst_rate_per_1000_steps"] for n in sims]
    dd, dr = data["burst_mean_duration_steps"], data["burst_rate_per_1000_steps"]
    if dd is None or dr is None or not all(x is not None for x in dur + rate):
        return None
    line = (f"Sudden accelerations (above {data['threshold']:.3g}): the simulations have "
            f"{_span(rate)} bursts per 1000 steps lasting {_span(dur)} steps on average; "
            f"the data has {dr:.3g} per 1000 steps lasting {dd:.3g} steps. ")
    if (max(abs(x - dd) / dd for x in dur) < 0.5 and max(abs(x - dr) / dr for x in rate) < 0.5):
        return line + "The soft-Lasso recursion reproduces the data's bursts in rate and duration."
    return line + _burst_explanation(sims, data)


def _burst_explanation(sims: Mapping, data: Mapping) -> str:
    """Why the bursts differ, from the durations, the correlation times and the shares above."""
    dd, dr = data["burst_mean_duration_steps"], data["burst_rate_per_1000_steps"]
    dur = [sims[n]["burst_mean_duration_steps"] for n in sims]
    rate = [sims[n]["burst_rate_per_1000_steps"] for n in sims]
    length = ("shorter" if max(dur) < dd else "longer" if min(dur) > dd else "as long")
    often = ("more frequent" if min(rate) > dr else "rarer" if max(rate) < dr
             else "as frequent")
    out = f"The simulated bursts are {length} and {often} than the data's"
    times = _times(sims)
    tau_d = ((data.get("correlation_time") or {}).get("estimate") or {}).get("tau")
    if len(times) == len(sims) and tau_d:
        per = [sims[n]["burst_mean_duration_steps"] / times[n]["exact"] for n in sims]
        taus = [t["exact"] for t in times.values()]
        about = all(2 / 3 <= q <= 1.5 for q in per) and 2 / 3 <= dd / tau_d <= 1.5
        out += (f": with η independent from step to step, a burst of the recursion lasts "
                f"{_span(per, '.2f')} of its correlation time τ = {_span(taus)} steps, the "
                f"data's {dd / tau_d:.2f} of its τ̂ = {tau_d:.3g} steps"
                + (" (in both about one correlation time)" if about else "")
                + f"; the data's τ̂ is {_span([tau_d / t for t in taus], '.2g')} times the "
                f"recursion's, its bursts {_span([dd / x for x in dur], '.2g')} times longer")
    shares = [sims[n].get("share_above") for n in sims]
    if data.get("share_above") is not None and all(x is not None for x in shares):
        out += (f"; the share of time above is {_span(shares)} against the data's "
                f"{data['share_above']:.3g} (rate = 1000 × share/duration)")
    return out + "."


def _initial_values_finding(sims: Mapping, data: Mapping, runs: int) -> str | None:
    """The initial-value test (Figure 10): z over the first L steps and after the transient."""
    tests = {n: d["initial_values"] for n, d in sims.items() if d.get("initial_values")}
    skipped = {n: t["skipped"] for n, t in tests.items() if "skipped" in t}
    tests = {n: t for n, t in tests.items() if "skipped" not in t}
    untested = "".join(f" {n}: {why}." for n, why in skipped.items())
    if not tests:
        return f"Initial values (Figure 10):{untested}" if skipped else None
    t0 = next(iter(tests.values()))
    first = [t["first"] for t in tests.values()]
    after = [t["after"] for t in tests.values()]
    shifts = [abs(w["exact_shift"]) for w in first]
    exp_z = [abs(w["expected_z_mean"]) for w in first if w.get("expected_z_mean") is not None]
    crit = t0["first"]["critical_z"]

    def verdict(ws):
        k = sum(w["depends"] for w in ws)
        return (f"no dependence on the start in any of the {len(ws)}" if k == 0 else
                f"a dependence on the start in {k} of {len(ws)}")

    steps = _span([t["transient_steps"] for t in tests.values()])
    rhos = _span([t["spectral_radius"] for t in tests.values()], ".3f")
    return (
        f"Initial values (Figure 10): for each of the {len(tests)} superpositions, "
        f"{t0['stationary_runs']} runs started at v0 = v1 on {len(t0['starts'])} quantiles of "
        f"the mixture (its support's ends included) without burn-in, against as many runs "
        f"from the stationary law; L = ceil(5/(1 − ρ)) = {steps} steps (spectral radius "
        f"ρ = {rhos}). Over the first L steps, the two-sample z of the run means is at most "
        f"{max(abs(w['z_mean']) for w in first):.2f} and of their squared deviations from v̄ "
        f"at most {max(abs(w['z_spread']) for w in first):.2f} (critical {crit:.2f}, 1 % for "
        f"both): {verdict(first)}; the starts' exact effect on that mean, from the "
        f"recursion's deterministic response, is at most {max(shifts):.3g} (an expected |z| "
        f"of at most {max(exp_z, default=math.nan):.2f}). After the transient (steps L to "
        f"2L − 1): max |z| = {max(w['z_max'] for w in after):.2f}, {verdict(after)}."
        + untested)
