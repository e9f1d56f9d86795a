r"""``SoftLasso.summary()``: the fit as a table in the manner of statsmodels, and the pandas views.

Blocks between rules of ``=``: the data and the fit (two columns of ``label: value``), the
headline (:mod:`symfall.model.headline`: the quantities the data determine, with their 95 %
intervals, as ``symfall show`` and the report print them), the tracking-noise model, the coefficients b_j of the fitted terms with the paper's β
(β9 v''² + β6 v''v − β3 v'' − β1 v = 0, model-equation, normalised β9 = 1) and their 95 %
intervals, then the derived parameters v̄, σ², λ, ω², c, d, k², ε of (newmainresult) with their
units and intervals; notes last (what the data do not determine among them).  :class:`Summary`
holds it, with ``as_text()``, ``as_html()`` (the same blocks as HTML tables, one
``<table class="simpletable">`` a block, as statsmodels writes them) and a notebook display; pandas is imported only by
the views that return pandas objects (:func:`as_series`, :func:`as_frame`,
:func:`velocity_frame`).
"""

from __future__ import annotations

import html
import math
import textwrap
import unicodedata
from typing import Mapping, NamedTuple

from ..model import Model
from ..model.headline import TITLE, headline_rows, what_would_determine
from ..model.summary import number_text
from ..series.trimming import trim_line
from ..symbolic.expressions import PAPER_TERMS, PAPER_TERM_SIGNS

__all__ = ["WIDTH", "PARAMETER_NAMES", "Summary", "summary_table", "summary_html", "as_series",
           "as_frame",
           "velocity_frame", "estimator_html"]

#: Width of the table in characters.
WIDTH = 78

_BETA_OF_TERM = {term: beta for beta, term in PAPER_TERMS.items()}
_PARAMETERS = (("vbar", "v̄", "{v}"), ("sigma2", "σ²", "({v})²"), ("lam", "λ", "1/step"),
               ("omega2", "ω²", "1/step²"), ("c", "c", "{v}"), ("d", "d", "1"),
               ("k2", "k²", "1"), ("epsilon", "ε", "1"))
_SYMBOLS = {key: symbol for key, symbol, _ in _PARAMETERS}
_READ = {"velocity": "velocities", "position": "positions"}
#: The parameters of ``params_`` (model file ``params``), in order.
PARAMETER_NAMES: tuple[str, ...] = tuple(p[0] for p in _PARAMETERS)


class _Pairs(NamedTuple):
    """A block of two columns of ``label: value`` pairs (statsmodels' top table)."""

    left: list
    right: list


class _Table(NamedTuple):
    """A block of a header row, rows of cells (``widths``: each column's text width, the first
    left-aligned, the others right-aligned), an optional caption and lines under it."""

    header: list
    rows: list
    widths: tuple
    caption: str = ""
    after: tuple = ()


def _pairs_text(block: _Pairs) -> list[str]:
    """Two columns of ``label: value`` lines, values right-aligned in each half."""
    half = WIDTH // 2
    lines = []
    for (la, va), (lb, vb) in zip(block.left, block.right):
        a = f"{la + ':':<18}{va:>{half - 20}}  "
        b = f"{lb + ':':<18}{vb:>{WIDTH - half - 18}}"
        lines.append(a + b)
    return lines


def _table_text(block: _Table) -> list[str]:
    def pad(text: str, width: int, left: bool) -> str:
        fill = " " * max(0, width - sum(not unicodedata.combining(ch) for ch in text))
        return text + fill if left else fill + text

    def line(cells) -> str:
        return "".join(pad(c, w, i == 0) for i, (c, w) in enumerate(zip(cells, block.widths)))

    return [*([block.caption] if block.caption else []), line(block.header), "-" * WIDTH,
            *map(line, block.rows), *block.after]


def _header(model: Model, series) -> _Pairs:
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
    return _Pairs(left, right)


