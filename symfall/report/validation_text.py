r"""``report.md``'s out-of-sample part of §8, from report.json's ``bursts.validation``.

The numbers are :func:`symfall.report.validation.validation_numbers`'s (how they are made is
said there): the table of predictions of the held-out part by the iid and the regime-switching
models (the data's value, each model's mean ± its Monte Carlo error, which model is closer), the
dwell-time laws of the held-out data and of each model (mean, coefficient of variation beside a
geometric law's, quantiles), and a closing note that counts the rows each model wins and names
those it loses.  Time in steps, velocities in the data's unit.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["validation_lines"]

_NAMES = {"iid": "iid", "markov": "regime-switching"}


def _g(x: Any, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{float(x):.{digits}g}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return (["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
            + ["| " + " | ".join(r) + " |" for r in rows])


def _cell(pred: Mapping | None) -> str:
    """``mean ± MC error`` (and ``in`` / **out** of the 95 % predictive range for numbers)."""
    if not pred or pred.get("mean") is None:
        return "—"
    text = f"{_g(pred['mean'])} ± {_g(pred.get('mc_error'), 2)}"
    if pred.get("within") is not None:
        text += " (in)" if pred["within"] else " (**out**)"
    return text


def _closer(row: Mapping) -> str:
    c = row.get("closer")
    if c is None:
        return "—"
    return "tie (within MC error)" if c == "tie" else _NAMES[c]


def _rows_table(v: Mapping) -> list[str]:
    rows = []
    for row in v["rows"]:
        data = "0 (the data's own)" if row.get("distance") else _g(row["data"])
        rows.append([row["statistic"], data, _cell(row.get("iid")), _cell(row.get("markov")),
                     _closer(row)])
    return _table(["statistic (held-out part)", "data", "iid prediction",
                   "regime-switching prediction", "closer to the data"], rows)


def _dwell_table(v: Mapping) -> list[str]:
    rows = []
    for what, label in (("durations", "burst durations"), ("gaps", "gaps")):
        for key in ("data", "iid", "markov"):
            s = v["dwell"][what][key]
            q = s.get("quantiles") or [None] * 5
            rows.append([label, "held-out data" if key == "data" else _NAMES[key], str(s["n"]),
                         _g(s["mean"]), _g(s["cv"], 3), _g(s.get("geometric_cv"), 3),
                         " / ".join(_g(x, 4) for x in q)])
    return _table(["dwell", "of", "n", "mean [steps]", "CV", "CV if geometric",
                   "10 / 25 / 50 / 75 / 90 % [steps]"], rows)


def _acf_table(v: Mapping) -> list[str]:
    acf = v["acf"]
    lags = [k for k in (1, 2, 5, 10, 20, 30, 40, 50) if k < len(acf["data"])]
    return _table(["acf at lag", *map(str, lags)],
                  [[name] + [_g(acf[key][k], 3) for k in lags]
                   for key, name in (("data", "held-out data"), ("iid", "iid"),
                                     ("markov", "regime-switching"))])


def _closing(v: Mapping) -> str:
    rows = v["rows"]
    wins = {k: [r["statistic"] for r in rows if r.get("closer") == k] for k in _NAMES}
    ties = [r["statistic"] for r in rows if r.get("closer") == "tie"]
    out = [f"Out of sample the regime-switching model is closer to the held-out data on "
           f"{len(wins['markov'])} of {len(rows)} rows, the iid model on {len(wins['iid'])}, "
           f"{len(ties)} are ties within the Monte Carlo error."]
    if wins["iid"]:
        out.append("The regime-switching model loses on: " + "; ".join(wins["iid"]) + ".")
    outside = [f"{r['statistic']} ({_NAMES[k]})" for r in rows if not r.get("distance")
               for k in _NAMES if (r.get(k) or {}).get("within") is False]
    if outside:
        out.append("Held-out values outside a model's 95 % predictive range: "
                   + "; ".join(outside) + ".")
    return " ".join(out)


def _intro(v: Mapping, unit: str) -> str:
    fit = v["fit"]
    chain = fit.get("chain") or {}
    det = chain.get("determined")
    kappa = (f"κ̂ = {_g(chain.get('kappa_estimate'), 4)} ± {_g(chain.get('se'), 2)}"
             + ("" if det else f", not determined by the training part: {chain.get('why')}")
             if chain else f"no chain ({fit.get('chain_error')})")
    return (f"**Out of sample.** Every model is fitted on the first {v['train_share']:.0%} of "
            f"each trajectory ({v['train_samples']} samples) and predicts the rest "
            f"({v['held_out_samples']} samples): the split ({fit.get('split_method')}, threshold "
            f"{_g(v['threshold'])} {unit}), the parts, the superposition `{v['superposition']}` "
            f"and the regimes' chain ({kappa}; the simulated κ = {_g(v['kappa'], 4)}) are the "
            f"training part's, the recursion's ω², λ, c, d those of {v['recursion_from']}. Each "
            f"model simulates {v['runs']} series of the held-out trajectories' lengths; a "
            "prediction is their mean ± its Monte Carlo error (sd/√runs; for a distance, the "
            "jackknife's over the series), *in* or **out** says whether the held-out value lies "
            "within 1.96 predictive sd of it; distances are Wasserstein-1 [steps] and "
            "Kolmogorov–Smirnov between the model's pooled dwell times and the held-out ones; "
            "the acf's rms difference is over every lag in the range. A model closer by more "
            "than twice the combined Monte Carlo errors wins the row. These rows are the "
            "section's targets.")


def validation_lines(b: Mapping, unit: str) -> list[str]:
    """The out-of-sample part of §8 (or why it is missing)."""
    v = b.get("validation")
    if not v or "rows" not in v:
        why = (v or {}).get("error", "not computed")
        return [f"**Out of sample.** Not computed ({why}).", ""]
    return [_intro(v, unit), "", *_rows_table(v), "",
            "The dwell-time laws of the held-out part and of each model's predictions (a "
            "geometric law, the two-state chain's, has CV √(1 − 1/mean)):", "",
            *_dwell_table(v), "", "The acf of the held-out part and of each model's "
            "predictions:", "", *_acf_table(v), "", _closing(v), ""]
