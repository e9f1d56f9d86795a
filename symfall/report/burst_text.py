r"""``report.md``'s section "Persistent bursts (beyond the paper)", from report.json's ``bursts``.

The numbers are :func:`symfall.report.bursts.burst_numbers`'s (streams, estimators and the
superposition in :mod:`symfall.report.bursts`; the targets in
:mod:`symfall.report.burst_targets`): the chain, the two models' ε, the pattern statistics of
the data, the iid and the regime-switching simulations side by side (acf to lag 50), the target
table (target / value / met or missed by how much) and a closing note that says which targets
were missed, by how much, and what in the model sets each.  Velocities in the data's unit, time
in steps.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["bursts_section", "BURSTS_TITLE"]

#: The section's heading (without its number).
BURSTS_TITLE = "Persistent bursts (beyond the paper)"

_LAGS_SHOWN = (1, 2, 5, 10, 20, 30, 50)
_ROWS = (("mean", "mean [{u}]"), ("variance", "variance [{u2}]"),
         ("share_above", "share above the split"),
         ("excursion_rate_per_1000_steps", "excursions per 1000 steps"),
         ("excursion_mean_duration_steps", "mean excursion duration [steps]"),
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


def _verdict(row: Mapping, units: Mapping[str, str]) -> str:
    """``met``, or ``missed by X`` (in the value's unit; ``units`` names "velocity" and
    "velocity²" in the data's unit)."""
    if row["met"]:
        return "met"
    if row["missed_by"] is None:
        return "**missed** (not comparable)"
    if row["unit"] == "relative":
        return f"**missed** by {row['missed_by']:.1%} (of the data's value, past the bound)"
    if row["unit"] == "lags of 10":
        return (f"**missed** (largest excess of the acf gap over the iid model's: "
                f"{_g(row['missed_by'], 3)})")
    return f"**missed** by {_g(row['missed_by'], 3)} {units.get(row['unit'], row['unit'])}"


def _target_rows(b: Mapping, units: Mapping[str, str]) -> list[list[str]]:
    """The target table's rows: target, required, value (its detail), met or missed by."""
    out = []
    for row in b["targets"]:
        value = _g(row["value"]) if row["unit"] != "relative" or row["value"] is None else \
            f"{row['value']:+.1%}"
        out.append([row["target"], row["required"], f"{value} ({row['detail']})",
                    _verdict(row, units)])
    return out


def _closing(b: Mapping, units: Mapping[str, str]) -> list[str]:
    """The closing note: which targets were missed, by how much, and what sets each."""
    missed = [row for row in b["targets"] if not row["met"]]
    chain, mc = b["chain"], b["mc_error"]
    dwell_high, dwell_low = 1 / chain["q"], 1 / chain["p"]
    L = [f"What sets them: the excursions follow the chain's mean dwell times in the high part, "
         f"1/q = {_g(dwell_high)} steps, and in the low part, 1/p = {_g(dwell_low)} steps "
         f"(κ̂ = {_g(chain['kappa'], 5)} ± {_g(chain.get('se'), 2)}); the acf's slow decay is "
         f"κ^k on top of the recursion's own; the mean and variance are the mixture's by "
         f"construction (the generalised ε equation), so there only the Monte Carlo error "
         f"(batch means, {mc['batches']} batches of {mc['batch_steps']} steps) is left."]
    if not mc.get("enough", True):
        L.append(f"The batches are shorter than 20 chain correlation times "
                 f"(τ = (1 + κ)/(1 − κ) = {_g(mc['chain_tau_steps'])} steps): the standard "
                 "errors are underestimated; run with more --stats-steps.")
    if not missed:
        L.append("Every target is met.")
    else:
        L.append("Missed: " + "; ".join(f"{row['target']} ({_verdict(row, units)})"
                                        for row in missed) + ".")
    return [" ".join(L), ""]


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
    units = {"velocity": unit, "velocity²": squared}
    return [
        *head,
        "The paper's noise η_n is drawn independently at every step, so its bursts are short "
        "and frequent. Here the part each η_n is drawn from follows a two-state Markov chain "
        "(docs/paper.md §7) with the superposition's weight w as its stationary share and "
        f"persistence κ = 1 − p − q, estimated from the data ({chain.get('estimator')}): "
        f"κ̂ = {_g(chain['kappa'], 5)} ± {_g(chain.get('se'), 2)}, p = {_g(chain['p'])}, "
        f"q = {_g(chain['q'])} per step. Both models use the same superposition, "
        f"`{b['superposition']}` (moment matched, {b['family']}: the report's simplest, with the "
        f"data's part moments); ε = {_g(eps['iid'], 6)} (iid, epsilonequation) and "
        f"ε = {_g(eps['markov'], 6)} (regime-switching, the generalised ε equation, "
        f"r = {_g(b.get('r'))}). Each: {b['stats_runs']} runs of {b['stats_steps']} steps from "
        "random initial values (1000 burn-in steps dropped); the iid runs are section 6's "
        f"`{b['superposition']}` runs (backend {b['backend']['iid']}, regime-switching: "
        f"{backend}). Threshold {_g(b['threshold'])} {unit}; acf to lag {b['max_lag']} "
        "(γ(k)/γ(0), pairs within a run); Figure 13 shows a stretch of each.", "",
        *_statistics_table(b, unit, squared), "",
        "Targets for the regime-switching model (set before it was built), computed on this "
        "run:", "",
        *_table(["target", "required", "value", "met?"], _target_rows(b, units)), "",
        *_closing(b, units),
    ]