def _headline(model: Model) -> _Table | None:
    """The headline (:mod:`symfall.model.headline`): the quantities the data determine, with
    their 95 % intervals; a long reason for one that is not determined goes under the table."""
    rows = headline_rows(model.to_dict())
    if not rows:
        return None
    cells, after = [], []
    for row in rows:
        det = row.determined
        if len(det) > 9:
            after.append(textwrap.fill(f"† {row.symbol}: not determined: "
                                       f"{det.split(': ', 1)[-1]}", WIDTH,
                                       subsequent_indent="  "))
            det = "no †"
        cells.append([row.symbol, row.estimate, row.interval, det])
    return _Table(["quantity", "estimate", "95 % interval", "determined"], cells,
                  (26, 12, 26, 14), caption=f"{TITLE} (the recursion's likelihood)",
                  after=tuple(after))


def _interval(rows: Mapping | None, name: str) -> tuple[str, str, str]:
    """(lower, upper, s.e.) of ``name`` in the bootstrap rows (blank if none)."""
    if not rows or name not in rows:
        return "", "", ""
    r = rows[name]
    return number_text(r["lo"], 5), number_text(r["hi"], 5), number_text(r["se"], 4)


def _coefficients(model: Model, rows: Mapping | None) -> _Table:
    """The coefficient block: term, b_j, the paper's β it gives (β = ±b_j) and β's intervals."""
    refit = model.diagnostics.get("paper_refit")
    coefs = model.fit["coefficients"]
    source = refit["coefficients"] if refit else coefs  # where the β and parameters come from
    out = []
    for term in model.fit["terms"]:
        beta = _BETA_OF_TERM.get(term)
        sign = PAPER_TERM_SIGNS.get(beta, 1.0)
        fixed = " (fixed)" if beta == "beta9" else ""
        value = number_text(sign * source.get(term, 0.0), 6) if beta else ""
        lo, hi, se = _interval(rows, beta) if beta else ("", "", "")  # intervals of β
        out.append([term, number_text(coefs[term], 6), (beta or "").replace("beta", "β"),
                    value + fixed, lo, hi, se])
    after = (("(β, its intervals and the parameters below: the least-squares refit on the "
              "paper's four terms)",) if refit else ())
    return _Table(["term", "coef", "beta", "value", "[0.025", "0.975]", "s.e."], out,
                  (10, 12, 6, 14, 12, 12, 12), after=after)


def _parameters(model: Model, rows: Mapping | None) -> _Table:
    """The parameter block: name, symbol, value, unit, and the intervals of ω², c, d."""
    unit = str((model.data.get("units") or {}).get("velocity") or "unknown")
    out = []
    for key, symbol, u in _PARAMETERS:
        lo, hi, se = _interval(rows, key)
        out.append([key, symbol, number_text(model.params.get(key), 6), u.format(v=unit),
                    lo, hi, se])
    per_s = model.params.get("lam_per_s"), model.params.get("omega2_per_s2")
    after = (f"{'':<18}(λ = {number_text(per_s[0], 5)} /s, ω² = {number_text(per_s[1], 5)} "
             "/s²)",)
    return _Table(["parameter", "symbol", "value", "unit", "[0.025", "0.975]", "s.e."], out,
                  (10, 7, 13, 12, 12, 12, 12), after=after)


def _noise(model: Model) -> _Pairs | None:
    """The tracking-noise block: where the noise enters, its level and s.e., its share of E v''²."""
    tn = model.extra.get("tracking_noise") or {}
    if not tn:
        return None
    level = f"{number_text(tn.get('sigma'), 4)} {tn.get('unit', '')}".strip()
    if tn.get("method") == "estimated":
        level += f" ± {number_text(tn.get('sigma_se'), 3)}"
    share = tn.get("share_ddv2")
    where = "positions" if tn.get("observed") == "position" else "velocities"
    left = [("Tracking noise", f"{tn.get('method')}, {where}"),
            ("Noise level σ", level)]
    right = [("Share of E v''²", "-" if share is None else f"{100 * share:.0f} %"),
             ("Model", "white, Gaussian")]
    return _Pairs(left, right)


