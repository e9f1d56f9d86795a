"""``report.md``: the report's Markdown, section by section, from ``report.json``'s content.

Sections: 1 the fitted ADE (model-equation) with its bootstrap intervals, 2 the derived
parameters, 3 the two parts beside the paper's, 4 the six superpositions and ε
(epsilonequation), 5 moment matching beside Example 2, 6 the pattern statistics, 7 what the
numbers say (:mod:`symfall.report.findings`), 8 persistent bursts, beyond the paper
(:mod:`symfall.report.burst_text`), 9 the figures, and how to reproduce the report.
Velocities in the data's unit, time in steps unless it says seconds.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .burst_text import bursts_section
from .model_text import headline_section
from .quoting import markdown_text, visible
from .figures import squared_unit
from .noise_text import noise_description, noise_section, refit_section
from .findings import findings

__all__ = ["report_markdown", "figure_title", "cited_figures"]

_FIGURE_TITLES = {
    "1": "The velocity series, one line per group",
    "2": "The (v, v'') data and the fitted ADE",
    "3": "The histogram of the velocity and the superpositions",
    "4": "Simulated velocity, the two-part Wigner superposition F_W2 by rule of thumb",
    "5": "Simulated velocity, the two-part uniform superposition F_u2 by rule of thumb",
    "6": "Simulated velocity, the two-part triangular superposition F_t2 by rule of thumb",
    "7": "Simulated velocity, the two-part Wigner superposition F_W2 moment matched",
    "8": "Simulated velocity, the two-part uniform superposition F_u2 moment matched",
    "9": "Simulated velocity, the two-part triangular superposition F_t2 moment matched",
    "10": "Nine random initial values, {long_run}",
    "11": "6500 iterations in nine windows, {long_run}",
    "12": "Pattern statistics of every simulation beside the data's (not in the paper)",
    "13": "Persistent bursts: the data, the iid and the regime-switching simulations on one "
          "time axis, and their autocorrelations to lag 50 (beyond the paper)",
    "14": "Out of sample, in observation space: the held-out data and every model's simulation "
          "read as the data were on one time axis, their autocorrelations with the data's "
          "band, and their bursts with the data's band (beyond the paper)",
}


def figure_title(r: Mapping, key: str) -> str:
    """Figure ``key``'s caption in words (10 and 11 name the superposition they simulate)."""
    long_run = r.get("long_run") or "mm-triangular"
    what = ("the moment-matched triangular superposition" if long_run == "mm-triangular"
            else f"the superposition `{long_run}` (fallback: no moment-matched triangular one)")
    return _FIGURE_TITLES[key].format(long_run=what)


def cited_figures(text: str) -> list[int]:
    """The figure numbers ``text`` cites ("Figure N", "Fig. N"), outside the lines that say a
    figure was not drawn."""
    import re

    return [int(m.group(1)) for line in text.splitlines() if "not drawn" not in line
            for m in re.finditer(r"\bFig(?:ure|\.)\s+(\d+)", line)]


# --------------------------------------------------------------------------------------------
# Cells and tables
# --------------------------------------------------------------------------------------------
def _g(x: Any, digits: int = 4) -> str:
    """A table cell: a number to ``digits`` significant digits, yes/no, or — for none/NaN."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if not math.isfinite(x):
        return "—"
    return f"{x:.{digits}g}"


def _table(header: list[str], rows: list[list[Any]]) -> str:
    """A Markdown table (strings as they are, numbers through :func:`_g`)."""
    out = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(c if isinstance(c, str) else _g(c) for c in r) + " |")
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------
def report_markdown(r: Mapping) -> str:
    """The whole ``report.md`` from ``report.json``'s content ``r``."""
    unit = (r["data"].get("units") or {}).get("velocity")
    unit = markdown_text(unit) if unit and unit != "unknown" else "velocity units"
    L = [*_title(r), *headline_section(r, unit, _table), *_provenance(r, unit),
         *_fit_section(r, unit),
         *_parameters_section(r, unit),
         *_parts_section(r, unit), *_superpositions_section(r), *_matching_section(r),
         *_patterns_section(r, unit), *_findings_section(r),
         *bursts_section(r, 8, unit, squared_unit(unit)), *_figures_section(r),
         *_reproduce_section(r)]
    return visible("\n".join(L), newlines=True)


