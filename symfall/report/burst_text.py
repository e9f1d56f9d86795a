r"""``report.md``'s section "Persistent bursts (beyond the paper)", from report.json's ``bursts``.

The numbers are :func:`symfall.report.bursts.burst_numbers`'s (streams, estimators and the
superposition in :mod:`symfall.report.bursts`) and, out of sample,
:func:`symfall.report.validation.validation_numbers`'s: which method split the velocity and how
separated its parts are, the regimes' chain (estimated jointly with the recursion, and whether
the data determine it), the two models' ε, the in-sample pattern statistics and dwell-time laws
of the data, the iid and the regime-switching simulations side by side, the simulation's checks
against its mixture, and the out-of-sample table (:mod:`symfall.report.validation_text`), whose
rows are the section's targets.  Velocities in the data's unit, time in steps.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from .validation_text import validation_lines

__all__ = ["bursts_section", "BURSTS_TITLE"]

#: The section's heading (without its number).
BURSTS_TITLE = "Persistent bursts (beyond the paper)"

_LAGS_SHOWN = (1, 2, 5, 10, 20, 30, 50)
_ROWS = (("mean", "mean [{u}]"), ("variance", "variance [{u2}]"),
         ("share_above", "share above the split"),
         ("burst_rate_per_1000_steps", "bursts per 1000 steps (robust)"),
         ("burst_mean_duration_steps", "mean burst duration [steps] (robust)"),
         ("excursion_rate_per_1000_steps", "plain excursions per 1000 steps"),
         ("excursion_mean_duration_steps", "plain mean excursion duration [steps]"),
         ("w1", "W1 to the data [{u}]"))


def _g(x: Any, digits: int = 4) -> str:
    """A cell: a number to ``digits`` significant digits, or — for none/NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    return f"{float(x):.{digits}g}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table, one line a row."""
    return (["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
            + ["| " + " | ".join(r) + " |" for r in rows])


def _statistics_table(b: Mapping, unit: str, squared: str) -> list[str]:
    """The data's, the iid and the regime-switching statistics, one column each."""
    s = b["statistics"]
    rows = [[label.format(u=unit, u2=squared)] + [_g(s[k].get(key)) for k in ("data", "iid",
                                                                                "markov")]
            for key, label in _ROWS]
    rows += [[f"acf at lag {k}"] + [_g(s[c]["acf"][k]) for c in ("data", "iid", "markov")]
             for k in _LAGS_SHOWN if k < len(s["data"]["acf"])]
    return _table(["statistic", "data", f"iid `{b['superposition']}`",
                   f"regime-switching `{b['superposition']}`"], rows)


def _check_line(b: Mapping) -> str:
    """The simulation's checks against its mixture, in one sentence."""
    parts = [f"{row['target'].split(' within')[0]} z = {row['detail'].split('z = ')[-1]}"
             f" ({'within' if row['met'] else '**outside**'} 1.96 SE)"
             for row in b.get("checks", [])]
    mc = b["mc_error"]
    text = ("The regime-switching simulation against its own mixture (the generalised ε "
            "equation makes its mean and variance the mixture's; batch means, "
            f"{mc['batches']} batches of {mc['batch_steps']} steps): " + "; ".join(parts) + ".")
    if not mc.get("enough", True):
        text += (f" The batches are shorter than 20 chain correlation times (τ = (1 + κ)/(1 − κ)"
                 f" = {_g(mc['chain_tau_steps'])} steps): these errors are underestimated.")
    return text


def _split_line(b: Mapping, unit: str) -> str:
    """Which method split the velocity, how separated the parts are, Otsu's beside it."""
    sp = b.get("split") or {}
    method = sp.get("method")
    if method == "gaussian-mixture":
        mix = sp.get("mixture") or {}
        gap = sp.get("gap")
        where = (f"{sp.get('threshold_rule')}, [{_g(gap[0])}, {_g(gap[1])}] {unit}" if gap
                 else sp.get("threshold_rule"))
        return (f"The split: a two-component Gaussian mixture (EM from Otsu's threshold and "
                f"quantile splits, the best likelihood kept; start {mix.get('start')}), threshold "
                f"{_g(b['threshold'])} {unit} ({where}; the components are equally likely at "
                f"{_g(mix.get('boundary'))} {unit}); the parts' separation (Ashman's D) "
                f"{_g(sp.get('separation'), 3)}, "
                f"{_g(100 * (sp.get('misclassified') or 0), 2)} % of the mixture's mass on the "
                f"wrong side; Otsu's threshold alone would be {_g(sp.get('otsu_threshold'))} "
                f"{unit} (high part {_g(1 - sp.get('otsu_weight', float('nan')), 3)}).")
    if method:
        return (f"The split: {method} (threshold {_g(b['threshold'])} {unit})"
                + (f"; {sp['note']}" if sp.get("note") else "") + ".")
    return f"The split: threshold {_g(b['threshold'])} {unit}."


def _chain_line(b: Mapping) -> str:
    """The regimes' chain as the fit estimated it, and whether the data determine it."""
    c = b.get("fit_chain") or {}
    if not c:
        return ""
    inn, rec = c.get("innovations") or {}, c.get("recursion") or {}
    text = (f"The chain is estimated jointly with the recursion ({c.get('estimator')}: the "
            "recursion's AR(2) and the chain of what it leaves unexplained, its innovations, by "
            f"maximum likelihood): φ1 = {_g(rec.get('phi1'))}, φ2 = {_g(rec.get('phi2'))}, "
            f"κ̂ = {_g(c.get('kappa_estimate'), 4)} ± {_g(c.get('se'), 2)} "
            f"({c.get('se_method')}), the innovations' high label a share "
            f"{_g(1 - inn.get('weight', float('nan')), 3)} of the time (the parts': "
            f"{_g(1 - b['weight'], 3)}); the tracking noise is "
            f"{_g(100 * c.get('noise_share', 0), 2)} % of the innovations' variance.")
    if c.get("determined") is False:
        text += f" **κ is not determined by these data**: {c.get('why')}."
    return text


def _robust_line(b: Mapping, unit: str) -> str:
    """What the bursts are: the statistic robust to tracking noise, its band and dwell."""
    noise = b.get("reading_noise") or {}
    return (f"Bursts are counted robustly to tracking noise (docs/paper.md §7): hysteresis "
            f"about the split with the band {_g(b.get('burst_band'))} {unit} (2 σ_e, σ_e = "
            f"{_g(noise.get('velocity_sd'))} {unit} the fit's tracking noise on the velocity) "
            f"and a minimum dwell of {b.get('burst_min_dwell')} steps; each simulation is read "
            "as the data were (that noise added) before its bursts are counted; the plain "
            "single-threshold excursions, which count the noise's crossings, are beside them.")


def _dwell_table(b: Mapping) -> list[str]:
    """The in-sample dwell-time laws of the data and of each simulation."""
    names = {"data": "data", "iid": "iid", "markov": "regime-switching"}
    rows = []
    for what, label in (("durations", "burst durations"), ("gaps", "gaps")):
        for key, name in names.items():
            s = ((b.get("dwell") or {}).get(key) or {}).get(what) or {}
            q = s.get("quantiles") or [None] * 5
            rows.append([label, name, str(s.get("n", 0)), _g(s.get("mean")), _g(s.get("cv"), 3),
                         _g(s.get("geometric_cv"), 3), " / ".join(_g(x) for x in q)])
    return _table(["dwell", "of", "n", "mean [steps]", "CV", "CV if geometric",
                   "10 / 25 / 50 / 75 / 90 % [steps]"], rows)


def bursts_section(r: Mapping, number: int, unit: str, squared: str) -> list[str]:
    """The section (heading ``## {number}. Persistent bursts (beyond the paper)``)."""
    head = [f"## {number}. {BURSTS_TITLE}", ""]
    b = r.get("bursts")
    if not b or "statistics" not in b:
        why = (r.get("skipped_figures") or {}).get("13", "not computed")
        return [*head, f"Not computed ({why}): the section comes with Figure 13, which was not "
                "drawn.", ""]
    chain, eps = b["chain"], b["epsilon"]
    backend = b["backend"]["markov"]
    return [
        *head,
        "The paper's noise η_n is drawn independently at every step, so its bursts are short "
        "and frequent. Here the part each η_n is drawn from follows a two-state Markov chain "
        "(docs/paper.md §7) with the superposition's weight w as its stationary share and "
        f"persistence κ = {_g(chain['kappa'], 5)} (p = {_g(chain['p'])}, q = {_g(chain['q'])} "
        f"per step), the fit's. {_split_line(b, unit)} {_chain_line(b)} Both models use the "
        f"same superposition, `{b['superposition']}` (moment matched, {b['family']}: the "
        f"report's simplest, with the data's part moments); ε = {_g(eps['iid'], 6)} (iid, "
        f"epsilonequation) and ε = {_g(eps['markov'], 6)} (regime-switching, the generalised ε "
        f"equation, r = {_g(b.get('r'))}). In sample, each: {b['stats_runs']} runs of "
        f"{b['stats_steps']} steps from random initial values (1000 burn-in steps dropped); the "
        f"iid runs are section 6's `{b['superposition']}` runs (backend {b['backend']['iid']}, "
        f"regime-switching: {backend}). Threshold {_g(b['threshold'])} {unit}; acf to lag "
        f"{b['max_lag']} (γ(k)/γ(0), pairs within a run); Figure 13 shows a stretch of each. "
        f"{_robust_line(b, unit)}", "",
        *_statistics_table(b, unit, squared), "",
        _check_line(b), "",
        "The dwell-time laws in sample (the robust bursts and the gaps between them, "
        "censored runs left out; a geometric law has CV √(1 − 1/mean)):", "",
        *_dwell_table(b), "",
        *validation_lines(b, unit),
    ]
