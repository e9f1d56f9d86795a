"""The headline of a fit: the model the data determine, by which estimator, with what confidence.

One set of rows for every place that shows it: the report's first section
(:mod:`symfall.report.model_text`), ``symfall show`` and :meth:`symfall.model.Model.summary`
(:mod:`symfall.model.estimator_lines`) and :meth:`symfall.SoftLasso.summary`
(:mod:`symfall.notebook.result_tables`).  Each row is v̄, ε, ω² + ελ, ω², k², λ (the recursion's
own and the data's), the tracking noise σ, the innovation variance σ_u², the drive's memory when
the likelihood fitted one, and κ of the regime chain, with its 95 % interval and whether the
data determine it.  Works on the JSON object of a model file or of report.json (the same keys:
``data``, ``params``, ``parts``, ``estimators``).  Velocities in the data's unit, time in steps.
"""

from __future__ import annotations

import math
import unicodedata
from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["TITLE", "HeadlineRow", "headline_rows", "data_sentence", "paper_sentence",
           "text_table", "estimate_text", "interval_cell", "what_would_determine"]

#: The headline's title, the same in the report, ``symfall show`` and the summaries.
TITLE = "The model the data determine"


@dataclass(frozen=True)
class HeadlineRow:
    """One quantity of the headline: its key in the likelihood's ``values`` (``vbar``,
    ``kappa_chain`` for the regime chain's κ), its long label (the report's table), its symbol
    with unit (the text tables'), the estimate and 95 % interval as printed, and whether the
    data determine it (``yes``, or ``no`` with the reason)."""

    key: str
    label: str
    symbol: str
    estimate: str
    interval: str
    determined: str


def estimate_text(x: Any, digits: int = 4) -> str:
    """A number to ``digits`` significant digits (— for none or a non-finite one)."""
    if x is None or isinstance(x, bool) or not isinstance(x, (int, float)):
        return "—" if x is None else str(x)
    return f"{x + 0.0:.{digits}g}" if math.isfinite(x) else "—"


def interval_cell(iv) -> str:
    """``[lo, hi]`` (``∞`` for an open upper end), or — when there is none."""
    if not isinstance(iv, (list, tuple)) or len(iv) != 2:
        return "—"
    return f"[{estimate_text(iv[0])}, {'∞' if iv[1] is None else estimate_text(iv[1])}]"


def _velocity_unit(d: Mapping) -> str:
    return str(((d.get("data") or {}).get("units") or {}).get("velocity") or "?")


#: The likelihood's quantities: key, long label, symbol (``{v}``: the velocity unit, ``{n}``:
#: the noise's unit).
_LIKELIHOOD = (("epsilon", "ε", "ε"),
               ("s", "ω² + ελ [1/step²]", "ω² + ελ [1/step²]"),
               ("omega2", "ω² [1/step²]", "ω² [1/step²]"),
               ("k2", "k² (the variance identity)", "k²"),
               ("lam", "λ [1/step] (the recursion's own)", "λ [1/step]"),
               ("lam_data", "λ [1/step] read off the data (beside)", "λ of the data [1/step]"),
               ("noise_sigma", "tracking noise σ [{n}]", "noise σ [{n}]"),
               ("sigma_u2", "innovation variance σ_u² [({v})²]", "σ_u² [({v})²]"))
_DRIVE = (("kappa", "the drive's memory κ (the likelihood's)", "drive's κ"),
          ("r", "the drive's persistent share r (the likelihood's)", "drive's r"))


def _likelihood_rows(lik: Mapping, unit: str) -> list[HeadlineRow]:
    values, iv = lik.get("values") or {}, lik.get("intervals") or {}
    und, boundary = set(lik.get("undetermined") or []), lik.get("at_boundary")
    noise_unit = unit if lik.get("measurement") == "velocity" else unit.split("/")[0]

    def mark(key: str) -> str:
        if key in ("omega2", "k2") and boundary:
            return "no: on the boundary (only ω²k is)"
        return "no" if key in und else "yes"

    keys = _LIKELIHOOD + (_DRIVE if (lik.get("drive") or {}).get("memory") else ())
    return [HeadlineRow(key, label.format(v=unit, n=noise_unit),
                        symbol.format(v=unit, n=noise_unit), estimate_text(values.get(key)),
                        interval_cell(iv.get(key)), mark(key)) for key, label, symbol in keys]


def _kappa_row(d: Mapping) -> HeadlineRow | None:
    chain = (d.get("parts") or {}).get("chain")
    if not isinstance(chain, Mapping) or "kappa" not in chain:
        return None
    k, se = chain.get("kappa"), chain.get("se")
    finite = all(isinstance(x, (int, float)) and math.isfinite(x) for x in (k, se))
    det = chain.get("determined")
    return HeadlineRow(
        "kappa_chain",
        "κ of the regime chain over the parts (beyond the paper; EM on the innovations)",
        "κ of the regime chain", estimate_text(k),
        interval_cell([k - 1.96 * se, k + 1.96 * se] if finite else None),
        "yes" if det else f"no: {chain.get('why')}" if det is False else "—")