def _title(r: Mapping) -> list[str]:
    """The title and, for the shipped benchmark, that the data is synthetic: the first screen
    is the title and then the headline (what the data determine)."""
    L = ["# symfall report: the soft-Lasso model on " + markdown_text(r["data"]["label"]), ""]
    if r["data"]["synthetic"]:
        L += ["> **The data is synthetic.** The paper's measured series is not published "
              "(docs/paper.md §6); this report runs the method on symfall's benchmark series, "
              "generated by a documented stochastic model of a sphere settling in a wormlike "
              "micellar fluid (`symfall.series.synthetic`), not by the soft-Lasso recursion. Its "
              "numbers are not the paper's measurements.", ""]
    return L


def _provenance(r: Mapping, unit: str) -> list[str]:
    """After the headline: the file and its hash, how it was read, and how the report was
    made."""
    L = []
    if not r["data"]["synthetic"]:
        groups = r["data"].get("groups") or []
        column = (r["data"].get("columns") or {}).get("group")
        L.append(f"Data: {markdown_text(r['data']['path'])} (sha256 "
                 f"`{r['data']['sha256'][:16]}…`)"
                 + (f", {len(groups)} groups (column {markdown_text(column)}): one fit over all "
                    "of them (each "
                    "group's derivatives and lags taken within it), each group drawn on its own, "
                    "never joined to the next" if len(groups) > 1 else "") + ".")
        if r["data"].get("read"):
            L += ["", f"Read: {markdown_text(r['data']['read'])}."]
        L.append("")
    L.append(f"symfall {r['symfall_version']}, seed {r['seed']}, {r['data']['n']} samples at "
             f"dt = {r['data']['dt']:.4g} s; velocities in {unit}, time in steps (one step = one "
             f"sample) unless it says seconds. Made in {r.get('seconds', float('nan')):.1f} s by "
             "`symfall report`.")
    L.append("")
    return L


def _fit_section(r: Mapping, unit: str) -> list[str]:
    """Section 1: the four-term fit (model-equation) and its bootstrap 95 % intervals."""
    b = r["fit"]["paper_betas"]
    iv = r["intervals"]
    names = {"beta9": "β9 (v''²)", "beta6": "β6 (v v'')", "beta3": "β3 (v'')", "beta1": "β1 (v)",
             "omega2": "ω² = β6/(2β9) [1/step²]", "c": f"c = β3/β6 [{unit}]",
             "d": "d, 1 − d = 2β1β9/(β3β6)", "k2": "k² = (σ² + 2v̄c(1−d))/σ²",
             "lam": "λ [1/step]", "epsilon": "ε (the ε equation)"}
    return [
        "## 1. The paper's estimator: the fitted ADE (the paper's model equation)", "",
        f"{_fit_description(r['fit'], unit)}: β9 v''² + β6 v''v − β3 v'' − β1 v = 0 with "
        f"β9 = {b['beta9']:.6g}, β6 = {b['beta6']:.6g}, β3 = {b['beta3']:.6g}, "
        f"β1 = {b['beta1']:.6g} (the paper's labels, docs/paper.md §1). Residual "
        f"(1/2n)‖Θβ‖² = {r['fit']['residual']:.4g}." + (
            " Every number below comes from this fit." if r.get("estimator") == "paper" else
            " Its ω², c, d, k², ε are the paper's estimator's, beside the model's (above); the "
            "superpositions and simulations below use the model's."), "",
        f"95 % intervals: {iv['method']}, {iv['replicates']} replicates, blocks of "
        f"{iv['block_length']} samples.", "",
        _table(["quantity", "estimate", "95 % interval", "bootstrap s.e."],
               [[names[k], v["estimate"], f"[{_g(v['lo'])}, {_g(v['hi'])}]", v["se"]]
                for k, v in iv["rows"].items()]), "",
        *noise_section(r, unit, _table),
        *_fits_compared(r.get("fits_compared") or [], unit),
        *refit_section(r),
    ]


def _fit_description(fit: Mapping, unit: str) -> str:
    """How the report's fit was made: its terms, constraint, derivatives and noise correction."""
    four = len(fit.get("terms") or []) == 4
    how = ("Four-term least squares (α = 0, β9 = 1" if four and not fit.get("alpha") else
           f"The {len(fit.get('terms') or [])}-term L1 fit (α = {_g(fit.get('alpha'))}, β9 = 1")
    how += ", constrained to E ζ = 0: the soft Lasso's premise, docs/paper.md §2)" \
        if fit.get("constraint") == "soft-lasso" else ", no constraint)"
    smooth = fit.get("smooth")
    if smooth:
        how += f" on Savitzky–Golay derivatives (window {smooth[0]}, order {smooth[1]})"
    else:
        how += " on plain central differences"
    return how + noise_description(fit.get("tracking_noise"), unit)