def _notes(model: Model) -> list[str]:
    """The notes (numbered when shown): normalisation, intervals' method, what is
    undetermined, non-stationarity, inadmissibility."""
    notes = ["The equation is normalised by β9 = 1 (the ddv^2 coefficient)."]
    iv = model.extra.get("intervals")
    lik = (model.extra.get("estimators") or {}).get("likelihood") or {}
    if model.extra.get("estimator") == "likelihood":
        notes.append("The parameters are the recursion's, fitted by its likelihood with the "
                     f"tracking noise in it (read as {_READ.get(lik.get('measurement'), '?')}: "
                     f"{lik.get('measurement_why')}); the coefficients are the paper's ADE "
                     "fit's, beside it.")
        if lik.get("finding"):
            notes.append(f"Finding: {lik['finding']}.")
    if iv:
        how = (f"; {iv['replicates']} replicates, blocks of {iv.get('block_length')} samples, "
               f"seed {iv.get('seed', 0)}" if iv.get("replicates") else "")
        notes.append(f"Intervals: {iv['method']}{how}.")
        if iv.get("undetermined"):
            notes.append("NOT DETERMINED by these data: " + ", ".join(
                _SYMBOLS.get(k, k) for k in iv["undetermined"])
                         + (" (ω² lies on the boundary of the paper's admissible region: "
                            "only ω²k is determined; c and d are the paper's ADE's alone)"
                            if iv.get("at_boundary") else
                            " (each interval is wider than the value: " + what_would_determine(
                                model.extra.get("tracking_noise"), python=True) + ")") + ".")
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
    return notes


def _blocks(model: Model, series) -> tuple[list, list[str]]:
    """The summary's blocks, in order, and its notes (the one source of the text and HTML)."""
    from ..learning.intervals import rows as interval_rows

    rows = interval_rows(model.extra.get("intervals"), model.params)
    paper = (model.extra.get("estimators") or {}).get("paper")
    if isinstance(paper, Mapping) and paper.get("intervals"):  # the coefficients' β are the ADE's
        paper_rows = interval_rows(paper["intervals"], paper.get("params") or {})
        rows = {**rows, **{k: v for k, v in paper_rows.items() if k.startswith("beta")}}
    blocks = [_header(model, series), _headline(model), _noise(model),
              _coefficients(model, rows), _parameters(model, rows)]
    return [b for b in blocks if b is not None], _notes(model)


def summary_table(model: Model, series) -> str:
    """The text of :meth:`symfall.SoftLasso.summary` (the intervals are the model's own)."""
    blocks, notes = _blocks(model, series)
    rule = "=" * WIDTH
    lines = ["SoftLasso results".center(WIDTH).rstrip(), rule]
    for block in blocks:
        lines += [*(_pairs_text(block) if isinstance(block, _Pairs) else _table_text(block)),
                  rule]
    lines += [textwrap.fill(f"[{i}] {text}", WIDTH, subsequent_indent="    ")
              for i, text in enumerate(notes, 1)]
    return "\n".join(line.rstrip() for block in lines for line in block.splitlines())


def _html_block(block) -> str:
    """One block as statsmodels' ``SimpleTable.as_html()`` writes it: a ``simpletable``."""
    esc = html.escape
    if isinstance(block, _Pairs):
        body = "".join(f"<tr><th>{esc(la)}:</th><td>{esc(va)}</td><th>{esc(lb)}:</th>"
                       f"<td>{esc(vb)}</td></tr>"
                       for (la, va), (lb, vb) in zip(block.left, block.right))
        return f'<table class="simpletable">{body}</table>'
    caption = f"<caption>{esc(block.caption)}</caption>" if block.caption else ""
    head = "<tr>" + "".join(f"<th>{esc(c)}</th>" for c in block.header) + "</tr>"
    body = "".join("<tr>" + f"<th>{esc(first)}</th>" + "".join(f"<td>{esc(c)}</td>" for c in rest)
                   + "</tr>" for first, *rest in block.rows)
    after = "".join(f"<p>{esc(text.strip())}</p>" for text in block.after)
    return f'<table class="simpletable">{caption}{head}{body}</table>{after}'