def headline_rows(d: Mapping) -> list[HeadlineRow]:
    """The headline's rows of the model file (or report.json) object ``d``: none without the
    likelihood's record (an older file, or a likelihood that could not be fitted)."""
    lik = (d.get("estimators") or {}).get("likelihood")
    if not isinstance(lik, Mapping) or lik.get("error") or not lik.get("values"):
        return []
    unit = _velocity_unit(d)
    vbar = HeadlineRow("vbar", f"v̄ [{unit}] (the data's mean)", f"v̄ [{unit}]",
                       estimate_text((d.get("params") or {}).get("vbar")), "—", "yes")
    kappa = _kappa_row(d)
    return [vbar, *_likelihood_rows(lik, unit), *([kappa] if kappa else [])]


def data_sentence(d: Mapping) -> str:
    """The data in one sentence: the file (or the report's label), samples, time step,
    trajectories, units, and how the motion was read."""
    data = d.get("data") or {}
    lik = (d.get("estimators") or {}).get("likelihood") or {}
    groups = data.get("groups") or []
    label = data.get("label") or data.get("path") or "arrays in memory"
    text = (f"{label}, {data.get('n')} samples at dt = {estimate_text(data.get('dt'))} s"
            + (f" in {len(groups)} trajectories" if len(groups) > 1 else "")
            + f", velocities in {_velocity_unit(d)}")
    if lik.get("measurement"):
        how = "positions" if lik["measurement"] == "position" else "velocities"
        text += f", read as {how} ({lik.get('measurement_why')})"
    return text + "."


def paper_sentence(paper: Mapping, chosen: bool, beside: str = "runs beside it") -> str:
    """The paper's estimator in one sentence: ω², c, d, k², ε, which of them the data do not
    determine, admissibility; ``chosen`` when it is the model (``--estimator paper``)."""
    p = paper.get("params") or {}
    und = set((paper.get("intervals") or {}).get("undetermined") or [])
    cells = ", ".join(f"{name} = {estimate_text(p.get(key))}"
                      + (" (not determined)" if key in und else "")
                      for key, name in (("omega2", "ω²"), ("c", "c"), ("d", "d"), ("k2", "k²"),
                                        ("epsilon", "ε")))
    adm = ("admissible" if paper.get("admissible") else
           f"**not admissible**: {paper.get('reason')}")
    role = "is the model (`--estimator paper`)" if chosen else beside
    return (f"The paper's estimator (the four-term ADE with E ζ = 0, the completed square, ε "
            f"from the ε equation) {role}: {cells}; {adm}.")


def text_table(rows: list[HeadlineRow], indent: str = "", reason_width: int = 34) -> list[str]:
    """The rows as a fixed-width text table (symbol, estimate, interval, determined); a reason
    longer than ``reason_width`` goes under the table, marked †."""
    head = ("quantity", "estimate", "95 % interval", "determined")
    notes: list[str] = []
    cells = []
    for row in rows:
        det = row.determined
        if len(det) > reason_width:
            notes.append(f"† {row.symbol}: not determined: {det.split(': ', 1)[-1]}")
            det = "no †"
        cells.append((row.symbol, row.estimate, row.interval, det))
    widths = [max(_width(c[i]) for c in [head, *cells]) for i in range(4)]

    def line(row) -> str:
        return "  ".join(c + " " * (w - _width(c)) for c, w in zip(row, widths))

    lines = [line(head), line(["-" * w for w in widths]), *map(line, cells)]
    return [f"{indent}{text}".rstrip() for text in lines] + [f"{indent}{n}" for n in notes]


def _width(text: str) -> int:
    """The columns ``text`` takes on a terminal (a combining mark, as v̄'s macron, takes none)."""
    return sum(not unicodedata.combining(ch) for ch in text)


def what_would_determine(tracking_noise: Mapping | None, python: bool = False) -> str:
    """What would determine the parameters the data leave undetermined, in a clause: a longer
    series, and the tracking noise's level measured on a still ball, unless that level was
    given already (then only the series; the intervals are the answer).  ``python``: name the
    option as :func:`symfall.fit` takes it (``tracking_noise="0.3px"``), else as the command
    line does (``--tracking-noise 0.3px``)."""
    tn = tracking_noise if isinstance(tracking_noise, Mapping) else {}
    if tn.get("method") == "given":
        return (f"a longer series would narrow them (the noise level is given already, "
                f"σ = {estimate_text(tn.get('sigma'))} {tn.get('unit', '')}); or take the "
                "intervals as the answer")
    option = 'tracking_noise="0.3px"' if python else "--tracking-noise 0.3px"
    return ("a longer series, or the tracking noise's level measured on a still ball and given "
            f"({option}), would narrow them; or take the intervals as the answer")
