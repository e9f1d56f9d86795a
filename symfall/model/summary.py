"""``Model.summary()``, line by line: the model file readable at a glance (what ``symfall show``
prints): the fitted equation in the paper's form, the parameters with their units, the two parts,
the diagnostics, admissibility, and the mixture and ε.  Works on the file's JSON object.  Also
the model's one-line ``repr`` (:func:`repr_text`) and the HTML table a notebook shows
(:func:`html_table`, every text escaped).
"""

from __future__ import annotations

import html
import math
from typing import Mapping

from ..checks import is_finite_number
from ..symbolic.expressions import PAPER_TERMS, TERM_NAMES, paper_betas
from .estimator_lines import estimator_lines, noise_agreement
from .headline import what_would_determine

__all__ = ["summary_text", "number_text", "paper_refit_line", "repr_text", "html_table"]


def summary_text(d: Mapping, path: str | None = None, unsimulable: str | None = None) -> str:
    """The lines of :meth:`symfall.model.Model.summary` for the model file's object ``d``;
    ``unsimulable``: why an admissible model's mixture cannot drive the simulation (the last
    line, ``simulable  NO: …``, as ``symfall show`` prints it)."""
    vunit = (d["data"].get("units") or {}).get("velocity", "?")
    lines = [*_summary_source(d, path), *estimator_lines(d), *_summary_fit(d["fit"]),
             *_summary_equation(d["fit"]["coefficients"]),
             *_summary_noise(d.get("tracking_noise")),
             *_summary_params(d["params"], d["parts"], vunit),
             *(_coefficient_lines(((d.get("estimators") or {}).get("paper") or {}).get("intervals"))
               if d.get("estimators") else _summary_intervals(d.get("intervals"), d["params"], d)),
             *_summary_diagnostics(d["diagnostics"]), *_summary_admissibility(d),
             *_summary_mixture(d)]
    if unsimulable is not None and d["admissible"]:
        lines.append(f"simulable  NO: {unsimulable}")
    return "\n".join(lines)