def _fits_compared(fits: list, unit: str) -> list[str]:
    """The report's fit beside the unconstrained fit on raw differences, with E ζ and k²."""
    if len(fits) < 2:
        return []
    def label(f):
        return (("soft Lasso (E ζ = 0)" if f["constraint"] == "soft-lasso" else "unconstrained")
                + (f", SG {f['smooth'][0]},{f['smooth'][1]}" if f["smooth"] else "")
                + (", noise-corrected" if f.get("tracking_noise") not in (None, "none")
                   else ", uncorrected"))
    rows = [["ω² [1/step²]", "omega2"], [f"c [{unit}]", "c"], ["d", "d"], ["λ [1/step]", "lam"],
            ["k² (formula)", "k2"], ["ε", "epsilon"],
            ["E ξ²/E η² (measured)", "xi2_over_eta2_measured"],
            ["E ζ / sd ζ", "E_zeta_over_sd_zeta"], ["residual (1/2n)‖Θβ‖²", "residual"]]
    return ["The report's fit beside the same fit with no tracking-noise correction (the soft "
            "Lasso needs the formula k² to equal the measured E ξ²/E η², which E ζ = 0 makes "
            "so):", "",
            _table(["quantity", *(label(f) for f in fits)],
                   [[name, *(f.get(key) for f in fits)] for name, key in rows]), ""]


def _parameters_section(r: Mapping, unit: str) -> list[str]:
    """Section 2: the model's v̄, σ², λ [1/step], ω² [1/step²], k², ε (c, d for the paper's
    estimator; s, φ and σ_u² for the likelihood's), and the stationarity diagnostic."""
    p, dt = r["params"], r["data"]["dt"]
    lik = r.get("estimator") == "likelihood"
    rows = [["v̄ (mean velocity)", p["vbar"], unit, "—"],
            ["σ² (variance: the recursion's γ(0))" if lik else "σ² (variance)", p["sigma2"],
             squared_unit(unit), "—"],
            ["λ (the recursion's own, (1 − ρ(2))/2)" if lik else
             "λ = sqrt(E v'² / E (v − v̄)²)", p["lam"], "1/step", _g(p["lam"] / dt) + " 1/s"],
            ["ω²" + (" = s − ελ" if lik else ""), p["omega2"], "1/step²",
             _g(p["omega2"] / dt**2) + " 1/s²"]]
    if lik:
        rows += [["s = ω² + ελ", p.get("s"), "1/step²", "—"],
                 ["k² (the variance identity at ε)", p["k2"], "1", "—"],
                 ["ε", p.get("epsilon"), "1", "—"], ["φ1, φ2", f"{_g(p.get('phi1'))}, "
                                                      f"{_g(p.get('phi2'))}", "1", "—"],
                 ["σ_u² (innovation variance)", p.get("sigma_u2"), squared_unit(unit), "—"],
                 ["c, d", "not identified by the recursion (the paper's: §1)", "—", "—"]]
    else:
        rows += [["c", p["c"], unit, "—"], ["d", p["d"], "1", "—"],
                 ["k² = (σ² + 2v̄c(1−d))/σ² (data moments)", p["k2"], "1", "—"]]
    return [
        "## 2. Derived parameters" + (" (the model's)" if lik else ""), "",
        _table(["parameter", "value", "unit", "per second"], rows), "",
        f"Stationarity diagnostic: {'stationary' if r['stationary'] else '**NOT stationary**'} "
        "(drift test between halves and an augmented Dickey–Fuller test; `symfall show`)."
        + ("" if r["stationary"] else " The soft-Lasso model assumes a stationary regime: read "
           "what follows as the model of a series it does not describe."), "",
    ]


