r"""``SoftLasso.summary()``: the fit as a text table in the manner of statsmodels.

Three blocks between rules of ``=``: the data and the fit (two columns of ``label: value``), the
coefficients b_j of the fitted terms with the paper's β (β9 v''² + β6 v''v − β3 v'' − β1 v = 0,
model-equation, normalised β9 = 1) and, when asked, their 95 % bootstrap intervals, then the
derived parameters v̄, σ², λ, ω², c, d, k² of (newmainresult) with their units; notes last.
"""

from __future__ import annotations

import textwrap
from typing import Mapping

from ..model import Model
from ..model.summary import number_text
from ..series.trimming import trim_line
from ..symbolic.expressions import PAPER_TERMS, PAPER_TERM_SIGNS

__all__ = ["WIDTH", "summary_table"]

#: Width of the table in characters.
WIDTH = 78

_BETA_OF_TERM = {term: beta for beta, term in PAPER_TERMS.items()}
_PARAMETERS = (("vbar", "v̄", "{v}"), ("sigma2", "σ²", "({v})²"), ("lam", "λ", "1/step"),
               ("omega2", "ω²", "1/step²"), ("c", "c", "{v}"), ("d", "d", "1"),
               ("k2", "k²", "1"))


def _pairs(left: list[tuple[str, str]], right: list[tuple[str, str]]) -> list[str]:
    """Two columns of ``label: value`` lines, values right-aligned in each half."""
    half = WIDTH // 2
    lines = []
    for (la, va), (lb, vb) in zip(left, right):
        a = f"{la + ':':<18}{va:>{half - 20}}  "
        b = f"{lb + ':':<18}{vb:>{WIDTH - half - 18}}"
        lines.append(a + b)
    return lines


def _header(model: Model, series) -> list[str]:
    """The data and fit block."""
    fit, data = model.fit, model.data
    source = data.get("path") or (data.get("input") or {}).get("source") or "arrays"
    source = source if len(source) <= 20 else "…" + source[-19:]
    terms = fit.get("terms") or []
    rule = fit.get("alpha_rule") or ""
    left = [("Data", source), ("Velocity unit", str((data.get("units") or {}).get("velocity"))),
            ("Time step [s]", number_text(data.get("dt"), 5)),
            ("Terms", f"{'paper' if len(terms) == 4 else 'all'} ({len(terms)})"),
            ("Constraint", str(fit.get("constraint", "none"))),
            ("Stationary", "yes" if model.stationary else "NO")]
    right = [("Samples", str(data.get("n"))), ("Trajectories", str(series.n_groups)),
             ("Library rows", str(fit.get("rows", "-"))),
             ("alpha", number_text(fit.get("alpha"), 4)
              + (f" ({rule.split(':')[0][:10]})" if rule else "")),
             ("Residual", number_text(fit.get("residual"), 4)),
             ("Admissible", "yes" if model.admissible else "NO")]
    return _pairs(left, right)


def _interval(rows: Mapping | None, name: str) -> tuple[str, str, str]:
    """(lower, upper, s.e.) of ``name`` in the bootstrap rows (blank if none)."""
    if not rows or name not in rows:
        return "", "", ""
    r = rows[name]
    return number_text(r["lo"], 5), number_text(r["hi"], 5), number_text(r["se"], 4)


def _coefficients(model: Model, rows: Mapping | None) -> list[str]:
    """The coefficient block: term, b_j, the paper's β it gives (β = ±b_j) and β's intervals."""
    refit = model.diagnostics.get("paper_refit")
    coefs = model.fit["coefficients"]
    source = refit["coefficients"] if refit else coefs  # where the β and parameters come from
    out = [f"{'term':<10}{'coef':>12}{'beta':>6}{'value':>14}{'[0.025':>12}{'0.975]':>12}"
           f"{'s.e.':>12}", "-" * WIDTH]
    for term in model.fit["terms"]:
        beta = _BETA_OF_TERM.get(term)
        sign = PAPER_TERM_SIGNS.get(beta, 1.0)
        fixed = " (fixed)" if beta == "beta9" else ""
        value = number_text(sign * source.get(term, 0.0), 6) if beta else ""
        lo, hi, se = _interval(rows, beta) if beta else ("", "", "")  # intervals of β
        out.append(f"{term:<10}{number_text(coefs[term], 6):>12}"
                   f"{(beta or '').replace('beta', 'β'):>6}{value + fixed:>14}"
                   f"{lo:>12}{hi:>12}{se:>12}")
    if refit:
        out.append("(β, its intervals and the parameters below: the least-squares refit on the "
                   "paper's four terms)")
    return out


def _parameters(model: Model, rows: Mapping | None) -> list[str]:
    """The parameter block: name, symbol, value, unit, and the intervals of ω², c, d."""
    unit = str((model.data.get("units") or {}).get("velocity") or "unknown")
    out = [f"{'parameter':<10}{'symbol':>7}{'value':>13}{'unit':>12}{'[0.025':>12}"
           f"{'0.975]':>12}{'s.e.':>12}", "-" * WIDTH]
    for key, symbol, u in _PARAMETERS:
        lo, hi, se = _interval(rows, key)
        out.append(f"{key:<10}{symbol:>7}{number_text(model.params.get(key), 6):>13}"
                   f"{u.format(v=unit):>12}{lo:>12}{hi:>12}{se:>12}")
    per_s = model.params.get("lam_per_s"), model.params.get("omega2_per_s2")
    out.append(f"{'':<18}(λ = {number_text(per_s[0], 5)} /s, ω² = {number_text(per_s[1], 5)} "
               "/s²)")
    return out


def _notes(model: Model, intervals: Mapping | None) -> list[str]:
    """Numbered notes: normalisation, intervals' method, non-stationarity, inadmissibility."""
    notes = ["The equation is normalised by β9 = 1 (the ddv^2 coefficient)."]
    if intervals:
        notes.append(f"Intervals: {intervals['method']}; {intervals['replicates']} replicates, "
                     f"blocks of {intervals['block_length']} samples.")
    trim = (model.data.get("input") or {}).get("trim")
    if trim:
        notes.append(trim_line(trim) + ".")
    if not model.stationary:
        advice = ("the trim did not make it so: look at diagnostics_ for the group and test that "
                  "fail (slow drift or long bursts), or fit a longer stretch" if trim else
                  "try trim= to drop a release transient")
        notes.append("The series does not look stationary (see diagnostics_): the model "
                     f"assumes a stationary regime; {advice}.")
    if not model.admissible:
        notes.append(f"Not admissible: {model.reason}.")
    return [textwrap.fill(f"[{i}] {text}", WIDTH, subsequent_indent="    ")
            for i, text in enumerate(notes, 1)]


def summary_table(model: Model, series, intervals: Mapping | None = None) -> str:
    """The table of :meth:`symfall.SoftLasso.summary` (``intervals``: the bootstrap's result)."""
    rows = intervals.get("rows") if intervals else None
    rule = "=" * WIDTH
    lines = ["SoftLasso results".center(WIDTH).rstrip(), rule, *_header(model, series), rule,
             *_coefficients(model, rows), rule, *_parameters(model, rows), rule,
             *_notes(model, intervals)]
    return "\n".join(line.rstrip() for block in lines for line in block.splitlines())