def number_text(x, digits: int = 6) -> str:
    """A number to ``digits`` significant digits (- for none, yes/no for a flag)."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if not isinstance(x, float):
        return repr(x)
    if not math.isfinite(x):
        return str(x)
    return f"{x + 0.0:.{digits}g}"  # + 0.0 prints a negative zero (−1 × 0) as 0


_PRETTY = {"v": "v", "dv": "v'", "ddv": "v''", "v*dv": "v v'", "v*ddv": "v v''",
           "dv*ddv": "v' v''", "v^2": "v²", "dv^2": "v'²", "ddv^2": "v''²"}


def _signed(value: float, term: str, first: bool) -> str:
    """One term of an equation, ``± |value| term`` (no sign before a positive first term)."""
    mag = _num(abs(value))
    if first:
        return f"{'-' if value < 0 else ''}{mag} {term}"
    return f"{'-' if value < 0 else '+'} {mag} {term}"


def _summary_source(d: Mapping, path: str | None) -> list[str]:
    """The ``model`` and ``data`` lines: the file, schema, version, series and its treatment."""
    data = d["data"]
    groups = data.get("groups") or []
    where = data.get("path") or f"({_source(d)} in memory)"
    src = [f"{where}", f"n = {data.get('n')} samples"]
    if groups:
        src.append(f"{len(groups)} trajectories ({', '.join(map(str, groups))})")
    src.append(f"dt = {_num(data.get('dt'))} s")
    src.append(f"velocities in {(data.get('units') or {}).get('velocity', '?')}")
    if data.get("resampled"):
        src.append("resampled onto the median step")
    if data.get("sign") == "flipped":
        src.append("sign flipped (the speed -v was fitted)")
    if data.get("smooth"):
        src.append(f"Savitzky-Golay {data['smooth'][0]},{data['smooth'][1]}")
    return [f"model      {path or ''}  (schema {d['schema']}, symfall {d['symfall_version']})",
            "data       " + ", ".join(src)]


def _summary_fit(fit: Mapping) -> list[str]:
    """The ``fit`` lines: α (and its rule), the terms, the residual (1/2n)‖Θb‖², the support."""
    rule = f"  ({fit['alpha_rule']})" if fit.get("alpha_rule") else ""
    extras = [f"terms: {'paper (4)' if len(fit.get('terms', [])) == 4 else 'all nine'}",
              f"residual (1/2n)‖Θb‖² = {_num(fit.get('residual'))}"]
    if fit.get("standardize"):
        extras.append("standardized")
    if fit.get("debias"):
        extras.append("debiased")
    if fit.get("constraint", "none") != "none":
        extras.append(f"constraint {fit['constraint']} (E Θb = 0)")
    return [f"fit        alpha = {_num(fit['alpha'])}{rule}", "           " + ", ".join(extras),
            f"           support: {', '.join(fit.get('support') or []) or '(none)'}"]


def _summary_equation(coefs: Mapping) -> list[str]:
    """The ``equation`` lines: the paper's form with β9, β6, β3, β1, and any other kept term."""
    betas = paper_betas(coefs)
    lines = ["equation   paper's form  β9 v''² + β6 v''v − β3 v'' − β1 v = 0   (docs/paper.md §1 labels)",
             "           β9 = {}, β6 = {}, β3 = {}, β1 = {}".format(
                 *(_num(betas[k]) for k in ("beta9", "beta6", "beta3", "beta1")))]
    parts_eq = [f"{_num(betas['beta9'])} v''²",
                f"{_num(betas['beta6'])} v''v" if betas["beta6"] >= 0 else f"({_num(betas['beta6'])}) v''v",
                f"{_num(betas['beta3'])} v''" if betas["beta3"] >= 0 else f"({_num(betas['beta3'])}) v''",
                f"{_num(betas['beta1'])} v" if betas["beta1"] >= 0 else f"({_num(betas['beta1'])}) v"]
    lines.append(f"           {parts_eq[0]} + {parts_eq[1]} − {parts_eq[2]} − {parts_eq[3]} = 0")
    others = [t for t in TERM_NAMES if t not in PAPER_TERMS.values() and coefs.get(t, 0.0) != 0.0]
    if others:
        full, first = [], True
        for t in TERM_NAMES:
            if coefs.get(t, 0.0) != 0.0:
                full.append(_signed(coefs[t], _PRETTY[t], first))
                first = False
        lines.append("           with the other terms kept by the fit:")
        lines.append("           " + " ".join(full) + " = 0")
    return lines


def _summary_params(params: Mapping, parts: Mapping, vunit: str) -> list[str]:
    """The ``params`` and ``parts`` lines: v̄, σ², λ [1/step], ω² [1/step²], c, d, k², the split."""
    lam, om = params.get("lam"), params.get("omega2")
    return [*_lines_params(params, parts, vunit, lam, om), *_chain_line(parts.get("chain"), ""),
            *_dwell_line(parts.get("dwell"), "")]


def _dwell_line(dwell, label: str) -> list[str]:
    """The semi-Markov chain's line (beyond the paper): each part's dwell law's table length and
    tail, and the fit's test of the geometric law."""
    if not isinstance(dwell, Mapping):
        return []
    laws = []
    for key in ("bursts", "gaps"):
        law = dwell.get(key) if isinstance(dwell.get(key), Mapping) else {}
        pmf = law.get("pmf") if isinstance(law.get("pmf"), list) else []
        test = law.get("geometric_test") if isinstance(law.get("geometric_test"), Mapping) \
            else {}
        p = f", geometric p = {_num(test.get('p_value'), 3)}" if test else ""
        laws.append(f"{key}: pmf to {len(pmf)} steps, tail ratio "
                    f"{_num(law.get('tail_ratio'), 4)}{p}")
    verdict = {False: "; the geometric law (the two-state chain's) is rejected: symfall match "
                      "--drive semi-markov draws from these laws",
               True: "; the geometric law is not rejected"}.get(dwell.get("geometric"), "")
    return [f"{label:<11}dwell laws (semi-Markov, beyond the paper): " + "; ".join(laws)
            + verdict]


