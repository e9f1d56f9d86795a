r"""Figure 14 (beyond the paper): §8's out-of-sample comparison, in observation space.

Drawn from :func:`symfall.report.validation.validation_numbers`'s numbers (every model fitted
on the first part of each trajectory, judged on the rest, each simulation read as the data were:
the training fit's tracking noise added).  Left, one row each: the first ``stretch.steps``
held-out samples of the data's first trajectory and of each model's first simulated series, on
one time axis t = n·dt [s] from the stretch's start, the split threshold dashed.  Right, top:
the acf γ(k)/γ(0) at lags 1 … 50 [steps] of the held-out data, its 95 % band (the
delete-one-batch jackknife over the held-out part's batches, shaded) and each model's mean
acf over its simulated series.  Right, bottom: the burst rate [per 1000 steps] against the mean
burst duration [steps], the data's point with its band as a rectangle and each model's mean with
its predictive spread (± 1.96 sd over series of the held-out length) as error bars.  Like every
report figure a :class:`matplotlib.figure.Figure` (no pyplot state), the same bytes in any
process; a validation that could not be made draws its reason.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from .figure_layout import MODEL_COLOURS, frame

__all__ = ["figure_validation"]

_DPI = 96
_Z = 1.959963984540054
#: One look for one model (its colour that of every figure), the order of the report's tables.
_LABELS = {"data": "held-out data", "iid": "iid (the paper's)", "markov": "regime-switching",
           "semi-markov": "semi-Markov", "memory": "drive-memory"}
_STYLE = {k: (MODEL_COLOURS[k], label) for k, label in _LABELS.items()}
_RED = "#c0392b"


def _row(rows: list, statistic: str) -> Mapping:
    return next((r for r in rows if r.get("statistic") == statistic), {})


def _not_made(why: str) -> Figure:
    fig = frame(10.0, 2.0, _DPI, top=0.5)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_axis_off()
    ax.text(0.5, 0.5, f"Out of sample: not computed ({why})", ha="center", va="center",
            fontsize=8, wrap=True)
    fig.suptitle("Figure 14. Out of sample, in observation space", fontsize=9)
    return fig


def _bursts_panel(ax, v: Mapping, models: list[str]) -> None:
    """Rate against mean duration: the data's band as a rectangle, each model ± 1.96 sd."""
    rate, dur = _row(v["rows"], "bursts per 1000 steps"), _row(v["rows"],
                                                               "mean burst duration [steps]")
    bands = v.get("data_bands") or {}
    x, y = rate.get("data"), dur.get("data")
    if bands.get("rate") and bands.get("duration"):
        (x0, x1), (y0, y1) = bands["rate"], bands["duration"]
        ax.add_patch(Rectangle((max(x0, 0.0), max(y0, 0.0)), x1 - max(x0, 0.0),
                               y1 - max(y0, 0.0), color=_STYLE["data"][0], alpha=0.2, lw=0,
                               label="held-out data's 95 % band"))
    ax.plot([x], [y], "s", color=_STYLE["data"][0], ms=6, label=_STYLE["data"][1])
    for key in models:
        pr, pd = rate.get(key) or {}, dur.get(key) or {}
        if pr.get("mean") is None or pd.get("mean") is None:
            continue
        colour, label = _STYLE[key]
        ax.errorbar([pr["mean"]], [pd["mean"]], xerr=[[min(_Z * pr["sd"], pr["mean"])],
                                                       [_Z * pr["sd"]]],
                    yerr=[[min(_Z * pd["sd"], pd["mean"])], [_Z * pd["sd"]]], fmt="o",
                    color=colour, ms=4, lw=0.8, capsize=2, label=label)
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("bursts per 1000 steps", fontsize=8)
    ax.set_ylabel("mean burst duration [steps]", fontsize=8)
    ax.set_title("bursts (± 1.96 predictive sd)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=5.5, loc="best")


def _acf_panel(ax, v: Mapping, models: list[str]) -> None:
    acf, bands = v["acf"], v.get("data_bands") or {}
    lags = np.arange(len(acf["data"]))[1:]
    if bands.get("acf_lo"):
        ax.fill_between(lags, np.asarray(bands["acf_lo"])[1:], np.asarray(bands["acf_hi"])[1:],
                        color=_STYLE["data"][0], alpha=0.2, lw=0,
                        label="held-out data's 95 % band")
    ax.plot(lags, np.asarray(acf["data"])[1:], color=_STYLE["data"][0], lw=1.6,
            label=_STYLE["data"][1])
    for key in models:
        ax.plot(lags, np.asarray(acf[key])[1:], color=_STYLE[key][0], lw=0.9,
                label=_STYLE[key][1])
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("lag [steps]", fontsize=8)
    ax.set_ylabel("γ(k)/γ(0)", fontsize=8)
    ax.set_title("autocorrelation, lags 1–%d" % lags[-1], fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=5.5, loc="upper right")


def figure_validation(v: Mapping | None, unit: str) -> Figure:
    """Figure 14 (module docstring) of §8's validation numbers ``v``; velocities in ``unit``."""
    if not v or "rows" not in v:
        return _not_made((v or {}).get("error", "no validation"))
    stretch = v["stretch"]
    models = [k for k in _STYLE if k != "data" and k in stretch]
    keys = ["data", *models]
    fig = frame(10.0, 1.35 * len(keys) + 1.6, _DPI, top=0.5, hspace=0.5, wspace=0.28)
    grid = fig.add_gridspec(len(keys), 2, width_ratios=(2.6, 1.4))
    first = fig.add_subplot(grid[0, 0])
    axes = [first] + [fig.add_subplot(grid[i, 0], sharex=first, sharey=first)
                      for i in range(1, len(keys))]
    thr = float(v["threshold"])
    t = np.arange(int(stretch["steps"])) * float(stretch["dt"])
    for ax, key in zip(axes, keys):
        colour, label = _STYLE[key]
        ax.plot(t, np.asarray(stretch[key], dtype=float), lw=0.6, color=colour, label=label)
        ax.axhline(thr, color=_RED, lw=0.8, ls="--", label=f"split threshold {thr:.3g} {unit}")
        ax.set_ylabel(f"v [{unit}]", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=5.5, loc="upper right")
    axes[-1].set_xlabel("t [s] from the stretch's start (held-out part)", fontsize=8)
    right = grid[:, 1].subgridspec(2, 1, hspace=0.32)
    _acf_panel(fig.add_subplot(right[0]), v, models)
    _bursts_panel(fig.add_subplot(right[1]), v, models)
    fig.suptitle(f"Figure 14. Out of sample, read as the data were: fitted on the first "
                 f"{v['train_share']:.0%}, judged on the rest", fontsize=9)
    return fig
