r"""``SoftLasso.plot()``: the data beside a simulation, or beside the fitted curve.

A :class:`matplotlib.figure.Figure` built without pyplot (safe under the Agg backend, in threads
and in scripts; a notebook shows the returned figure).  Each trajectory of the data is drawn on
its own (no line joins two drops), each in its own colour with a legend; the simulation is drawn
on the same time axis in seconds (one step = one sample, dt seconds); velocities in the data's
unit.
"""

from __future__ import annotations

import textwrap

import numpy as np
from matplotlib.figure import Figure

from ..series.trajectory_style import trajectory_colours, trajectory_label, trajectory_word
from ..symbolic.expressions import paper_betas

__all__ = ["fit_figure"]

_BLUE, _RED, _GREY = "#1f5fa8", "#c0392b", "#7f7f7f"
_MAX_POINTS = 20000


def _unit(model) -> str:
    from ..series.text import literal_label

    unit = (model.data.get("units") or {}).get("velocity")
    return literal_label(unit) if unit and unit != "unknown" else "velocity units"


def _draw_series(ax, series, unit: str) -> None:
    """v(t) of every trajectory, each its own line and colour (a legend up to 12 drops)."""
    segments = series.segments()
    colours = trajectory_colours(len(segments))
    column = (series.columns or {}).get("group")
    for k, seg in enumerate(segments):
        label = trajectory_label(column, series.groups[k]) if series.groups else "data"
        ax.plot(series.t[seg], series.v[seg], lw=0.5, color=colours[k],
                label=label if len(segments) <= 12 else None)
    if len(segments) <= 12:
        ax.legend(fontsize=7, loc="upper right", ncols=min(len(segments), 4))
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"v [{unit}]")
    word = trajectory_word(column if series.groups else None)
    ax.set_title(f"data ({series.n} samples, {series.n_groups} {word}"
                 f"{'' if series.n_groups == 1 else 's'})", fontsize=9, loc="left")


def _draw_curve(ax, model, derivatives, unit: str) -> None:
    """The (v'', v) scatter and the fitted curve v = −(β9 v'' − β3) v''/(β6 v'' − β1)."""
    ddv, v = derivatives.ddv, derivatives.v
    step = max(1, ddv.size // _MAX_POINTS)
    ax.plot(ddv[::step], v[::step], ".", ms=1.5, color=_GREY, alpha=0.5, label="data")
    b = paper_betas(model.fit["coefficients"])
    x = np.linspace(np.quantile(ddv, 0.005), np.quantile(ddv, 0.995), 400)
    den = b["beta6"] * x - b["beta1"]
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.where(np.abs(den) > 1e-12, -(b["beta9"] * x - b["beta3"]) * x / den, np.nan)
    lo, hi = np.quantile(v, [0.001, 0.999])
    y[(y < lo - (hi - lo)) | (y > hi + (hi - lo))] = np.nan
    ax.plot(x, y, color=_RED, lw=1.2, label="fitted (model-equation)")
    pad = 0.1 * (float(v.max()) - float(v.min()) or 1.0)
    ax.set_ylim(float(v.min()) - pad, float(v.max()) + pad)
    ax.set_xlabel(f"v'' [{unit} / step²]")
    ax.set_ylabel(f"v [{unit}]")
    ax.legend(fontsize=7, loc="best")
    ax.set_title("the fit", fontsize=9, loc="left")


def _draw_simulation(ax, simulation: np.ndarray, unit: str, dt: float, noise: str) -> None:
    ax.plot(np.arange(simulation.size) * dt, simulation, lw=0.5, color=_RED,
            label=f"simulation ({noise} noise)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"v [{unit}]")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"simulation ({simulation.size} steps of {dt:g} s, {noise} noise)", fontsize=9,
                 loc="left")


def _draw_histograms(ax, data: np.ndarray, simulation: np.ndarray, unit: str) -> None:
    edges = np.histogram_bin_edges(np.concatenate([data, simulation]), bins=80)
    ax.hist(data, bins=edges, density=True, histtype="stepfilled", color=_BLUE, alpha=0.35,
            label="data")
    ax.hist(simulation, bins=edges, density=True, histtype="step", color=_RED, lw=1.0,
            label="simulation")
    ax.set_xlabel(f"v [{unit}]")
    ax.set_ylabel("density")
    ax.legend(fontsize=7)
    ax.set_title("distribution of v", fontsize=9, loc="left")


def fit_figure(series, model, derivatives, simulation: np.ndarray | None = None,
               why: str | None = None, noise: str = "iid") -> Figure:
    """The figure of :meth:`symfall.SoftLasso.plot`.

    With ``simulation`` (a 1-D simulated velocity): the data, the simulation and both
    histograms; without: the data and the (v'', v) scatter with the fitted curve, ``why``
    (the reason there is no simulation) in the title.
    """
    unit = _unit(model)
    fig = Figure(figsize=(9.0, 5.0), dpi=100, layout="constrained")
    if simulation is not None:
        grid = fig.add_gridspec(2, 2, width_ratios=(2, 1))
        top = fig.add_subplot(grid[0, 0])
        _draw_series(top, series, unit)
        _draw_simulation(fig.add_subplot(grid[1, 0], sharex=top, sharey=top),
                         np.ravel(simulation), unit, series.dt, noise)
        _draw_histograms(fig.add_subplot(grid[:, 1]), np.asarray(series.v), np.ravel(simulation),
                         unit)
        fig.suptitle("Soft-Lasso fit: the data and a simulation of the fitted model", fontsize=10)
    else:
        left, right = fig.subplots(1, 2, width_ratios=(2, 1))
        _draw_series(left, series, unit)
        _draw_curve(right, model, derivatives, unit)
        note = f" (no simulation: {why})" if why else ""
        fig.suptitle(textwrap.fill(f"Soft-Lasso fit{note}", 120), fontsize=8)
    return fig