def _chain_line(chain, label: str) -> list[str]:
    """The regime chain's line (beyond the paper): κ (± its standard error), p, q per step."""
    if not isinstance(chain, Mapping):
        return []
    se = chain.get("se")
    pm = f" ± {_num(se, 2)}" if isinstance(se, (int, float)) else ""
    why = (f"; not determined by these data: {chain.get('why')}"
           if chain.get("determined") is False else "")
    return [f"{label:<11}regime chain (beyond the paper): κ = {_num(chain.get('kappa'), 6)}{pm}, "
            f"p = {_num(chain.get('p'), 4)}, q = {_num(chain.get('q'), 4)} per step "
            f"({chain.get('estimator')}){why}"]


def _lines_params(params: Mapping, parts: Mapping, vunit: str, lam, om) -> list[str]:
    """The ``params`` and ``parts`` lines proper (see :func:`_summary_params`)."""
    return [
        f"params     v̄ = {_num(params.get('vbar'))} {vunit}, σ² = {_num(params.get('sigma2'))} ({vunit})², "
        f"λ = {_num(lam)} /step ({_num(params.get('lam_per_s'))} /s)",
        f"           ω² = {_num(om)} /step² ({_num(params.get('omega2_per_s2'))} /s²), "
        f"c = {_num(params.get('c'))} {vunit}, d = {_num(params.get('d'))}, k² = {_num(params.get('k2'))}",
        f"parts      threshold {_num(parts.get('threshold'))} {vunit}: w = {_num(parts.get('weight'), 4)}, "
        f"low (m1, var1) = ({_num(parts.get('m1'))}, {_num(parts.get('var1'))}), "
        f"high (m2, var2) = ({_num(parts.get('m2'))}, {_num(parts.get('var2'))})"]


def _summary_diagnostics(diag: Mapping) -> list[str]:
    """The ``stationary`` lines: each series' drift and ADF tests, and E v''/sd v''."""
    st = diag.get("stationary")
    lines = [f"stationary {'yes' if st else 'NO (the soft-Lasso model assumes a stationary regime)'}"]
    for t in diag.get("tests", []):
        label = f"trajectory {t['group']}" if t.get("group") is not None else "series"
        dr, adf = t.get("drift", {}), t.get("adf", {})
        crit = (adf.get("critical_values") or {}).get("5%")
        lines.append(
            f"           {label} (n = {t.get('n')}): drift z = {_num(dr.get('z'), 3)} "
            f"({'ok' if dr.get('passed') else 'drift'}), ADF t = {_num(adf.get('statistic'), 4)} "
            f"vs {_num(crit, 4)} at 5%, {adf.get('lags')} lags "
            f"({'no unit root' if adf.get('passed') else 'unit root not rejected'})")
    if "mean_ddv_over_sd" in diag:
        lines.append(f"           E v'' / sd v'' = {_num(diag.get('mean_ddv_over_sd'), 3)} "
                     "(the decomposition assumes E v'' = 0)")
    sl = diag.get("soft_lasso")
    if isinstance(sl, Mapping):
        lines.append(f"           soft Lasso E ζ/sd ζ = {_num(sl.get('E_zeta_over_sd_zeta'), 3)}, "
                     f"k² formula {_num(sl.get('k2_formula'), 5)} vs measured E ξ²/E η² "
                     f"{_num(sl.get('xi2_over_eta2_measured'), 5)}")
    if isinstance(diag.get("paper_refit"), Mapping):
        lines.append("warning    " + paper_refit_line(diag["paper_refit"]))
    return lines


def _summary_noise(tn) -> list[str]:
    """The ``noise`` line: the tracking-noise model, its level ± s.e., its share of E v''²."""
    if not isinstance(tn, Mapping):
        return []
    if tn.get("method") == "none":
        return ["noise      none: the moments are taken as measured (--tracking-noise none)"]
    where = "positions" if tn.get("observed") == "position" else "velocities"
    pm = f" ± {_num(tn.get('sigma_se'), 2)}" if tn.get("method") == "estimated" else ""
    share = tn.get("share_ddv2")
    share = f"; {_num(100 * share, 3)} % of the raw E v''²" if isinstance(share, float) else ""
    lik = noise_agreement(tn)
    return [f"noise      white tracking noise on the {where}, {tn.get('method')}: "
            f"σ = {_num(tn.get('sigma'), 4)}{pm} {tn.get('unit', '')}{share}; the moments are "
            "corrected for it" + (f" (the model-free band estimate); {lik}" if lik else "")]