def _parts_section(r: Mapping, unit: str) -> list[str]:
    """Section 3: the split (its method, section 8 says more) and the two parts' moments (beside
    the paper's for the benchmark only: a user's data is never graded against the paper's
    numbers)."""
    parts = r["parts"]
    rule = {"gaussian-mixture": "a two-component Gaussian mixture finds the gap between the "
                                "parts and Otsu's criterion places the threshold in it (section 8)",
            "otsu": "Otsu's threshold", "given": "the given threshold"}.get(
        parts.get("rule"), "the threshold")
    head = [f"The split, {rule}: {parts['threshold']:.4g} {unit}; low part "
            f"n1 = {parts.get('n1')}, high part n2 = {parts.get('n2')}.", ""]
    if r.get("parts_vs_paper"):
        return [
            "## 3. The two parts of the velocity distribution, beside the paper's", "", *head,
            _table(["quantity", "data", "paper", "deviation", "tolerance", "within"],
                   [[row["quantity"], row["data"], row["paper"],
                     _g(row["deviation"], 3) + (" (abs)" if row["kind"] == "abs" else " (rel)"),
                     _g(row["tolerance"]), row["within"]] for row in r["parts_vs_paper"]]), "",
        ]
    u2 = squared_unit(unit)
    rows = [["weight w (share of the low part)", parts["weight"], "1"]]
    for i in (1, 2):
        lo, hi = parts.get(f"range{i}") or (None, None)
        rows += [[f"m{i} (mean of part {i})", parts[f"m{i}"], unit],
                 [f"var{i} (variance of part {i})", parts[f"var{i}"], u2],
                 [f"range of part {i}", f"[{_g(lo)}, {_g(hi)}]", unit]]
    return ["## 3. The two parts of the velocity distribution", "", *head,
            _table(["quantity", "value", "unit"], rows), ""]


def _superposition_row(s: Mapping, figures: Mapping) -> list:
    """One superposition's row: v̄, σ_η², k², every ε root (admissible ✓, ρ), the selected ε
    (its figure cited only when drawn)."""
    fig = f"Fig. {s['figure']}" if str(s["figure"]) in figures else "— (not drawn)"
    if "failed" in s:
        return [fig, s["source"], s["family"], "failed: " + s["failed"],
                "—", "—", "—", "—", "—"]
    eps = s["epsilon"]
    roots = "; ".join(
        f"{_g(x, 5)}{' ✓' if ok else ''} (ρ {_g(rho, 4)})"
        for x, ok, rho in zip(eps["roots"], eps["admissible"], eps["spectral_radius"]))
    return [fig, s["source"], s["label"], s["mean"], s["variance"],
            s["k2"], roots, _g(eps["selected"], 6), f"`{s['model_file']}`"]


def _superpositions_section(r: Mapping) -> list[str]:
    """Section 4: the six superpositions and the roots of the ε equation (epsilonequation)."""
    return [
        "## 4. The six superpositions and ε (the ε equation)", "",
        (("v̄ and σ_η² are the superposition's mean and variance; ε is the model's, held (the "
          "recursion's likelihood fixed it from the motion's dynamics), and k² is the one the "
          "variance identity, the ε equation read for k², gives at that ε (docs/paper.md §9), so "
          "the simulated variance is σ_η²; every root of the ε equation with that k² is listed "
          "with its admissibility and the spectral radius ρ of the AR(2) recursion, the model's ε "
          "is the one selected. ") if r.get("estimator") == "likelihood" else
         ("v̄ and σ_η² are the superposition's mean and variance, k² = (σ_η² + 2v̄c(1−d))/σ_η² "
          "with the fit's c and d (docs/paper.md §3); every root of the ε equation is listed "
          "with its admissibility (ε > 0, 0 < ω² + ελ < 2) and the spectral radius ρ of the "
          "AR(2) recursion; the admissible root with the smallest ρ is selected. ")) +
        "The model files are "
        f"in `{r['models_dir']}/`" + (f", their simulator as C in `{r['models_dir']}/c/`."
                                      if r.get("exported_c") else
                                      " (the simulator of any one as standalone C: `symfall "
                                      "codegen MODEL.json -o DIR`)."), "",
        *_supports_text(r), "",
        _table(["figure", "source", "superposition", "v̄", "σ_η²", "k²", "ε roots (✓ admissible)",
                "selected ε", "model file"],
               [_superposition_row(s, r["figures"]) for s in r["superpositions"]]),
        "", *_fallback_text(r),
    ]


def _supports_text(r: Mapping) -> list[str]:
    """Where the rule of thumb's supports came from (the paper's, the data's, or given)."""
    rot = r.get("rule_of_thumb") or {}
    if not rot.get("supports"):
        return []
    (a1, b1), (a2, b2) = rot["supports"]
    return [f"Rule-of-thumb supports [{_g(a1)}, {_g(b1)}] and [{_g(a2)}, {_g(b2)}]: "
            f"{rot['rule']}."]


