r"""The campaign report's figures: each parameter against one varied condition, with intervals.

One figure a varied condition (a condition with two or more values among the runs that have
parameters): a panel for each of ω² [per step²], c [velocity], d, k², λ [per step], ε, the
regime chain's κ and the tracking noise's σ̂ [its unit], the estimate of each run at its
condition's value with its 95 % interval (the fit's bootstrap interval; for κ its record's,
κ̂ ± 1.96 standard errors held to its range; for σ̂ ± 1.96 standard errors), filled for an
admissible run and hollow for one that is not, grey where the data do not determine the
parameter (:func:`symfall.campaign.rows.not_determined`).  A numeric
condition is an axis of numbers; any other is an axis of its values, in first-seen order; runs
of one value are spread a little apart.  Drawn with matplotlib's Agg canvas (no display needed) as
PNG bytes.
"""

from __future__ import annotations

import io
import math
from typing import Mapping, Sequence

import numpy as np

from .rows import not_determined

__all__ = ["PANELS", "varied_conditions", "condition_figure"]

#: The panels: (column, label, interval columns or the standard-error column).
PANELS: tuple[tuple[str, str, tuple], ...] = (
    ("omega2", "ω² [1/step²]", ("omega2_lo", "omega2_hi")),
    ("c", "c", ("c_lo", "c_hi")),
    ("d", "d", ("d_lo", "d_hi")),
    ("k2", "k²", ("k2_lo", "k2_hi")),
    ("lam", "λ [1/step]", ("lam_lo", "lam_hi")),
    ("epsilon", "ε", ("epsilon_lo", "epsilon_hi")),
    ("kappa", "κ (regime chain)", ("kappa_lo", "kappa_hi")),
    ("noise_sigma", "tracking noise σ̂", ("noise_sigma_se",)),
)
_Z95 = 1.959963984540054
_DPI = 90


def varied_conditions(rows: Sequence[Mapping], conditions: Sequence[str]) -> list[str]:
    """The conditions with two or more distinct values among the rows that have parameters."""
    fitted = [r for r in rows if r.get("status") in ("ok", "inadmissible")]
    return [c for c in conditions
            if len({repr(r.get(c)) for r in fitted if r.get(c) is not None}) >= 2]


def _positions(values: Sequence) -> tuple[list[float], list | None]:
    """x of each value (numbers as they are; else the category's place, repeats spread), and
    the category labels (None for a numeric axis)."""
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    labels = None if numeric else list(dict.fromkeys(str(v) for v in values))
    if numeric:
        span = (max(values) - min(values)) if values else 0.0
        place, step = (lambda v: float(v)), 0.012 * (span or 1.0)
    else:
        place, step = (lambda v: float(labels.index(str(v)))), 0.08
    seen: dict[str, int] = {}
    xs = []
    for v in values:  # runs of one value spread a little apart, in their order
        k = seen.get(repr(v), 0)
        seen[repr(v)] = k + 1
        xs.append(place(v) + step * (k - 0.5 * (values.count(v) - 1)))
    return xs, labels


def _bounds(row: Mapping, name: str, interval: tuple) -> tuple[float, float] | None:
    """(lower, upper) error-bar lengths of a row's estimate, or None."""
    y = row.get(name)
    if len(interval) == 2:
        lo, hi = (row.get(k) for k in interval)
    else:
        se = row.get(interval[0])
        lo, hi = (None, None) if se is None else (y - _Z95 * se, y + _Z95 * se)
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return None
    return max(y - lo, 0.0), max(hi - y, 0.0)


def _panel(ax, rows: Sequence[Mapping], xs, name: str, label: str, interval: tuple) -> None:
    """One panel: the admissible runs filled, the others hollow, grey where the parameter is
    not determined (one errorbar call each)."""
    for filled in (True, False):
        for known in (True, False):
            pts = [(x, row[name], _bounds(row, name, interval) or (0.0, 0.0))
                   for row, x in zip(rows, xs) if (row.get("admissible") is True) == filled
                   and row.get(name) is not None and math.isfinite(row[name])
                   and not_determined(row, name) != known]
            if pts:
                x, y, err = zip(*pts)
                colour = "#2c5d8f" if known else "#9a9a9a"
                ax.errorbar(x, y, yerr=np.array(err).T, fmt="o", ms=4.5, capsize=2.5,
                            color=colour, markerfacecolor=colour if filled else "white")
    ax.set_title(label, fontsize=9)
    ax.tick_params(labelsize=7)
    ax.grid(True, lw=0.3, alpha=0.5)


def _short(text: str, most: int) -> str:
    """A label as drawn: control characters shown escaped, cut to ``most`` characters (the
    table holds the whole value; a figure's layout time grows with its labels' length), its
    ``$`` escaped (matplotlib reads ``$…$`` as math, and an unbalanced one fails)."""
    from ..report.quoting import visible
    from ..series.text import literal_label

    text = visible(text)
    return literal_label(text if len(text) <= most else text[:most - 1] + "…")


def condition_figure(rows: Sequence[Mapping], condition: str, unit: str | None = None) -> bytes:
    """The PNG of the panels (:data:`PANELS`) against ``condition`` (module docstring)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ..report.figure_layout import frame

    rows = [r for r in rows if r.get("status") in ("ok", "inadmissible")
            and r.get(condition) is not None]
    xs, labels = _positions([r[condition] for r in rows])
    fig = frame(10.0, 5.4, _DPI, left=0.55, top=0.55, bottom=0.75 if labels else 0.65,
                wspace=0.35, hspace=0.45)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 4)
    for ax, (name, label, interval) in zip(axes.ravel(), PANELS):
        _panel(ax, rows, xs, name, label, interval)
        if labels is not None:
            ax.set_xticks(range(len(labels)), [_short(x, 24) for x in labels], rotation=30,
                          ha="right", fontsize=7)
            ax.set_xlim(-0.6, len(labels) - 0.4)
    fig.supxlabel(_short(condition, 80) + (f" [{unit}]" if unit else ""), fontsize=10)
    fig.suptitle(f"Parameters against {_short(condition, 60)} (95 % intervals; hollow: not "
                 "admissible; grey: not determined)", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