_INTERVAL_KEYS = (("omega2", "ω²"), ("c", "c"), ("d", "d"), ("k2", "k²"), ("lam", "λ"),
                  ("epsilon", "ε"))


def _summary_intervals(iv, params: Mapping, d: Mapping) -> list[str]:
    """The ``95%`` lines: each parameter's interval, and what the data do not determine."""
    if not isinstance(iv, Mapping):
        return []
    cells = []
    for key, label in _INTERVAL_KEYS:
        r = iv.get(key)
        if isinstance(r, (list, tuple)) and len(r) == 2:
            cells.append(f"{label} [{_num(r[0], 4)}, {_num(r[1], 4)}]")
    lines = [f"95%        {', '.join(cells[:3])}", f"           {', '.join(cells[3:])}"
             f"  ({iv.get('replicates')} bootstrap replicates, the noise level's error included)"]
    lines += _coefficient_lines(iv)
    und = [dict(_INTERVAL_KEYS).get(k, k) for k in iv.get("undetermined") or []]
    if und:
        lines.append(f"NOT DETERMINED by these data: {', '.join(und)} (each 95% interval is wider "
                     f"than its value: {what_would_determine(d.get('tracking_noise'))})")
    return lines


def _coefficient_lines(iv) -> list[str]:
    """The ``95% coefs`` line of a nine-term fit's refitted coefficients (none without)."""
    if not isinstance(iv, Mapping):
        return []
    coefs = iv.get("coefficients") if isinstance(iv.get("coefficients"), Mapping) else {}
    terms = [f"{name} [{_num(r['interval'][0], 4)}, {_num(r['interval'][1], 4)}]"
             for name, r in (coefs.get("terms") or {}).items()
             if isinstance(r, Mapping) and isinstance(r.get("interval"), list)]
    if not terms:
        return []
    return [f"95% coefs  {', '.join(terms)}  (the least squares refitted on the selected "
            "support, conditional on it)"]


def paper_refit_line(record: Mapping) -> str:
    """The warning line of ``diagnostics.paper_refit`` (``symfall fit`` warns it, summary
    prints it)."""
    extra = ", ".join(map(str, record.get("extra_terms") or [])) or "?"
    share = record.get("extra_share_of_residual")
    share = (f"its residual is {100 * abs(share):.3g} % {'below' if share >= 0 else 'above'} the "
             "four-term refit's" if is_finite_number(share) and not isinstance(share, bool)
             else "the four-term refit's residual is 0")
    return (f"the nine-term fit keeps {extra} outside the paper's four terms ({share}); omega2, c, "
            "d, k2 and admissibility are those of the least-squares refit on v, ddv, v*ddv, ddv^2")


def _summary_admissibility(d: Mapping) -> list[str]:
    """The ``admissible`` (with the reason when not) and ``discretisation`` lines."""
    adm = d["admissible"]
    return [f"admissible {'yes' if adm else 'NO: ' + (d.get('reason') or 'no reason recorded')}",
            f"discretisation {d.get('discretisation')}"]


def _summary_epsilon(eps, discretisation) -> list[str]:
    """The ``epsilon`` line: the selected ε and every root (* selected, admissible or not)."""
    if not isinstance(eps, dict):
        return []
    roots = eps.get("roots") or []
    adm_r = eps.get("admissible") or []
    rs = ", ".join(
        f"{_num(r)}{'*' if i == eps.get('selected_index') else ''}"
        f"{'' if (i < len(adm_r) and adm_r[i]) else ' (not admissible)'}"
        for i, r in enumerate(roots) if isinstance(r, (int, float)))
    return [f"epsilon    {_num(eps.get('selected'))} (roots: {rs}; * selected, "
            f"{eps.get('discretisation', discretisation)} discretisation)"]


