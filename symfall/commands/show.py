"""``symfall show MODEL.json``: a model file, readable at a glance.

Prints the fitted equation in the paper's form β9 v''² + β6 v''v − β3 v'' − β1 v = 0 (with the
numbers, and the other library terms when the fit kept some), the parameters, the two parts,
the diagnostics, and the mixture and ε when ``symfall match`` has added them.
"""

from __future__ import annotations

import json
import math

from ..errors import SymfallError


def register(subparsers) -> None:
    """Add the ``show`` sub-command."""
    p = subparsers.add_parser(
        "show", help="print a model file in a readable form",
        description="Print a model file (symfall.model/1): the fitted equation in the paper's "
        "form, the parameters, the two-part split, the diagnostics, and the mixture and epsilon "
        "when present.",
    )
    p.add_argument("model", metavar="MODEL.json", help="model file written by symfall fit")
    p.add_argument("--json", action="store_true", help="print the validated JSON instead")
    p.set_defaults(func=run)


def run(args) -> int:
    """Load (validate) the model and print it."""
    from ..model import load_model

    model = load_model(args.model)
    inadmissible = None
    if model.mixture is not None:  # the checks `symfall simulate` makes of a mixture
        from ..errors import InadmissibleError
        from ..simulation.setup import setup_from_model

        try:
            setup_from_model(model)
        except InadmissibleError as exc:  # shown, not refused (docs/model-file.md)
            inadmissible = str(exc)
        except SymfallError as exc:
            raise SymfallError(f"{args.model}: invalid mixture: {exc}") from None
    if args.json:
        try:
            print(json.dumps(model.to_dict(), indent=2, allow_nan=False))
        except ValueError:
            raise SymfallError(f"{args.model} holds NaN or infinite numbers: not valid JSON "
                               "output") from None
    else:
        print(format_model(model, args.model))
        if inadmissible is not None and model.admissible:
            print(f"simulable  NO: {inadmissible}")
    return 0


def _num(x, digits: int = 6) -> str:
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
    mag = _num(abs(value))
    if first:
        return f"{'-' if value < 0 else ''}{mag} {term}"
    return f"{'-' if value < 0 else '+'} {mag} {term}"


def format_model(model, path: str | None = None) -> str:
    """The human-readable summary of a :class:`~symfall.model.Model` (several lines)."""
    from ..symbolic.expressions import PAPER_TERMS, TERM_NAMES, paper_betas

    d = model.to_dict()
    data, fit, params, parts, diag = d["data"], d["fit"], d["params"], d["parts"], d["diagnostics"]
    coefs = fit["coefficients"]
    betas = paper_betas(coefs)
    vunit = (data.get("units") or {}).get("velocity", "?")
    lines = []
    lines.append(f"model      {path or ''}  (schema {d['schema']}, symfall {d['symfall_version']})")
    groups = data.get("groups") or []
    src = [f"{data.get('path')}", f"n = {data.get('n')} samples"]
    if groups:
        src.append(f"{len(groups)} trajectories ({', '.join(map(str, groups))})")
    src.append(f"dt = {_num(data.get('dt'))} s")
    if data.get("resampled"):
        src.append("resampled onto the median step")
    if data.get("sign") == "flipped":
        src.append("sign flipped (the speed -v was fitted)")
    if data.get("smooth"):
        src.append(f"Savitzky-Golay {data['smooth'][0]},{data['smooth'][1]}")
    lines.append("data       " + ", ".join(src))
    rule = f"  ({fit['alpha_rule']})" if fit.get("alpha_rule") else ""
    lines.append(f"fit        alpha = {_num(fit['alpha'])}{rule}")
    extras = [f"terms: {'paper (4)' if len(fit.get('terms', [])) == 4 else 'all nine'}",
              f"residual (1/2n)|Theta b|^2 = {_num(fit.get('residual'))}"]
    if fit.get("standardize"):
        extras.append("standardized")
    if fit.get("debias"):
        extras.append("debiased")
    lines.append("           " + ", ".join(extras))
    lines.append(f"           support: {', '.join(fit.get('support') or []) or '(none)'}")

    # the equation in the paper's form
    lines.append("equation   paper's form  β9 v''² + β6 v''v − β3 v'' − β1 v = 0   (NOTES.md §1 labels)")
    lines.append("           β9 = {}, β6 = {}, β3 = {}, β1 = {}".format(
        *(_num(betas[k]) for k in ("beta9", "beta6", "beta3", "beta1"))))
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

    lam, om = params.get("lam"), params.get("omega2")
    lines.append(
        f"params     vbar = {_num(params.get('vbar'))} {vunit}, sigma2 = {_num(params.get('sigma2'))} ({vunit})², "
        f"lam = {_num(lam)} /step ({_num(params.get('lam_per_s'))} /s)")
    lines.append(
        f"           omega2 = {_num(om)} /step² ({_num(params.get('omega2_per_s2'))} /s²), "
        f"c = {_num(params.get('c'))} {vunit}, d = {_num(params.get('d'))}, k2 = {_num(params.get('k2'))}")
    lines.append(
        f"parts      threshold {_num(parts.get('threshold'))} {vunit}: w = {_num(parts.get('weight'), 4)}, "
        f"low (m1, var1) = ({_num(parts.get('m1'))}, {_num(parts.get('var1'))}), "
        f"high (m2, var2) = ({_num(parts.get('m2'))}, {_num(parts.get('var2'))})")

    st = diag.get("stationary")
    lines.append(f"stationary {'yes' if st else 'NO (the soft-Lasso model assumes a stationary regime)'}")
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
    adm = d["admissible"]
    lines.append(f"admissible {'yes' if adm else 'NO: ' + (d.get('reason') or 'no reason recorded')}")
    lines.append(f"discretisation {d.get('discretisation')}")

    mix = d.get("mixture")
    if isinstance(mix, dict):
        comps = mix.get("components") or []
        desc = []
        for c in comps:
            if isinstance(c, dict):
                mode = f", mode {_num(c.get('mode'))}" if c.get("mode") is not None else ""
                desc.append(f"({_num(c.get('a'))}, {_num(c.get('b'))}{mode})")
        lines.append(
            f"mixture    {mix.get('family')} ({mix.get('source')}), w = {_num(mix.get('weight'), 4)}, "
            f"components {' '.join(desc)}")
        lines.append(
            f"           mean = {_num(mix.get('mean'))}, variance = {_num(mix.get('variance'))}, "
            f"k2 = {_num(mix.get('k2'))}")
        eps = mix.get("epsilon")
        if isinstance(eps, dict):
            roots = eps.get("roots") or []
            adm_r = eps.get("admissible") or []
            rs = ", ".join(
                f"{_num(r)}{'*' if i == eps.get('selected_index') else ''}"
                f"{'' if (i < len(adm_r) and adm_r[i]) else ' (not admissible)'}"
                for i, r in enumerate(roots) if isinstance(r, (int, float)))
            lines.append(f"epsilon    {_num(eps.get('selected'))} (roots: {rs}; * selected, "
                         f"{eps.get('discretisation', d.get('discretisation'))} discretisation)")
    return "\n".join(lines)
