"""The report's headline: the model the data determine, by which estimator, with what confidence.

The first section of ``report.md`` (before §1) reads report.json's ``estimator``,
``estimators`` and ``params``: the data in one line, the estimator, a table of v̄, ε,
ω² + ελ, ω², k², λ, the noise level and κ with their 95 % intervals and whether the data
determine them, one sentence of whether the paper's family holds the data's dynamics (the
likelihood-ratio test), and the paper's own estimator beside it.  Velocities in the data's unit,
time in steps.
"""

from __future__ import annotations

from typing import Callable, Mapping

from ..model.headline import TITLE, data_sentence, headline_rows, paper_sentence
from .quoting import markdown_text
from .validation_text import support_sentence

__all__ = ["headline_section"]


def _paper_line(paper: Mapping, chosen: bool) -> str:
    return paper_sentence(paper, chosen, beside="runs beside it (§1)")


def _quoted(r: Mapping) -> dict:
    """``r`` with the user's text the headline quotes (the file's label and path, the velocity
    unit from its header) as Markdown that shows it as it is."""
    data = dict(r.get("data") or {})
    for key in ("label", "path"):
        if data.get(key):
            data[key] = markdown_text(data[key])
    units = dict(data.get("units") or {})
    if units.get("velocity"):
        units["velocity"] = markdown_text(units["velocity"])
    return {**r, "data": {**data, "units": units}}


def headline_section(r: Mapping, unit: str, table: Callable) -> list[str]:
    """The headline (module docstring); nothing for a report.json without ``estimators``."""
    est = r.get("estimators")
    if not isinstance(est, Mapping):
        return []
    r = _quoted(r)
    lik, paper = est.get("likelihood") or {}, est.get("paper") or {}
    chosen = r.get("estimator")
    L = [f"## {TITLE}", "", f"Data: {data_sentence(r)}", ""]
    if lik.get("error"):
        L += [f"The recursion's likelihood could not be fitted ({lik['error']}); the model is the "
              "paper's estimator's.", "", _paper_line(paper, True), ""]
        return L
    if chosen == "likelihood":
        L += ["Estimator: the recursion (newmain) fitted by its Whittle likelihood with the "
              "tracking noise in it (docs/paper.md §9); ε and ω² + ελ come from the motion's "
              "dynamics below a quarter of the Nyquist frequency (the noise level from above it, "
              "in the same likelihood), λ the recursion's own (the paper's λ of its output; the "
              "data's beside it), k² from the variance identity "
              "(the ε equation read for k²). 95 % intervals: estimate ± 1.96 s.e. (the larger of "
              "the observed information's and the spread over batches of the series), ω² on the "
              "boundary by its profile likelihood.", ""]
    rows = [[row.label, row.estimate, row.interval, row.determined]
            for row in headline_rows(r)]
    if rows:
        L += [table(["quantity", "estimate", "95 % interval", "determined"], rows), ""]
    if lik.get("finding"):
        L += [f"**Finding: {lik['finding']}.**", ""]
    if (lik.get("drive") or {}).get("why"):
        L += [f"The drive: {lik['drive']['why']}" + (
            "; `symfall match --drive iid` (the paper's drive) simulates the recursion without "
            "that memory." if lik["drive"].get("memory") else "."), ""]
    support = support_sentence((r.get("bursts") or {}).get("validation"))
    if support:
        L += [support, ""]
    L += [_paper_line(paper, chosen == "paper"), ""]
    if r.get("estimator_note"):
        L += [r["estimator_note"], ""]
    return L