def _fallback_text(r: Mapping) -> list[str]:
    """Why a superposition failed or was built with a fallback, and what replaced it."""
    L = [f"- `{name}` was built with a fallback. Why: {note}." for name, note
         in (r.get("fallbacks") or {}).items()]
    L += [f"- `{s['name']}` could not be built: {s['failed']}." for s in r["superpositions"]
          if "failed" in s]
    long_run = r.get("long_run")
    if long_run and long_run != "mm-triangular":
        L.append(f"- Figures 10 and 11 (initial values, long run) simulate `{long_run}` instead "
                 "of the moment-matched triangular superposition, which could not be built.")
    return [*L, ""] if L else []


def _support(xs) -> str:
    """A support (a, b) or (a, mode, b) to four decimals, — for none."""
    return "—" if xs is None else "(" + ", ".join(f"{x:.4f}" for x in xs) + ")"


def _matching_section(r: Mapping) -> list[str]:
    """Section 5: moment matching from the paper's moments and from the data, beside Example 2
    (the paper's columns for the benchmark only)."""
    if not r["data"]["synthetic"]:
        rows = [[m["family"], str(m["part"]), _support(m["from_data_parts"])]
                for m in r["matching"]]
        return [
            "## 5. Moment matching to this data's parts", "",
            "Each part matched by mean and variance (triangular: the midpoints of the parts' "
            "observed ranges, moved into the feasible band when section 4 says so).", "",
            _table(["family", "part", "support matched to the data"], rows), "",
        ]
    rows = [[m["family"], str(m["part"]), _support(m["paper"]), _support(m["from_paper_moments"]),
             _g(m["max_abs_difference"], 2), _support(m["from_data_parts"])]
            for m in r["matching"]]
    return [
        "## 5. Moment matching beside the paper's Example 2", "",
        "‘from the paper's moments’ matches the paper's printed (m, σ²) of each part (docs/paper.md §5; "
        "triangular: midpoints 2.5770 and 7.25855 kept); ‘from the data’ matches this data's parts "
        "(triangular: the midpoints of the parts' observed ranges).", "",
        _table(["family", "part", "paper (printed)", "symfall, from the paper's moments",
                "max |difference|", "symfall, from the data"], rows), "",
    ]


def _pm(d: Mapping, key: str, spread_key: str | None = None) -> str:
    """A statistic with its spread across runs, ``value ± spread``."""
    v = d.get(key)
    s = (d.get("run_spread") or {}).get(spread_key or key)
    return _g(v) + (f" ± {_g(s, 2)}" if s is not None else "")


def _pattern_rows(pat: Mapping) -> list[list]:
    """The pattern-statistics rows: the data's, then one per simulation."""
    data = pat["data"]
    rows = [["data", _pm(data, "mean"), _pm(data, "variance"), _g(data["acf"][1]),
             _pm(data, "share_above"), data["burst_rate_per_1000_steps"],
             data["burst_mean_duration_steps"], "—",
             _g((data["window_spread"] or {}).get("mean"))]]
    for name, d in pat["simulations"].items():
        rows.append([name, _pm(d, "mean"), _pm(d, "variance"),
                     _g(d["acf"][1]) + f" ± {_g((d.get('run_spread') or {}).get('lag1'), 2)}",
                     _pm(d, "share_above"), d["burst_rate_per_1000_steps"],
                     d["burst_mean_duration_steps"], d["w1"],
                     _g((d["window_spread"] or {}).get("mean"))])
    return rows


def _patterns_section(r: Mapping, unit: str) -> list[str]:
    """Section 6: the pattern statistics of the data and of every simulation (Figure 12)."""
    pat = r["patterns"]
    if not pat["simulations"]:
        return ["## 6. Pattern statistics", "", "Not computed: they come with Figure 12, which "
                "this report did not draw (`--figures`).", ""]
    return [
        "## 6. Pattern statistics", "",
        f"Threshold {r['parts']['threshold']:.4g} {unit} (the data's split) for the sudden "
        f"accelerations. Each simulation: {pat['stats_runs']} runs of {pat['stats_steps']} steps "
        "from random initial values (1000 burn-in steps dropped); ± is the spread (std) across "
        "the runs. W1: Wasserstein-1 distance of the simulated velocity's distribution to the "
        "data's. Bursts: robust to tracking noise (hysteresis of band 2 σ_e about the split, "
        "σ_e the fit's tracking noise on the velocity, and a minimum dwell of 3 steps; each "
        "simulation read as the data were, the fit's tracking noise added; docs/paper.md "
        "§7); the plain single-threshold excursions are in report.json.", "",
        _table(["series", "mean", "variance", "lag-1 acf", "share above", "bursts /1000 steps",
                "mean burst duration [steps]", "W1 to data", "window std of mean"], _pattern_rows(pat)),
        "",
        "Superposition names: `rot-` rule of thumb (Example 1), `mm-` moment matched (Example 2).",
        "",
    ]