def summary_html(model: Model, series) -> str:
    """:meth:`Summary.as_html`: the summary's blocks as HTML tables, its notes as paragraphs,
    every text escaped."""
    blocks, notes = _blocks(model, series)
    tables = "\n".join(_html_block(b) for b in blocks)
    items = "".join(f"<br/>[{i}] {html.escape(text)}" for i, text in enumerate(notes, 1))
    return (f'<div class="symfall-summary"><h4>SoftLasso results</h4>\n{tables}\n'
            f"<p>Notes:{items}</p></div>")


class Summary:
    """A fit's summary: ``str()``/``as_text()`` the table, ``as_html()`` (and a notebook's
    display) the same blocks as HTML tables in the manner of statsmodels' ``Summary``
    (``<table class="simpletable">`` a block), every text escaped."""

    def __init__(self, model: Model, series):
        self.model, self.series = model, series

    def as_text(self) -> str:
        return summary_table(self.model, self.series)

    def __str__(self) -> str:
        return self.as_text()

    def __repr__(self) -> str:
        return self.as_text()

    def as_html(self) -> str:
        return summary_html(self.model, self.series)

    def _repr_html_(self) -> str:
        return self.as_html()


def _pandas(what: str):
    try:
        import pandas
    except ImportError:
        return None
    return pandas


def as_series(values: Mapping, name: str):
    """A pandas Series of float ``values``, NaN for a value the fit has none of (a dict when
    pandas is not installed, None kept)."""
    pd = _pandas(name)
    if pd is None:
        return dict(values)
    floats = {k: math.nan if v is None else float(v) for k, v in values.items()}
    return pd.Series(floats, name=name, dtype="float64")


def as_frame(intervals: Mapping):
    """{name: (lower, upper)} as a DataFrame with columns ``lower``, ``upper`` (a dict without
    pandas)."""
    pd = _pandas("conf_int")
    if pd is None:
        return dict(intervals)
    return pd.DataFrame.from_dict(dict(intervals), orient="index", columns=["lower", "upper"])


def velocity_frame(series):
    """The velocity read, as a DataFrame indexed by (group, t [s]); needs pandas."""
    pd = _pandas("velocity_frame")
    if pd is None:
        from ..errors import SymfallError
        raise SymfallError("velocity_frame() returns a pandas DataFrame: install pandas")
    labels = [series.groups[k] if series.groups else "0" for k in series.group_index]
    cols = {"v": series.v}
    if getattr(series, "position", None) is not None:
        cols["position"] = series.position
    index = pd.MultiIndex.from_arrays([labels, series.t], names=["group", "t"])
    return pd.DataFrame(cols, index=index)


def estimator_html(est) -> str:
    """A SoftLasso in a notebook: its repr, and its summary once fitted."""
    head = f"<p><code>{html.escape(repr(est))}</code></p>"
    if "model_" not in est.__dict__:
        return head + "<p>not fitted</p>"
    return head + Summary(est.model_, est.series_).as_html()


def likelihood_conf_int(model: Model, alpha: float):
    """:meth:`symfall.SoftLasso.conf_int` of a likelihood model (its docstring)."""
    from statistics import NormalDist

    rec = (model.extra.get("estimators") or {}).get("likelihood") or {}
    values, se = rec.get("values") or {}, rec.get("se") or {}
    z = NormalDist().inv_cdf(1 - alpha / 2)
    out = {}
    for name in ("epsilon", "s", "omega2", "k2", "lam", "phi1", "phi2", "sigma_u2"):
        if rec.get("at_boundary") and name in ("omega2", "k2"):
            iv = (rec.get("intervals") or {}).get(name)
            if abs(alpha - 0.05) < 1e-12 and iv:
                out[name] = (iv[0], math.inf if iv[1] is None else iv[1])
            continue
        if name in values and name in se:
            out[name] = (values[name] - z * se[name], values[name] + z * se[name])
    return as_frame(out)
