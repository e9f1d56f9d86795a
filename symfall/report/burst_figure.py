r"""Figure 13 (beyond the paper): a stretch of the data, the iid and the regime-switching
simulations on one time axis, and their autocorrelations to lag 50.

Drawn from :func:`symfall.report.bursts.burst_numbers`'s numbers: the first ``stretch.steps``
samples of the data (its first group) and of run 0 of each simulation (after the burn-in), time
t = n·dt in seconds from the stretch's start, the data's split threshold dashed; the right panel
is the autocorrelation γ(k)/γ(0) of each to lag 50 (steps).  Like every report figure it is a
:class:`matplotlib.figure.Figure` (no pyplot state), the same bytes in any process.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from matplotlib.figure import Figure

from .figure_layout import MODEL_COLOURS, frame

__all__ = ["figure_bursts"]

_DPI = 96  # (a lighter resolution: a quarter fewer pixels to draw and compress than 110)
_RED = "#c0392b"


def _labels(bursts: Mapping) -> dict[str, str]:
    """The three series' names in the legend."""
    chain = bursts["chain"]
    return {"data": "data",
            "iid": f"iid noise (the paper's), {bursts['superposition']}",
            "markov": f"regime-switching noise, κ = {chain['kappa']:.4f}"}


def figure_bursts(bursts: Mapping, unit: str) -> Figure:
    """Figure 13: the data, the iid and the regime-switching simulations over the same stretch
    (seconds) beside their autocorrelations to lag 50 (module docstring)."""
    stretch = bursts["stretch"]
    labels = _labels(bursts)
    fig = frame(10.0, 6.4, _DPI, top=0.5, hspace=0.45, wspace=0.2)
    grid = fig.add_gridspec(3, 2, width_ratios=(3.0, 1.25))
    left = [fig.add_subplot(grid[0, 0])]
    left += [fig.add_subplot(grid[i, 0], sharex=left[0], sharey=left[0]) for i in (1, 2)]
    thr = float(bursts["threshold"])
    for ax, key in zip(left, ("data", "iid", "markov")):
        v = np.asarray(stretch[key], dtype=float)
        t = np.arange(v.size) * float(stretch["dt"])
        ax.plot(t, v, lw=0.6, color=MODEL_COLOURS[key], label=labels[key])
        ax.axhline(thr, color=_RED, lw=0.8, ls="--", label=f"split threshold {thr:.3g} {unit}")
        ax.legend(fontsize=6, loc="upper right")
        ax.set_ylabel(f"v [{unit}]", fontsize=8)
        ax.set_title(labels[key], fontsize=8, loc="left")
        ax.tick_params(labelsize=7)
    left[-1].set_xlabel("t [s] from the stretch's start")
    ax = fig.add_subplot(grid[:, 1])
    stats = bursts["statistics"]
    lags = np.arange(len(stats["data"]["acf"]))
    for key in ("iid", "markov", "data"):
        ax.plot(lags, stats[key]["acf"], color=MODEL_COLOURS[key],
                lw=1.4 if key == "data" else 1.0,
                ls="--" if key == "data" else "-", label=labels[key])
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("lag [steps]")
    ax.set_title("autocorrelation γ(k)/γ(0)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=6, loc="lower left")
    fig.suptitle(f"Figure 13. Persistent bursts: {stretch['steps']} steps of the data and of the "
                 f"two models on the same time axis (split threshold {thr:.3g} {unit} dashed)",
                 fontsize=9)
    return fig
