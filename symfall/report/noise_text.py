"""The report's §1 on the tracking noise: the noise model, its level ± s.e., the sensitivity of
the parameters to that level, and what the data do not determine (all computed by the fit:
``report.json``'s ``fit.tracking_noise`` and ``intervals``)."""

from __future__ import annotations

from typing import Any, Mapping

__all__ = ["noise_description", "noise_section", "refit_section"]


def _g(x: Any, digits: int = 4) -> str:
    if x is None:
        return "—"
    return f"{x:.{digits}g}" if isinstance(x, float) else str(x)


def noise_description(tn: Mapping | None, unit: str) -> str:
    """One clause: how the moments were corrected for the tracking noise."""
    if not tn or tn.get("method") == "none":
        return ", with no tracking-noise correction (the plain estimator)"
    where = "positions" if tn.get("observed") == "position" else "velocities"
    level = f"σ = {_g(tn.get('sigma'))} {tn.get('unit', unit)}"
    if tn.get("method") == "estimated":
        level += f" ± {_g(tn.get('sigma_se'), 2)}, estimated from the series"
    else:
        level += ", given"
    share = tn.get("share_ddv2")
    return (f", with its moments corrected for white tracking noise on the {where} ({level}; "
            f"the noise is {_g(100 * share, 3)} % of the raw E v''²)" if share is not None else
            f", with its moments corrected for white tracking noise on the {where} ({level})")


def _sensitivity_rows(sens: Mapping) -> tuple[list[str], list[list[Any]]]:
    order = [k for k in ("uncorrected", "minus_se", "estimate", "plus_se") if k in sens]
    head = {"uncorrected": "no correction", "minus_se": "σ̂² − 1 s.e.", "estimate": "σ̂²",
            "plus_se": "σ̂² + 1 s.e."}
    rows = [["noise variance σ²", *(sens[k].get("variance") for k in order)]]
    for key, name in (("omega2", "ω² [1/step²]"), ("k2", "k²"), ("epsilon", "ε"),
                      ("c", "c"), ("d", "d"), ("lam", "λ [1/step]")):
        rows.append([name, *(sens[k].get(key) for k in order)])
    return ["quantity", *(head[k] for k in order)], rows


def noise_section(r: Mapping, unit: str, table) -> list[str]:
    """The tracking-noise paragraph and table of §1 (``table`` the report's table writer)."""
    tn = (r.get("fit") or {}).get("tracking_noise") or {}
    if not tn:
        return []
    lines = ["### The tracking noise", ""]
    if tn.get("method") == "none":
        lines += ["No tracking-noise model: the moments are taken as measured "
                  "(`--tracking-noise none`).", ""]
    else:
        where = "positions" if tn.get("observed") == "position" else "velocities"
        how = ("estimated from the second differences' spectrum (" + tn.get("estimator", "")
               + f"; {tn.get('segments')} segments)" if tn.get("method") == "estimated"
               else "given (a calibration of the tracker)")
        lines += [f"Measurement model: white Gaussian noise on the {where}, level "
                  f"σ = {_g(tn.get('sigma'))} ± {_g(tn.get('sigma_se'), 2)} {tn.get('unit', '')}, "
                  f"{how}. It is {_g(100 * (tn.get('share_ddv2') or 0.0), 3)} % of the raw E v''²; "
                  "every moment of the fit is corrected for it (errors in variables, "
                  "docs/paper.md §8) and the intervals carry its uncertainty.", ""]
    sens = tn.get("sensitivity") or {}
    if sens:
        head, rows = _sensitivity_rows(sens)
        lines += ["How the parameters move with the noise level (the same fit, the moments "
                  "corrected at each level):", "", table(head, rows), ""]
    und = (r.get("intervals") or {}).get("undetermined") or []
    if und:
        lines += [f"**Not determined by these data: {', '.join(und)}.** Their 95 % intervals are "
                  "wider than their values, or more than 5 % of the bootstrap replicates give no "
                  "admissible model: the tracking noise is too large a part of v'' for its "
                  "level to be told from the ball's own roughness at the frame rate. "
                  + ("The level is given already: a longer series would narrow them; "
                     if tn.get("method") == "given" else
                     "Measure the tracker's static error on a still ball and give it "
                     "(`--tracking-noise 0.3px`), ")
                  + "or read the intervals, not the point values.", ""]
    return lines


def refit_section(r: Mapping) -> list[str]:
    """The self-consistency line of §1: the model simulated and refitted both ways."""
    ref = r.get("refit")
    if not ref:
        return []
    paper, rec = ref["recovered"]["paper"], ref["recovered"].get("likelihood") or {}
    t, e = ref["truth"], (ref.get("likelihood") or {}).get("estimate") or {}
    return ["### Does each estimator recover its own model?", "",
            f"The model `{ref['model']}` simulated for {ref['steps']} steps, read as the data "
            f"were (as {ref.get('read_as')}, with the model's tracking noise) and refitted "
            f"(`symfall check --refit` counts it over many runs): the recursion's likelihood, "
            f"the model's estimator, holds {sum(bool(x) for x in rec.values())} of {len(rec)} "
            f"of its parameters within their 95 % intervals (ε {_g(e.get('epsilon'))} for "
            f"{_g(t['epsilon'])}, noise σ {_g(e.get('noise_sigma'))} for "
            f"{_g(t['noise_sigma'])}); the paper's estimator {sum(bool(x) for x in paper.values())}"
            f" of {len(paper)} (its λ is the output's statistic and c, d enter the recursion only "
            "through k²: docs/paper.md §8). The paper's ω², c, d and ε of §1 are its estimator's, "
            "not parameters a refit would return.", ""]
