r"""The campaign report's figures: each parameter against one varied condition, with intervals.

One figure a varied condition (a condition with two or more values among the runs that have
parameters): a panel for each of v̄ [velocity], ω² [per step²], c [velocity], d, k²,
λ [per step], ε, the regime chain's κ and the tracking noise's σ̂ [its unit], on one x-range,
the estimate of each run at its
condition's value with its 95 % interval (the fit's bootstrap interval; for κ its record's,
κ̂ ± 1.96 standard errors held to its range; for σ̂ ± 1.96 standard errors), filled for an
admissible run and hollow for one that is not, grey where the data do not determine the
parameter (:func:`symfall.campaign.rows.not_determined`), a legend saying so; no error bar
below a physical bound, the axes on the points (k² on a log axis when it spans decades).  A
numeric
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

__all__ = ["PANELS", "varied_conditions", "condition_figure", "draw_condition"]

#: The panels: (column, label with ``{v}`` the velocity unit and ``{n}`` the noise's, interval
#: columns or the standard-error column, none for v̄ (the data's mean: no interval)).
PANELS: tuple[tuple[str, str, tuple], ...] = (
    ("vbar", "v̄ [{v}]", ()),
    ("omega2", "ω² [1/step²]", ("omega2_lo", "omega2_hi")),
    ("c", "c [{v}]", ("c_lo", "c_hi")),
    ("d", "d", ("d_lo", "d_hi")),
    ("k2", "k²", ("k2_lo", "k2_hi")),
    ("lam", "λ [1/step]", ("lam_lo", "lam_hi")),
    ("epsilon", "ε", ("epsilon_lo", "epsilon_hi")),
    ("kappa", "κ (regime chain)", ("kappa_lo", "kappa_hi")),
    ("noise_sigma", "tracking noise σ̂ [{n}]", ("noise_sigma_se",)),
)
#: Physical lower bounds: no error bar is drawn below them.
_FLOOR = {"vbar": None, "omega2": 0.0, "k2": 0.0, "lam": 0.0, "epsilon": 0.0, "kappa": 0.0,
          "noise_sigma": 0.0}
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
    if not interval:
        return None
    if len(interval) == 2:
        lo, hi = (row.get(k) for k in interval)
    else:
        se = row.get(interval[0])
        lo, hi = (None, None) if se is None else (y - _Z95 * se, y + _Z95 * se)
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return None
    floor = _FLOOR.get(name)
    lo = lo if floor is None else max(lo, floor)  # no error bar below a physical bound
    return max(y - lo, 0.0), max(hi - y, 0.0)


def _limits(ax, marks: list, name: str) -> None:
    """Axes that show the points (``marks``: (estimate, lower end, upper end)): a log axis for
    k² spread over decades; else the points' range, the error bars cut at one range beyond it
    (the points' spread, or twice the median half-interval where larger): an interval to ∞ does
    not flatten the points."""
    if not marks:
        return
    ys = [m[0] for m in marks]
    lo, hi = min(ys), max(ys)
    if name == "k2" and lo > 0 and hi / lo > 100:
        ax.set_yscale("log")
        return
    half = sorted(0.5 * (m[2] - m[1]) for m in marks)
    span = max(hi - lo, 2.0 * half[len(half) // 2]) or (0.2 * abs(hi) or 1.0)
    top = min(max(m[2] for m in marks), hi + span)
    bottom = max(min(m[1] for m in marks), lo - span)
    floor = _FLOOR.get(name)
    bottom = bottom if floor is None else max(bottom, floor)
    pad = 0.06 * ((top - bottom) or span)
    ax.set_ylim(bottom - pad, top + pad)


def _panel(ax, rows: Sequence[Mapping], xs, name: str, label: str, interval: tuple) -> None:
    """One panel: the admissible runs filled, the others hollow, grey where the parameter is
    not determined (one errorbar call each), its limits by :func:`_limits`."""
    marks: list = []  # (estimate, interval's lower end, upper end) of each point
    for filled in (True, False):
        for known in (True, False):
            pts = [(x, row[name], _bounds(row, name, interval) or (0.0, 0.0))
                   for row, x in zip(rows, xs) if (row.get("admissible") is True) == filled
                   and row.get(name) is not None and math.isfinite(row[name])
                   and not_determined(row, name) != known]
            if pts:
                x, y, err = zip(*pts)
                marks += [(v, v - e[0], v + e[1]) for v, e in zip(y, err)]
                colour = "#2c5d8f" if known else "#9a9a9a"
                ax.errorbar(x, y, yerr=np.array(err).T, fmt="o", ms=4.5, capsize=2.5,
                            color=colour, markerfacecolor=colour if filled else "white")
    _limits(ax, marks, name)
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


def _unit(rows: Sequence[Mapping], column: str) -> str:
    """The runs' unit in ``column`` (``mixed`` when they differ, ``?`` when none says)."""
    seen = {r.get(column) for r in rows if r.get(column)}
    return seen.pop() if len(seen) == 1 else "mixed" if seen else "?"


def _legend(fig) -> None:
    """What each mark means: filled, hollow, grey."""
    from matplotlib.lines import Line2D

    marks = [Line2D([], [], marker="o", ls="", color="#2c5d8f", label="admissible, determined"),
             Line2D([], [], marker="o", ls="", color="#2c5d8f", markerfacecolor="white",
                    label="not admissible"),
             Line2D([], [], marker="o", ls="", color="#9a9a9a", label="not determined")]
    fig.legend(handles=marks, loc="upper center", ncol=3, fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 1.0 - 0.32 / 7.6))


def condition_figure(rows: Sequence[Mapping], condition: str, unit: str | None = None) -> bytes:
    """The PNG of the panels (:data:`PANELS`) against ``condition`` (module docstring)."""
    buf = io.BytesIO()
    draw_condition(rows, condition, unit).savefig(buf, format="png")
    return buf.getvalue()


def draw_condition(rows: Sequence[Mapping], condition: str, unit: str | None = None):
    """The :class:`matplotlib.figure.Figure` of :func:`condition_figure`."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ..report.figure_layout import frame

    rows = [r for r in rows if r.get("status") in ("ok", "inadmissible")
            and r.get(condition) is not None]
    xs, labels = _positions([r[condition] for r in rows])
    fig = frame(10.0, 7.6, _DPI, left=0.55, top=0.75, bottom=0.75 if labels else 0.65,
                wspace=0.35, hspace=0.5)
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 3, sharex=True)  # one x-range for every panel
    units = {"v": _short(_unit(rows, "velocity_unit"), 24), "n": _short(_unit(rows, "noise_unit"), 24)}
    for ax, (name, label, interval) in zip(axes.ravel(), PANELS):
        _panel(ax, rows, xs, name, label.format(**units), interval)
        if labels is not None:
            ax.set_xticks(range(len(labels)), [_short(x, 24) for x in labels], rotation=30,
                          ha="right", fontsize=7)
            ax.set_xlim(-0.6, len(labels) - 0.4)
    fig.supxlabel(_short(condition, 80) + (f" [{_short(unit, 40)}]" if unit else ""),
                  fontsize=10)
    fig.suptitle(f"Parameters against {_short(condition, 60)} (95 % intervals)", fontsize=10)
    _legend(fig)
    return fig
