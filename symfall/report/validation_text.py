r"""``report.md``'s out-of-sample part of §8, from report.json's ``bursts.validation``.

The numbers are :func:`symfall.report.validation.validation_numbers`'s (how they are made is
said there): the table of predictions of the held-out part by the iid, the regime-switching,
the semi-Markov and the drive-memory models (the data's value, each model's mean ± its Monte
Carlo error, which model is closest, or the models tied within the Monte Carlo error), the
training part's dwell laws and their test of the geometric law, the
dwell-time laws of the held-out data and of each model (mean, coefficient of variation beside a
geometric law's, quantiles), and a closing note that counts the rows each model wins and names
those it loses.  Time in steps, velocities in the data's unit.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["validation_lines", "prediction_lines", "prediction_ratio", "support_sentence"]

_NAMES = {"iid": "iid", "markov": "regime-switching", "semi-markov": "semi-Markov",
          "memory": "drive-memory"}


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
    if c != "tie":
        return _NAMES[c]
    tied = row.get("tied") or []
    return "tie within MC error" + (f" ({', '.join(_NAMES[k] for k in tied)})" if tied else "")


def _models(v: Mapping) -> list[str]:
    """The models of the table: those with predictions in the rows."""
    return [k for k in _NAMES if any(isinstance(r.get(k), Mapping) for r in v["rows"])]


def _rows_table(v: Mapping) -> list[str]:
    rows, models = [], _models(v)
    for row in v["rows"]:
        data = "0 (the data's own)" if row.get("distance") else _g(row["data"])
        rows.append([row["statistic"], data, *(_cell(row.get(k)) for k in models),
                     _closer(row)])
    return _table(["statistic (held-out part)", "data",
                   *(f"{_NAMES[k]} prediction" for k in models), "closest to the data"], rows)


def _dwell_law_lines(v: Mapping) -> list[str]:
    """The training part's dwell laws and their test of the geometric law (or why the
    semi-Markov model is missing)."""
    laws = v.get("dwell_laws")
    if not laws:
        return [f"The semi-Markov model is missing: {v.get('semi_markov_error')}.", ""]
    parts = []
    for key, name in (("bursts", "burst durations"), ("gaps", "gaps")):
        law, test = laws[key], laws[key].get("geometric_test") or {}
        parts.append(f"{name}: {law.get('n')} sojourns, mean {_g(law.get('mean'))} steps, CV "
                     f"{_g(law.get('cv'), 3)} (geometric {_g(test.get('cv'), 3)}), χ² of the "
                     f"geometric law {_g(test.get('statistic'), 3)} on {test.get('df')} df, "
                     f"p = {_g(test.get('p_value'), 3)}")
    verdict = ("not rejected" if laws.get("geometric") else "rejected") + \
        f" at the {_g(laws.get('level'), 2)} level"
    return ["The training part's dwell laws, which the semi-Markov model draws its sojourns "
            "from (the empirical pmf, a geometric tail over the longest tenth): "
            + "; ".join(parts) + f". The geometric law (the regime-switching chain's) is "
            f"{verdict}.", ""]


def _memory_lines(v: Mapping) -> list[str]:
    """The drive's regimes: their chain (the training likelihood's κ, the parts' r read through
    the recursion) and the dwell times it implies, or why the model is missing."""
    ch = v.get("memory_chain")
    if not ch:
        if v.get("memory_error"):
            return [f"The drive-memory model is missing: {v['memory_error']}.", ""]
        return []
    return [f"The drive-memory model's regimes are the training part's velocity parts read "
            f"back through its recursion (the drive's level step whose steady response is the "
            f"parts' step, the white part whose response is their own variance): a persistent "
            f"share r = {_g(ch['r'], 3)} of σ_η² (the likelihood's own, a second-order fit: "
            f"{_g(ch.get('r_likelihood'), 3)}), persisting with the likelihood's κ = "
            f"{_g(ch['kappa'])}" + (f" ± {_g(ch['se'], 2)}" if ch.get("se") is not None else "")
            + f"; its chain dwells {_g(1 / ch['q'] if ch.get('q') else None)} steps in the high "
            f"part and {_g(1 / ch['p'] if ch.get('p') else None)} in the low one on average "
            "(geometric laws).", ""]


def _dwell_table(v: Mapping) -> list[str]:
    rows = []
    for what, label in (("durations", "burst durations"), ("gaps", "gaps")):
        for key in ("data", *_models(v)):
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
                   for key, name in (("data", "held-out data"),
                                     *((k, _NAMES[k]) for k in _models(v)))])


def _closing(v: Mapping) -> str:
    rows, models = v["rows"], _models(v)
    wins = {k: [r["statistic"] for r in rows if r.get("closer") == k] for k in models}
    ties = [r["statistic"] for r in rows if r.get("closer") == "tie"]
    out = ["Out of sample the closest model to the held-out data is "
           + ", ".join(f"the {_NAMES[k]} one on {len(wins[k])}" for k in models)
           + f" of {len(rows)} rows; {len(ties)} "
           + ("is a tie" if len(ties) == 1 else "are ties") + " within the Monte Carlo error."]
    for k in models:
        lost = [r["statistic"] for r in rows if r.get("closer") is not None
                and k not in (r.get("tied") or [r.get("closer")])]
        if lost:
            out.append(f"The {_NAMES[k]} model loses on: " + "; ".join(lost) + ".")
    outside = [f"{r['statistic']} ({_NAMES[k]})" for r in rows if not r.get("distance")
               for k in models if (r.get(k) or {}).get("within") is False]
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
            "the acf's rms difference is over every lag in the range. The model closer than every "
            "other by more than twice their combined Monte Carlo errors wins the row, else the "
            "models within that margin of the closest tie. These rows are the section's "
            "targets.")


def validation_lines(b: Mapping, unit: str) -> list[str]:
    """The out-of-sample part of §8 (or why it is missing)."""
    v = b.get("validation")
    if not v or "rows" not in v:
        why = (v or {}).get("error", "not computed")
        return [f"**Out of sample.** Not computed ({why}).", ""]
    return [_intro(v, unit), "", *_dwell_law_lines(v), *_memory_lines(v), *_rows_table(v), "",
            "The dwell-time laws of the held-out part and of each model's predictions (a "
            "geometric law, the two-state chain's, has CV √(1 − 1/mean)):", "",
            *_dwell_table(v), "", "The acf of the held-out part and of each model's "
            "predictions:", "", *_acf_table(v), "", _closing(v), "",
            *prediction_lines(v.get("prediction"), unit)]


def prediction_lines(pr: Mapping | None, unit: str) -> list[str]:
    """The held-out prediction's paragraph and table (:mod:`symfall.report.forecast_check`)."""
    if not pr:
        return []
    if "rmse" not in pr:
        return [f"**Prediction of the held-out part.** Not computed ({pr.get('error')}).", ""]
    h = pr["steps"][-1]
    rm, ratio = pr["rmse"], pr["ratio_to_autoreg"]
    joins = (f" (its {pr['trajectories']} training parts concatenated)"
             if pr.get("autoreg_joins") else "")
    rows = [[name, _g(rm[key]["1"]), _g(rm[key][str(h)])] for key, name in (
        ("model", "the training fit's recursion (its Kalman filter, `symfall predict`)"),
        ("autoreg", f"AR(p) with a constant, p = {pr['autoreg_order']} by AIC, as statsmodels' "
                    f"AutoReg{joins}"),
        ("mean", "the training part's mean"), ("last", "the last value"))]
    return [f"**Prediction of the held-out part.** The training fit's recursion forecasts each "
            f"held-out sample 1 and {h} steps ahead, its Kalman filter run over the whole "
            f"trajectory ({pr['origins']} origins), against the AR(p) of statsmodels' AutoReg (p by "
            f"Akaike's criterion, least squares on the training part; symfall's tests check "
            f"its p and forecasts against statsmodels' own): its error is "
            f"{prediction_ratio(pr)}. RMSE [{unit}]:", "",
            *_table(["predictor", "1 step", f"{h} steps"], rows), ""]


