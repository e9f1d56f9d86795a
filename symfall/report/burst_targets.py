r"""The targets the regime-switching model is scored against on a series, computed (never asserted).

:func:`burst_targets` scores the regime-switching simulation (:mod:`symfall.report.bursts`)
against the data and the mixture, one row per target:

1. mean within Monte Carlo error of the mixture's v̄: |m̂ − v̄| ≤ z·SE(m̂);
2. variance within Monte Carlo error of the mixture's σ_η² (which the ε equation makes the
   stationary variance of v): |γ̂(0) − σ_η²| ≤ z·SE(γ̂(0));
3. excursion rate (per 1000 steps) within 25 % of the data's: |r̂ − r_data| ≤ 0.25·r_data;
4. mean excursion duration (steps) within 25 % of the data's;
5. share of time above the split within 20 % of the data's;
6. the acf at every lag 1–10 closer to the data's than the iid model's:
   |ρ̂_markov(k) − ρ_data(k)| < |ρ̂_iid(k) − ρ_data(k)| for k = 1 … 10.

z = :data:`Z95` (two-sided 95 % of the normal law); the standard errors are the batch means'
(:func:`symfall.report.bursts.batch_errors`).  Each row: ``target`` (words), ``required`` (the
bound, words), ``value`` (the number compared), ``met`` (bool) and ``missed_by`` (how far past
the bound, in the value's unit; 0 when met), with ``unit`` and ``detail`` (words).
"""

from __future__ import annotations

import math
from typing import Mapping

__all__ = ["Z95", "RELATIVE_TARGETS", "ACF_LAGS", "burst_targets"]

#: The two-sided 95 % quantile of the normal law (the Monte Carlo targets' z).
Z95 = 1.959963984540054
#: The relative targets: (statistic key, words, bound).
RELATIVE_TARGETS: tuple[tuple[str, str, float], ...] = (
    ("excursion_rate_per_1000_steps", "excursion rate (per 1000 steps)", 0.25),
    ("excursion_mean_duration_steps", "mean excursion duration (steps)", 0.25),
    ("share_above", "share of time above the split", 0.20),
)
#: The lags of the autocorrelation target.
ACF_LAGS = range(1, 11)


def _mc_row(what: str, value: float, expected: float, se: float, unit: str) -> dict:
    """A Monte Carlo target: |value − expected| ≤ Z95·se."""
    diff = value - expected
    bound = Z95 * se
    met = bool(abs(diff) <= bound)
    return {"target": f"{what} within Monte Carlo error of the mixture's",
            "required": f"abs(Δ) ≤ {Z95:.2f}·SE = {bound:.4g}", "value": diff, "unit": unit,
            "met": met, "missed_by": 0.0 if met else abs(diff) - bound,
            "detail": f"simulated {value:.6g}, mixture {expected:.6g}, SE {se:.3g}, "
                      f"z = {diff / se:.2f}" if se > 0 else f"simulated {value:.6g}"}


def _relative_row(key: str, what: str, bound: float, sim: Mapping, data: Mapping) -> dict:
    """A relative target: |sim − data| ≤ bound·data."""
    s, d = sim.get(key), data.get(key)
    row = {"target": f"{what} within {bound:.0%} of the data's",
           "required": f"abs(relative difference) ≤ {bound:.0%}", "unit": "relative"}
    if s is None or d is None or not (math.isfinite(s) and math.isfinite(d)) or d == 0:
        return {**row, "value": None, "met": False, "missed_by": None,
                "detail": f"not comparable (simulated {s}, data {d})"}
    rel = (s - d) / d
    met = bool(abs(rel) <= bound)
    return {**row, "value": rel, "met": met, "missed_by": 0.0 if met else abs(rel) - bound,
            "detail": f"simulated {s:.4g}, data {d:.4g}"}


def _acf_row(stats: Mapping) -> dict:
    """The autocorrelation target: closer to the data's than the iid model's at lags 1–10."""
    data, iid, mk = (stats[k]["acf"] for k in ("data", "iid", "markov"))
    gaps = [(k, abs(mk[k] - data[k]), abs(iid[k] - data[k])) for k in ACF_LAGS]
    closer = [k for k, g_mk, g_iid in gaps if g_mk < g_iid]
    worse = [(k, g_mk - g_iid) for k, g_mk, g_iid in gaps if not g_mk < g_iid]
    met = not worse
    return {"target": "acf at lags 1–10 closer to the data's than the iid model's",
            "required": ("abs(ρ_markov(k) − ρ_data(k)) < abs(ρ_iid(k) − ρ_data(k)) "
                         "at every k"),
            "value": len(closer), "unit": "lags of 10", "met": met,
            "missed_by": 0.0 if met else max(x for _, x in worse),
            "detail": ("closer at every lag" if met else
                       "not closer at lag " + ", ".join(str(k) for k, _ in worse)),
            "lags": [{"lag": k, "markov_gap": g_mk, "iid_gap": g_iid}
                     for k, g_mk, g_iid in gaps]}


def burst_targets(stats: Mapping, mixture: Mapping, mc: Mapping) -> list[dict]:
    """The rows of the targets (module docstring): ``stats`` holds the ``data``, ``iid`` and
    ``markov`` statistics (:func:`symfall.report.bursts.burst_numbers`), ``mixture`` the
    regime-switching model's mixture (v̄ ``mean``, σ_η² ``variance``), ``mc`` the batch-means
    errors of the regime-switching simulation (:func:`symfall.report.bursts.batch_errors`)."""
    sim, data = stats["markov"], stats["data"]
    rows = [_mc_row("mean", sim["mean"], mixture["mean"], mc["se_mean"], "velocity"),
            _mc_row("variance", sim["variance"], mixture["variance"], mc["se_variance"],
                    "velocity²")]
    rows += [_relative_row(key, what, bound, sim, data) for key, what, bound in RELATIVE_TARGETS]
    rows.append(_acf_row(stats))
    return rows