def _findings_section(r: Mapping) -> list[str]:
    """Section 7: the statements of :func:`symfall.report.findings.findings`, as a list."""
    lines = findings(r) if r["patterns"]["simulations"] else []
    if not lines:
        return ["## 7. What the numbers say", "", "Nothing to say without the pattern "
                "statistics (section 6).", ""]
    return ["## 7. What the numbers say", "", *(f"- {line}" for line in lines), ""]


def _figures_section(r: Mapping) -> list[str]:
    """Section 9: every figure drawn (title and image) or why it was not drawn."""
    L = ["## 9. Figures", ""]
    for key in _FIGURE_TITLES:
        title = figure_title(r, key)
        if key in r["figures"]:
            L += [f"**Figure {key}.** {title}", "", f"![Figure {key}]({r['figures'][key]})", ""]
        elif key in r["skipped_figures"]:
            L += [f"**Figure {key}** ({title}): not drawn ({r['skipped_figures'][key]}).", ""]
    return L


def _reproduce_section(r: Mapping) -> list[str]:
    """The command line that makes this report again."""
    return ["## Reproduce", "", "```sh", "symfall report" + _data_options(r)
            + f" --seed {r['seed']}" + _run_options(r) + " -o DIR", "```", ""]


def _run_options(r: Mapping) -> str:
    """The counts and the figures of this report, where they are not the defaults."""
    from .settings import BOOTSTRAP_REPLICATES

    words = []
    replicates = (r.get("intervals") or {}).get("replicates")
    if replicates not in (None, BOOTSTRAP_REPLICATES):
        words += ["--replicates", str(replicates)]
    pat = r.get("patterns") or {}
    for option, key, default in (("--stats-steps", "stats_steps", 100_000),
                                 ("--stats-runs", "stats_runs", 8)):
        if pat.get(key) not in (None, default):
            words += [option, str(pat[key])]
    if any("--figures" in why for why in r["skipped_figures"].values()):
        asked = [k for k in _FIGURE_TITLES if "--figures" not in r["skipped_figures"].get(k, "")]
        words += ["--figures", ",".join(asked)]
    return "".join(f" {w}" for w in words)


#: ``symfall report``'s option of each keyword of the series reader (``--data``'s options).
_READ_OPTIONS = {"time_col": "--time-col", "velocity_col": "--velocity-col",
                 "position_col": "--position-col", "group_col": "--group", "fps": "--fps",
                 "scale": "--scale", "trim": "--trim", "delimiter": "--delimiter",
                 "max_gap": "--max-gap"}


def _read_words(options: Mapping) -> list[str]:
    """The command-line words of the reader's keywords (defaults left out)."""
    words = []
    for key, value in options.items():
        if value is None:
            continue
        if key == "drop_nonfinite":
            words += ["--drop-nonfinite"] if value else []
        elif key == "resample":
            words += [] if value else ["--no-resample"]
        elif key == "split_gaps":
            words += ["--split-gaps"] if value else []
        elif key == "sign":
            words += [] if value == "auto" else ["--sign", str(value)]
        else:
            words += [_READ_OPTIONS.get(key, "--" + key.replace("_", "-")), f"{value:g}"
                      if isinstance(value, float) else str(value)]
    return words


def _shell(word) -> str:
    """A word of the reproducing command as a shell reads it, control characters shown."""
    import shlex

    return visible(shlex.quote(str(word)))


def _data_options(r: Mapping) -> str:
    """The options that read this report's series again (none for the shipped benchmark)."""
    d = r["data"]
    if d["synthetic"]:
        return ""
    words = ["--data", d["path"], *_read_words(d.get("read_options") or {})]
    rot = r.get("rule_of_thumb") or {}
    if rot.get("source") == "given":
        words += ["--supports", ",".join(f"{x:g}" for pair in rot["supports"] for x in pair)]
    return "".join(f" {_shell(w)}" for w in words)
