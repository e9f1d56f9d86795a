r"""The campaign's report: ``campaign.md`` and ``campaign.html`` (the same, one self-contained
page, its figures inlined, rendered as the report's :mod:`symfall.report.html` renders), and the
figures (:mod:`symfall.campaign.figures`).

Its sections: the runs (conditions, noise, the parameters and κ with their 95 % intervals,
marked where the data do not determine them, with κ's reason; admissibility); each parameter
against each varied condition (a figure a condition); the bursts (the data's against the iid
and the regime-switching simulation's; out of sample, each model's acf distance from the
held-out data and the closer model); the runs that failed or are not admissible, and why; how
the numbers were made.
"""

from __future__ import annotations

import base64
from typing import Mapping, Sequence

from ..report.quoting import markdown_text as _q
from ..report.quoting import visible
from .figures import condition_figure, varied_conditions
from .rows import condition_column, not_determined
from .labels import figure_name
from .spec import CampaignSpec

__all__ = ["campaign_markdown", "drawn_figure", "report_files"]


def _g(x, digits: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _cell(text: str) -> str:
    """A table cell: numbers and words of the report as they are, the user's text already
    quoted (:func:`symfall.report.quoting.markdown_text`, which escapes ``|`` too)."""
    return str(text).replace("\n", " ")


def _interval(row: Mapping, name: str) -> str:
    """The estimate with its 95 % interval, and † where the data do not determine it."""
    lo, hi = row.get(f"{name}_lo"), row.get(f"{name}_hi")
    est = _g(row.get(name))
    text = est if lo is None or hi is None else f"{est} [{_g(lo, 3)}, {_g(hi, 3)}]"
    return text + (" †" if row.get(name) is not None and not_determined(row, name) else "")


def _table(head: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in body]
    return out + [""]


def _runs_section(rows, conds: Sequence[str]) -> list[str]:
    head = ["run", *map(_q, conds), "samples", "noise σ̂", "ω² [1/step²]", "d", "k²", "ε", "κ",
            "admissible"]
    body = []
    for r in rows:
        noise = f"{_g(r.get('noise_sigma'), 3)} {_q(r.get('noise_unit') or '')}".strip()
        body.append([_q(r["name"]), *(_q(_g(r.get(c))) for c in conds), _g(r.get("samples")),
                     noise if r.get("noise_sigma") is not None else "–",
                     _interval(r, "omega2"), _interval(r, "d"), _interval(r, "k2"),
                     _interval(r, "epsilon"), _interval(r, "kappa"),
                     {"ok": "yes", "inadmissible": "no"}.get(r["status"], "failed")])
    why = [f"* {_q(r['name'])}: {_q(r['kappa_why'])}" for r in rows
           if r.get("kappa") is not None and not_determined(r, "kappa") and r.get("kappa_why")]
    return ["## 1. The runs", "",
            "Each run's parameters with their 95 % intervals (the model's: the recursion's "
            "likelihood, the tracking noise in it; the paper's estimator's are the `paper_*` "
            "columns); κ is the regime chain's persistence, "
            "its interval κ̂ ± 1.96 standard errors of the joint model. † marks what the data do "
            "not determine: for ω², d, k², ε an interval wider than the estimate (for d wider "
            "than 1) or more than 5 % of the replicates without an admissible model; for κ, "
            "too few sojourns of a part, an edge, no finite standard error, too much tracking "
            "noise, or a chain whose simulated bursts do not last as the data's (why, below "
            "the table).", "", *_table(head, body),
            *(["κ not determined:", "", *why, ""] if why else [])]


def _conditions_section(rows, varied: Sequence[str]) -> list[str]:
    out = ["## 2. The parameters against the conditions", ""]
    if not varied:
        return out + ["No condition varies among the fitted runs.", ""]
    for c in varied:
        out += [f"### {_q(c)}", "", f"![Parameters against {_q(c)}](figures/{figure_name(c)})",
                ""]
    return out


def _bursts_section(rows) -> list[str]:
    head = ["run", "data: rate", "iid: rate", "markov: rate", "data: duration",
            "iid: duration", "markov: duration",
            "out of sample: acf 20–50 (iid, markov, semi-markov)", "closest"]
    body = []
    for r in rows:
        if r["status"] != "ok":
            continue
        acf = (", ".join(_g(r.get(f"oos_acf_20_50_{w}")) for w in ("iid", "markov", "semi_markov"))
               if r.get("oos_error") is None else _q(r["oos_error"]))
        body.append([_q(r["name"]), *(_g(r.get(f"burst_{w}_burst_rate_per_1000_steps"))
                                  for w in ("data", "iid", "markov")),
                     *(_g(r.get(f"burst_{w}_burst_mean_duration_steps"))
                       for w in ("data", "iid", "markov")), acf,
                     r.get("oos_acf_20_50_closer") or "–"])
    return ["## 3. Bursts", "",
            "Bursts above the split, robust to tracking noise (hysteresis of band 2 σ_e about "
            "the split and a minimum dwell of 3 steps, the simulations read as the data were; "
            "docs/paper.md §7): rate per 1000 steps and mean duration in steps, the data's "
            "beside the iid and the regime-switching simulation of each run's moment-matched "
            "superposition (in-sample, as the report's section 8 for that file); then out of "
            "sample (the iid, the regime-switching and the semi-Markov model fitted on the first "
            "half of each trajectory, judged on the second): each model's rms difference from "
            "the held-out data's autocorrelation over lags 20–50, and the model closest to the "
            "data (tie: within twice the Monte Carlo errors). The table's CSV holds the other out-of-sample statistics (oos_*).", "",
            *(_table(head, body) if body else ["No run was fitted.", ""])]


def _failed_section(rows) -> list[str]:
    bad = [r for r in rows if r["status"] != "ok"]
    out = ["## 4. Runs that failed or are not admissible", ""]
    if not bad:
        return out + ["None: every run was fitted, matched and simulated.", ""]
    body = [[_q(r["name"]), _q(r["data"]), r["status"], _q(r.get("error") or "–")] for r in bad]
    return out + _table(["run", "data", "status", "why"], body)


def _method_section(campaign: CampaignSpec) -> list[str]:
    s = dict(campaign.runs[0].settings)
    return ["## 5. How the numbers were made", "",
            "Each run, as the commands make it for its file alone (docs/campaigns.md): "
            "`symfall fit FILE [its reading options] --seed S`, the default model (the "
            "recursion fitted by its likelihood with the tracking noise in it, within the "
            "paper's admissible region; the paper's estimator beside it, its four terms with "
            "E ζ = 0, in the `paper_*` columns); `symfall match --model MODEL --family F`, with the iid and the "
            "regime-switching noise (`--drive markov`); `symfall simulate MODEL --steps N --seed "
            "S --stats-only` for both; the bursts as `symfall report --seed S` counts them.", "",
            f"Settings of the first run: family {s['family']}, {s['steps']} steps, seed "
            f"{s['seed']}, bursts from {s['burst_runs']} runs × {s['burst_steps']} steps, "
            f"{s['replicates']} bootstrap replicates.", ""]


def campaign_markdown(campaign: CampaignSpec,
                      rows: Sequence[Mapping]) -> tuple[str, list[str]]:
    """(``campaign.md``, the varied conditions' columns drawn as figures)."""
    conds = list(dict.fromkeys(condition_column(k) for r in campaign.runs
                               for k, _ in r.conditions))
    varied = varied_conditions(rows, conds)
    n = {s: sum(r["status"] == s for r in rows) for s in ("ok", "inadmissible", "failed")}
    lines = [f"# Campaign: {_q(campaign.title)}", "",
             f"{len(rows)} runs from {_q(campaign.source)}: {n['ok']} fitted, matched and "
             f"simulated; {n['inadmissible']} not admissible; {n['failed']} failed.", "",
             *_runs_section(rows, conds), *_conditions_section(rows, varied),
             *_bursts_section(rows), *_failed_section(rows), *_method_section(campaign)]
    return visible("\n".join(lines), newlines=True), varied


def drawn_figure(rows: Sequence[Mapping], condition: str) -> bytes | str:
    """:func:`~symfall.campaign.figures.condition_figure`'s PNG, or why it could not be drawn
    (one line: every run already has its record, and the report says what is missing)."""
    from ..sweep.rows import one_line

    try:
        return condition_figure(rows, condition)
    except Exception as exc:  # noqa: BLE001 - the report says why
        return one_line(exc)


def report_files(campaign: CampaignSpec, rows: Sequence[Mapping],
                 client=None) -> dict[str, bytes]:
    """``campaign.md``, ``campaign.html`` and ``figures/*.png`` (relative path → bytes); the
    figures drawn on the Dask ``client``'s workers when one is given, else here."""
    from ..report.html import html_page, markdown_html

    markdown, varied = campaign_markdown(campaign, rows)
    if client is not None and varied:
        drawn = client.gather(client.map(drawn_figure, [list(rows)] * len(varied), varied,
                                         pure=False))
    else:
        drawn = [drawn_figure(rows, c) for c in varied]
    figures = {f"figures/{figure_name(c)}": png for c, png in zip(varied, drawn)
               if isinstance(png, bytes)}
    for c, why in zip(varied, drawn):  # (a figure that fails is said, never the report)
        if isinstance(why, str):
            markdown = markdown.replace(f"![Parameters against {_q(c)}](figures/"
                                        f"{figure_name(c)})", f"The figure was not drawn: "
                                        f"{_q(why)}.")

    def uri(src: str) -> str | None:
        data = figures.get(src)
        return None if data is None else \
            "data:image/png;base64," + base64.b64encode(data).decode("ascii")

    page = html_page(f"symfall campaign: {campaign.title}", markdown_html(markdown, uri))
    return {"campaign.md": (markdown + "\n").encode("utf-8"),
            "campaign.html": page.encode("utf-8"), **figures}
