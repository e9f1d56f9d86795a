"""The report's headline: the model the data determine, by which estimator, with what confidence.

The first section of ``report.md`` (before §1) reads report.json's ``estimator``,
``estimators`` and ``params``: the data in one line, the estimator, a table of v̄, ε,
ω² + ελ, ω², k², λ, the noise level and κ with their 95 % intervals and whether the data
determine them, one sentence of whether the paper's family holds the data's dynamics (the
likelihood-ratio test), and the paper's own estimator beside it.  Velocities in the data's unit,
time in steps.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

__all__ = ["headline_section"]


def _g(x: Any, digits: int = 4) -> str:
    if x is None or isinstance(x, bool) or not isinstance(x, (int, float)):
        return "—" if x is None else str(x)
    return f"{x:.{digits}g}" if math.isfinite(x) else "—"


def _iv(iv) -> str:
    if not isinstance(iv, (list, tuple)) or len(iv) != 2:
        return "—"
    return f"[{_g(iv[0])}, {'∞' if iv[1] is None else _g(iv[1])}]"


def _likelihood_rows(lik: Mapping, unit: str, vbar) -> list[list]:
    values, iv = lik.get("values") or {}, lik.get("intervals") or {}
    und, boundary = set(lik.get("undetermined") or []), lik.get("at_boundary")
    noise_unit = unit if lik.get("measurement") == "velocity" else unit.split("/")[0]

    def mark(key: str) -> str:
        if key in ("omega2", "k2") and boundary:
            return "no: on the boundary (only ω²k is)"
        return "no" if key in und else "yes"

    rows = [["v̄ [" + unit + "] (the data's mean)", _g(vbar), "—", "yes"]]
    for key, label in (("epsilon", "ε"), ("s", "ω² + ελ [1/step²]"), ("omega2", "ω² [1/step²]"),
                       ("k2", "k² (the variance identity)"), ("lam", "λ [1/step] (the recursion's own)"),
                       ("lam_data", "λ [1/step] read off the data (beside)"),
                       ("noise_sigma", f"tracking noise σ [{noise_unit}]"),
                       ("sigma_u2", f"innovation variance σ_u² [({unit})²]")):
        rows.append([label, _g(values.get(key)), _iv(iv.get(key)), mark(key)])
    drive = lik.get("drive") or {}
    if drive.get("memory"):
        for key, label in (("kappa", "the drive's memory κ (the likelihood's)"),
                           ("r", "the drive's persistent share r (the likelihood's)")):
            rows.append([label, _g(values.get(key)), _iv(iv.get(key)), mark(key)])
    return rows


def _kappa_row(r: Mapping) -> list | None:
    chain = (r.get("parts") or {}).get("chain")
    if not isinstance(chain, Mapping) or "kappa" not in chain:
        return None
    k, se = chain.get("kappa"), chain.get("se")
    iv = [k - 1.96 * se, k + 1.96 * se] if isinstance(se, (int, float)) and math.isfinite(se) \
        else None
    det = chain.get("determined")
    return ["κ of the regime chain over the parts (beyond the paper; EM on the innovations)",
            _g(k), _iv(iv),
            "yes" if det else f"no: {chain.get('why')}" if det is False else "—"]


def _paper_line(paper: Mapping, chosen: bool) -> str:
    p = paper.get("params") or {}
    und = set((paper.get("intervals") or {}).get("undetermined") or [])
    cells = ", ".join(f"{name} = {_g(p.get(key))}" + (" (not determined)" if key in und else "")
                      for key, name in (("omega2", "ω²"), ("c", "c"), ("d", "d"), ("k2", "k²"),
                                        ("epsilon", "ε")))
    adm = ("admissible" if paper.get("admissible") else
           f"**not admissible**: {paper.get('reason')}")
    role = "is the model (`--estimator paper`)" if chosen else "runs beside it (§1)"
    return (f"The paper's estimator (the four-term ADE with E ζ = 0, the completed square, ε "
            f"from the ε equation) {role}: {cells}; {adm}.")


def headline_section(r: Mapping, unit: str, table: Callable) -> list[str]:
    """The headline (module docstring); nothing for a report.json without ``estimators``."""
    est = r.get("estimators")
    if not isinstance(est, Mapping):
        return []
    lik, paper = est.get("likelihood") or {}, est.get("paper") or {}
    chosen = r.get("estimator")
    data = r.get("data") or {}
    groups = data.get("groups") or []
    L = ["## The model the data determine", "",
         f"Data: {data.get('label')}, {data.get('n')} samples at dt = {_g(data.get('dt'))} s"
         + (f" in {len(groups)} trajectories" if len(groups) > 1 else "") + f", velocities in "
         f"{unit}" + (f", read as {'positions' if lik.get('measurement') == 'position' else 'velocities'}"
                      f" ({lik.get('measurement_why')})" if lik.get("measurement") else "") + ".", ""]
    if lik.get("error"):
        L += [f"The recursion's likelihood could not be fitted ({lik['error']}); the model is the "
              "paper's estimator's.", "", _paper_line(paper, True), ""]
        return L
    if chosen == "likelihood":
        L += ["Estimator: the recursion (newmain) fitted by its Whittle likelihood with the "
              "tracking noise in it (docs/paper.md §8); ε and ω² + ελ come from the motion's "
              "dynamics below a quarter of the Nyquist frequency (the noise level from above it, "
              "in the same likelihood), λ the recursion's own (the paper's λ of its output; the "
              "data's beside it), k² from the variance identity "
              "(the ε equation read for k²). 95 % intervals: estimate ± 1.96 s.e. (the larger of "
              "the observed information's and the spread over batches of the series), ω² on the "
              "boundary by its profile likelihood.", ""]
    rows = _likelihood_rows(lik, unit, (r.get("params") or {}).get("vbar"))
    kappa = _kappa_row(r)
    L += [table(["quantity", "estimate", "95 % interval", "determined"],
                rows + ([kappa] if kappa else [])), ""]
    if lik.get("finding"):
        L += [f"**Finding: {lik['finding']}.**", ""]
    if (lik.get("drive") or {}).get("why"):
        L += [f"The drive: {lik['drive']['why']}" + (
            "; `symfall match --noise iid` (the paper's drive) simulates the recursion without "
            "that memory." if lik["drive"].get("memory") else "."), ""]
    L += [_paper_line(paper, chosen == "paper"), ""]
    if r.get("estimator_note"):
        L += [r["estimator_note"], ""]
    return L