def _summary_mixture(d: Mapping) -> list[str]:
    """The ``mixture`` and ``epsilon`` lines, when ``symfall match`` has added a mixture."""
    mix = d.get("mixture")
    if not isinstance(mix, dict):
        return []
    desc = []
    for c in mix.get("components") or []:
        if isinstance(c, dict):
            mode = f", mode {_num(c.get('mode'))}" if c.get("mode") is not None else ""
            desc.append(f"({_num(c.get('a'))}, {_num(c.get('b'))}{mode})")
    return [
        f"mixture    {mix.get('family')} ({mix.get('source')}), w = {_num(mix.get('weight'), 4)}, "
        f"components {' '.join(desc)}",
        f"           mean = {_num(mix.get('mean'))}, variance = {_num(mix.get('variance'))}, "
        f"k² = {_num(mix.get('k2'))}",
        *(_chain_line(mix.get("chain"), "noise") if mix.get("noise") == "markov" else []),
        *(_dwell_line(mix.get("chain"), "noise") if mix.get("noise") == "semi-markov" else []),
        *_summary_epsilon(mix.get("epsilon"), d.get("discretisation"))]




_num = number_text


# --------------------------------------------------------------------------------------------
# The one-line repr and the notebook's HTML table
# --------------------------------------------------------------------------------------------
def _simulable(d: Mapping) -> str:
    """``simulable (family, source)`` when an admissible model has a mixture with a selected ε,
    else why not (in a few words)."""
    mix = d.get("mixture")
    if not d.get("admissible"):
        return "not simulable"
    if not isinstance(mix, Mapping):
        return "no mixture yet"
    eps = mix.get("epsilon")
    if not (isinstance(eps, Mapping) and is_finite_number(eps.get("selected"))
            and not isinstance(eps.get("selected"), bool)):
        return "mixture without epsilon"
    return f"simulable ({str(mix.get('family'))[:12]}, {str(mix.get('source'))[:14]})"


def _source(d: Mapping) -> str:
    """The data file's name (not its folder), or ``arrays``."""
    path = (d.get("data") or {}).get("path")
    if not path:
        given = ((d.get("data") or {}).get("input") or {}).get("source")
        return str(given)[:12] if given else "arrays"
    name = str(path).replace("\\", "/").rsplit("/", 1)[-1]
    return name if len(name) <= 32 else name[:31] + "…"


def repr_text(d: Mapping) -> str:
    """``Model(terms …, v̄ = …, ω² = …, λ = …, admissible, simulable …, source …)``: one line
    of at most 200 characters."""
    fit, params = d.get("fit") or {}, d.get("params") or {}
    terms = fit.get("support") if isinstance(fit.get("support"), (list, tuple)) else []
    terms = ", ".join(map(str, terms)) or "none"
    unit = ((d.get("data") or {}).get("units") or {}).get("velocity") or "?"
    unit = "" if unit in ("?", "unknown") else f" {str(unit)[:12]}"
    text = (f"Model(terms [{terms}], v̄ = {_num(params.get('vbar'), 4)}{unit}, "
            f"ω² = {_num(params.get('omega2'), 4)} /step², λ = {_num(params.get('lam'), 4)} "
            f"/step, {'admissible' if d.get('admissible') else 'not admissible'}, "
            f"{_simulable(d)}, source {_source(d)})")
    return text if len(text) <= 200 else text[:198] + "…)"


def _html_rows(d: Mapping, path: str | None) -> list[tuple[str, str]]:
    """(label, text) rows of the HTML table: the summary's lines, grouped by their label."""
    rows: list[tuple[str, str]] = []
    for line in summary_text(d, path).splitlines():
        label, text = line[:11].strip(), line[11:].strip()
        if label.startswith("discretisation"):
            label, text = "discretisation", line[len("discretisation"):].strip()
        if not label and rows:
            rows[-1] = (rows[-1][0], rows[-1][1] + "\n" + text)
        else:
            rows.append((label, text))
    return rows


def html_table(d: Mapping, path: str | None = None) -> str:
    """The model as an HTML table (``Model._repr_html_``): the one-line repr as caption, then
    the summary's sections; every text is escaped."""
    body = "".join(
        f"<tr><th style='text-align:left;vertical-align:top'>{html.escape(label)}</th>"
        f"<td style='text-align:left;white-space:pre-wrap'>{html.escape(text)}</td></tr>"
        for label, text in _html_rows(d, path))
    return (f"<table class='symfall-model'><caption style='text-align:left'>"
            f"{html.escape(repr_text(d))}</caption>{body}</table>")