def prediction_ratio(pr: Mapping) -> str:
    """"0.99 and 1.02 times AutoReg's at 1 and 10 steps" of a prediction record."""
    h = pr["steps"][-1]
    r = pr["ratio_to_autoreg"]
    return (f"{r['1']:.3f} and {r[str(h)]:.3f} times AutoReg's at 1 and {h} steps"
            if r.get("1") is not None and r.get(str(h)) is not None else "not comparable")


def support_sentence(v: Mapping | None) -> str | None:
    """The headline's sentence of what the data support out of sample: the model closest to
    the held-out data on most of §8's rows, where it loses, and the recursion's prediction
    against AutoReg's (None without the validation)."""
    if not v or "rows" not in v:
        return None
    rows, models = v["rows"], _models(v)
    if not models:
        return None
    wins = {k: [r["statistic"] for r in rows if r.get("closer") == k] for k in models}
    best = max(models, key=lambda k: len(wins[k]))
    lost = [r["statistic"] for r in rows if r.get("closer") is not None
            and best not in (r.get("tied") or [r.get("closer")])]
    text = (f"What the data support, out of sample (§8: every model fitted on the first "
            f"{v['train_share']:.0%} of each trajectory and judged on the rest, read as the data "
            f"were): the {_NAMES[best]} model is the closest to the held-out data on "
            f"{len(wins[best])} of {len(rows)} rows"
            + (f" and loses on {'; '.join(lost)}" if lost else "") + ".")
    pr = v.get("prediction") or {}
    if "rmse" in pr:
        text += (f" The recursion's forecast error on the held-out motion is "
                 f"{prediction_ratio(pr)} (AutoReg's AR(p), p = {pr['autoreg_order']} by AIC).")
    return text
