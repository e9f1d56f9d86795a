r"""The paper's figures, drawn from model files (and the series a model was fitted to).

Each ``figure_*`` function takes what a model file holds (a :class:`~symfall.model.Model`, with a
``mixture`` for the simulation figures) and returns a :class:`matplotlib.figure.Figure`; nothing
here touches pyplot's global state, so the functions are safe to call from any thread and from
scripts (``reports/make_figures.py``) as well as from ``symfall report``.

Figures (numbers as in the paper, Section 2 and 3):

==========  =====================================================================================
Figure 1    the velocity series v(t) (fig:vt), one line per group, with the two-part split
            threshold
Figure 2    the (v, v'') scatter and the fitted curve v = −(β9 v'' − β3) v''/(β6 v'' − β1)
            (model-equation, the paper's labels; v'' in velocity per step²)
Figure 3    the histogram of the velocity with the six superposition densities (v-histogram)
Figure 4–9  simulated velocity (newmain) under F_W2, F_u2, F_t2 by rule of thumb (Example 1) and
            moment matched (Example 2), four independent runs each (twosc1 … twotr2)
Figure 10   nine random initial values under the moment-matched F_t2 (initialtwotr2), or the
            report's fallback superposition
Figure 11   one run of 6500 iterations in nine consecutive windows (longtimetwotr2), the same
Figure 12   (not in the paper) the pattern statistics of every simulation beside the data's
==========  =====================================================================================

Time axes: the series in seconds, simulations in steps (one step = one sample of the data).
Velocities in the data's unit (the model file's ``data.units.velocity``).

Every random thing takes a seed S: the figures read the report's streams ``scatter`` and
``figure`` (:data:`symfall.report.settings.STREAMS`; figure F's run j: spawn key (F, j)).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from ..errors import SymfallError
from ..series.text import literal_label
from ..series.trajectory_style import trajectory_colours, trajectory_label
from .figure_layout import frame
from .settings import stream

__all__ = ["FAMILY_LABELS", "SIMULATION_FIGURES", "mixture_label", "velocity_unit", "squared_unit",
           "series_for_model", "series_segments", "figure_series", "figure_scatter",
           "figure_histogram", "figure_simulations", "figure_initial_values", "figure_long_time",
           "figure_patterns"]

#: The paper's symbols of the superpositions.
FAMILY_LABELS: dict[str, str] = {"wigner": "F_W2", "uniform": "F_u2", "triangular": "F_t2"}

#: Figures 4–9: (figure number, family, source), in the paper's order.
SIMULATION_FIGURES: tuple[tuple[int, str, str], ...] = (
    (4, "wigner", "rule-of-thumb"),
    (5, "uniform", "rule-of-thumb"),
    (6, "triangular", "rule-of-thumb"),
    (7, "wigner", "moment-matched"),
    (8, "uniform", "moment-matched"),
    (9, "triangular", "moment-matched"),
)

_DPI = 96  # (a lighter resolution: a quarter fewer pixels to draw and compress than 110)
_BLUE, _RED, _GREY = "#1f5fa8", "#c0392b", "#7f7f7f"
_FAMILY_COLOURS = {"wigner": "#1f77b4", "uniform": "#2ca02c", "triangular": "#d62728"}
_LEGEND_GROUPS = 10  # Figure 1's lower panel names the first ten groups in its legend


# --------------------------------------------------------------------------------------------
# Labels and data
# --------------------------------------------------------------------------------------------
def _mixture(model) -> Mapping:
    """The model's mixture; refused when the model has none."""
    mix = model.mixture
    if not mix:
        raise SymfallError("this figure needs a model with a mixture (run symfall match first)")
    return mix


def mixture_label(mixture: Mapping, digits: int = 4) -> str:
    """The paper's notation, e.g. ``F_t2(v, 0.9683, (1, 2.5, 4), (7, 8, 9))``."""
    comps = []
    for comp in mixture["components"]:
        keys = ("a", "mode", "b") if "mode" in comp else ("a", "b")
        comps.append("(" + ", ".join(f"{comp[k]:.{digits}g}" for k in keys) + ")")
    fam = FAMILY_LABELS.get(mixture["family"], mixture["family"])
    return f"{fam}(v, {mixture['weight']:.4f}, {comps[0]}, {comps[1]})"


def velocity_unit(model) -> str:
    """The velocity unit recorded in the model file (``"velocity units"`` when unknown)."""
    unit = (model.data.get("units") or {}).get("velocity")
    return literal_label(unit) if unit and unit != "unknown" else "velocity units"


def squared_unit(unit: str) -> str:
    """The unit of a variance: ``(cm/s)²`` for cm/s, ``px²`` for px (never ``cm/s²``)."""
    return f"({unit})²" if any(c in unit for c in "/ ·*^") else f"{unit}²"


def series_for_model(model, data: str | Path | None = None):
    """The :class:`~symfall.series.Series` a model was fitted to, read as the fit read it.

    ``data`` overrides the file; otherwise the model's ``data.path`` is used when it exists with
    the recorded SHA-256, else the shipped benchmark series when the hash is its hash (model files
    moved between machines).  Raises :class:`SymfallError` when the data cannot be found.
    """
    from ..series.synthetic import benchmark_path
    from ..inputs import file_sha256
    from ..series.reading import read_series

    d = model.data
    want = d.get("sha256")
    if data is not None:
        path = Path(data)
    else:
        candidates = [Path(d["path"])] if d.get("path") else []
        candidates.append(benchmark_path())
        path = next((p for p in candidates
                     if p.is_file() and (want is None or file_sha256(p) == want)), None)
        if path is None:
            raise SymfallError(f"the model's data {d.get('path')!r} (sha256 {str(want)[:12]}…) "
                               f"is not found here; pass the series with --data")
    options = (d.get("input") or {}).get("read_options")
    if options:  # recorded by the reader: positions, frames, scale, trim, … as the fit read them
        return read_series(path, **options)
    cols = d.get("columns") or {}
    return read_series(path, time_col=cols.get("time"), velocity_col=cols.get("velocity"),
                       group_col=cols.get("group"),
                       sign="flip" if d.get("sign") == "flipped" else "keep")  # as the fit did


def _panel_letters(axes) -> None:
    """Label the panels (a), (b), … in order."""
    for i, ax in enumerate(axes):
        ax.set_title(f"({chr(ord('a') + i)})", loc="left", fontsize=9)


# --------------------------------------------------------------------------------------------
# Figures 1–3: the data
# --------------------------------------------------------------------------------------------
def series_segments(series) -> list[tuple[np.ndarray, np.ndarray]]:
    """Figure 1's lines: (time since the group's start [s], v) of each group (trajectory)."""
    out = []
    for sl in series.segments():
        t = np.asarray(series.t[sl], dtype=float)
        out.append((t - t[0], np.asarray(series.v[sl], dtype=float)))
    return out


def _end_to_end(segments, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The groups laid end to end on one time axis [s], a NaN between two groups (no line joins
    the end of one drop to the start of the next), each starting one step after the last."""
    ts, vs, start = [], [], 0.0
    for k, (t, v) in enumerate(segments):
        if k:
            ts.append([start - dt / 2])
            vs.append([np.nan])
        ts.append(t + start)
        vs.append(v)
        start += float(t[-1]) + dt
    return np.concatenate(ts), np.concatenate(vs)


def figure_series(series, model, zoom_s: float = 60.0) -> Figure:
    """Figure 1: the velocity series, all of it and the first ``zoom_s`` seconds of each group.

    Each group (drop, particle) is its own line: on the top panel the groups are laid end to end,
    with a break (NaN) and a dotted boundary between two of them; on the bottom one each group's
    first ``zoom_s`` seconds are drawn over one another, time counted from the group's start.
    Time in seconds.
    """
    unit = velocity_unit(model)
    thr = model.parts.get("threshold")
    segments = series_segments(series)
    several = len(segments) > 1
    fig = frame(8.0, 4.6, _DPI, top=0.3, hspace=0.5)
    top, bottom = fig.subplots(2, 1)
    t_all, v_all = _end_to_end(segments, series.dt)
    colours = trajectory_colours(len(segments))  # one look a trajectory (inspect, plot(), here)
    if several:
        ends = np.flatnonzero(np.isnan(v_all))
        for k, piece in enumerate(np.split(np.arange(t_all.size), ends)):
            piece = piece[np.isfinite(v_all[piece])]
            top.plot(t_all[piece], v_all[piece], lw=0.4, color=colours[k])
        for t0 in t_all[ends]:
            top.axvline(t0, color=_GREY, lw=0.6, ls=":")
    else:
        top.plot(t_all, v_all, lw=0.4, color=colours[0], label="data")
    column = (series.columns or {}).get("group")  # legend: "drop 1", "particle 0"
    names = list(series.groups) or [str(k + 1) for k in range(len(segments))]
    for k, (t, v) in enumerate(segments):
        sel = t <= zoom_s
        bottom.plot(t[sel], v[sel], lw=0.8, color=colours[k],
                    label=trajectory_label(column, names[k])
                    if several and k < _LEGEND_GROUPS else None)
    for ax in (top, bottom):
        if thr is not None:
            ax.axhline(thr, color=_RED, lw=0.8, ls="--", label=f"split threshold {thr:.3g} {unit}")
        ax.set_ylabel(f"v [{unit}]")
    groups = f", {len(segments)} groups laid end to end" if several else ""
    top.set_title(f"Figure 1. The velocity series ({series.n} samples, dt = {series.dt:.4g} s"
                  f"{groups})", fontsize=10)
    top.legend(loc="upper right", fontsize=8)
    if several:
        top.set_xlabel("t [s], the groups one after another", fontsize=8)
    bottom.set_xlabel("t since the start of each group [s]" if several else "t [s]")
    longest = max((float(t[-1]) for t, _ in segments if len(t)), default=0.0)
    shown = (f"first {zoom_s:g} s" if longest > zoom_s else "whole") + \
        (" of each group" if several else "")
    bottom.set_title(shown, fontsize=9, loc="right")
    if several:  # one entry per group (drop, particle), and the threshold
        named = f"first {_LEGEND_GROUPS} of {len(segments)} groups" \
            if len(segments) > _LEGEND_GROUPS else None
        bottom.legend(loc="upper right", fontsize=7, ncol=2 if len(segments) > 4 else 1,
                      title=named, title_fontsize=7)
    return fig


def figure_scatter(series, model, max_points: int = 20000, seed: int = 0, *,
                   derivatives=None) -> Figure:
    """Figure 2: the (v, v'') data and the fitted curve of (model-equation).

    With the paper's labels (docs/paper.md §1) the four-term equation
    β9 v''² + β6 v'' v − β3 v'' − β1 v = 0 solves for v as
    v = −(β9 v'' − β3) v''/(β6 v'' − β1); v'' in velocity per step² (step = one sample).
    At most ``max_points`` points are drawn (a seeded subsample).  ``derivatives``: the
    series' :class:`~symfall.series.differences.Derivatives` when already computed (with the
    model's ``data.smooth``), else they are computed here.
    """
    from ..symbolic.expressions import paper_betas

    d = derivatives if derivatives is not None else _model_derivatives(series, model)
    b = paper_betas(model.fit["coefficients"])
    unit = velocity_unit(model)
    rng = np.random.Generator(np.random.PCG64(stream(seed, "scatter")))
    idx = np.arange(d.n) if d.n <= max_points else rng.choice(d.n, max_points, replace=False)
    fig = frame(6.4, 4.4, _DPI, top=0.5)  # (a title of two lines: it fits the width)
    ax = fig.subplots()
    ax.scatter(d.ddv[idx], d.v[idx], s=2, color=_GREY, alpha=0.35, lw=0, label="data")
    lo, hi = np.quantile(d.ddv, [0.002, 0.998])
    x = np.linspace(lo, hi, 2001)
    with np.errstate(divide="ignore", invalid="ignore"):
        y = -(b["beta9"] * x - b["beta3"]) * x / (b["beta6"] * x - b["beta1"])
    vlo, vhi = np.quantile(d.v, [0.0005, 0.9995])
    pad = 0.15 * (vhi - vlo)
    y[(y < vlo - pad) | (y > vhi + pad) | ~np.isfinite(y)] = np.nan
    ax.plot(x, y, color=_RED, lw=1.6,
            label=r"$v = -(\beta_9 v'' - \beta_3)\,v''/(\beta_6 v'' - \beta_1)$")
    ax.set_xlim(lo, hi)
    ax.set_ylim(vlo - pad, vhi + pad)
    ax.set_xlabel(f"v'' [{unit} per step²]")
    ax.set_ylabel(f"v [{unit}]")
    ax.set_title("Figure 2. The data of (v, v'') and the fitted ADE\n"
                 f"(β9 = {b['beta9']:.3g}, β6 = {b['beta6']:.3g}, β3 = {b['beta3']:.3g}, "
                 f"β1 = {b['beta1']:.3g})", fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    return fig


def _model_derivatives(series, model):
    """v, v', v'' (per step) of ``series`` as the model's fit computed them (``data.smooth``)."""
    from ..series.differences import derivatives

    return derivatives(series, model.data.get("smooth") and tuple(model.data["smooth"]))


def _superposition(mixture: Mapping):
    """The superposition (a distribution with ``pdf``) of a model file's mixture."""
    from ..mixtures.superposition import superposition_from_dict

    return superposition_from_dict(mixture)


def figure_histogram(series, models: Sequence, bins: int = 120) -> Figure:
    """Figure 3 (v-histogram): the velocity histogram with the superposition densities.

    Two panels: the rule-of-thumb superpositions (Example 1) and the moment-matched ones
    (Example 2), one curve per family.
    """
    unit = velocity_unit(models[0])
    fig = frame(9.0, 3.8, _DPI, top=0.6, wspace=0.05)
    axes = fig.subplots(1, 2, sharey=True)
    v = series.v
    lo = min(float(v.min()), *(m.mixture["components"][0]["a"] for m in models)) - 0.2
    hi = max(float(v.max()), *(m.mixture["components"][1]["b"] for m in models)) + 0.2
    grid = np.linspace(lo, hi, 1500)
    for ax, source in zip(axes, ("rule-of-thumb", "moment-matched")):
        ax.hist(v, bins=bins, density=True, color="#c6d7ea", edgecolor="none", label="data")
        for m in models:
            mix = m.mixture
            if mix.get("source") != source:
                continue
            pdf = np.asarray(_superposition(mix).pdf(grid), dtype=float)
            ax.plot(grid, pdf, lw=1.2, color=_FAMILY_COLOURS[mix["family"]],
                    label=FAMILY_LABELS[mix["family"]])
        ax.set_xlabel(f"v [{unit}]")
        ax.set_title(source.replace("-", " "), fontsize=9)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("density")
    fig.suptitle("Figure 3. The histogram of velocity samples and the two-part superpositions",
                 fontsize=10)
    return fig


# --------------------------------------------------------------------------------------------
# Figures 4–11: simulations
# --------------------------------------------------------------------------------------------
def figure_simulations(model, figure: int, seed: int, steps: int = 2000, runs: int = 4,
                       burn_in: int = 1000) -> Figure:
    """Figures 4–9: ``runs`` independent simulated trajectories (newmain) of ``steps`` steps.

    Run j starts from v0 = v1 = v̄ and reads the report's stream ``figure`` (figure, j); the
    first ``burn_in`` steps are dropped.
    """
    from ..patterns.fused import simulate

    mix = _mixture(model)
    traj = simulate(model, steps=steps, seed=stream(seed, "figure", figure), trajectories=runs,
                    burn_in=burn_in)
    unit = velocity_unit(model)
    thr = model.parts.get("threshold")
    fig = frame(9.0, 5.4, _DPI, top=0.5, wspace=0.05, hspace=0.15)
    axes = fig.subplots(2, 2, sharex=True, sharey=True).ravel()
    for ax, row in zip(axes, traj):
        ax.plot(np.arange(steps), row, lw=0.5, color=_BLUE, label="simulated v")
        if thr is not None:
            ax.axhline(thr, color=_RED, lw=0.7, ls="--",
                       label=f"the parts' split threshold {thr:.3g} {unit}")
    axes[0].legend(loc="upper right", fontsize=7)
    for ax in axes[2:]:
        ax.set_xlabel("step n")
    for ax in axes[::2]:
        ax.set_ylabel(f"v [{unit}]")
    _panel_letters(axes)
    eps = mix["epsilon"]["selected"]
    fig.suptitle(f"Figure {figure}. Simulated velocity under {mixture_label(mix)}  "
                 f"(ε = {eps:.4g}; {mix['source']})", fontsize=9)
    return fig


def initial_values(model, seed: int, count: int = 9) -> np.ndarray:
    """Figure 10's initial values: ``count`` values uniform on the data's observed range
    (``parts.range1`` low end to ``parts.range2`` high end), from the report's stream
    ``figure`` (10)."""
    p = model.parts
    lo = p.get("range1", [p["m1"] - 3 * math.sqrt(p["var1"])])[0]
    hi = p.get("range2", [None, p["m2"] + 3 * math.sqrt(p["var2"])])[1]
    rng = np.random.Generator(np.random.PCG64(stream(seed, "figure", 10)))
    return np.round(rng.uniform(lo, hi, count), 3)


def figure_initial_values(model, seed: int, steps: int = 1000, count: int = 9) -> Figure:
    """Figure 10 (initialtwotr2): runs from ``count`` random initial values v0 = v1.

    Run j starts from the j-th value of :func:`initial_values` and reads the report's stream
    ``figure`` (10, j); nothing is dropped: steps 0 and 1 are v0 and v1 (red dots), then the
    ``steps`` simulated values.
    """
    from ..patterns.fused import simulate

    mix = _mixture(model)
    starts = initial_values(model, seed, count)
    unit = velocity_unit(model)
    fig = frame(9.0, 6.6, _DPI, top=0.55, wspace=0.05, hspace=0.2)
    axes = fig.subplots(3, 3, sharex=True, sharey=True).ravel()
    for j, (ax, x0) in enumerate(zip(axes, starts)):
        row = simulate(model, steps=steps, seed=stream(seed, "figure", 10, j), v0=float(x0),
                       v1=float(x0))
        ax.plot(np.arange(steps + 2), np.concatenate([[x0, x0], row]), lw=0.5, color=_BLUE,
                label="simulated v")
        ax.plot([0, 1], [x0, x0], "o", color=_RED, ms=3, label="v0 = v1, the start")
        ax.text(0.98, 0.95, f"v0 = v1 = {x0:.3g}", transform=ax.transAxes, ha="right",
                va="top", fontsize=7)
    axes[0].legend(loc="lower right", fontsize=6)
    for ax in axes[6:]:
        ax.set_xlabel("step n")
    for ax in axes[::3]:
        ax.set_ylabel(f"v [{unit}]")
    _panel_letters(axes)
    fig.suptitle(f"Figure 10. Simulated velocity from nine random initial values, "
                 f"{mixture_label(mix)}", fontsize=9)
    return fig


def figure_long_time(model, seed: int, steps: int = 6500, windows: int = 9) -> Figure:
    """Figure 11 (longtimetwotr2): one run of ``steps`` iterations shown in ``windows``
    consecutive windows (the report's stream ``figure`` (11), its run 0)."""
    from ..patterns.fused import simulate

    mix = _mixture(model)
    row = simulate(model, steps=steps, seed=stream(seed, "figure", 11), trajectories=1)
    row = np.asarray(row).reshape(-1)
    unit = velocity_unit(model)
    edges = np.linspace(0, steps, windows + 1).astype(int)
    side = int(math.ceil(math.sqrt(windows)))
    fig = frame(9.0, 6.6, _DPI, top=0.55, bottom=0.4, wspace=0.05, hspace=0.35)
    axes = fig.subplots(side, side, sharey=True).ravel()
    for k, ax in enumerate(axes):
        if k >= windows:
            ax.set_visible(False)
            continue
        n = np.arange(edges[k], edges[k + 1])
        ax.plot(n, row[n], lw=0.5, color=_BLUE, label="simulated v (one run)" if k == 0 else None)
        ax.set_xlim(n[0], n[-1])
        ax.tick_params(labelsize=7)
    for ax in axes[::side]:
        ax.set_ylabel(f"v [{unit}]")
    for ax in axes[windows - side:windows]:
        ax.set_xlabel("step n", fontsize=8)
    _panel_letters(axes[:windows])
    axes[0].legend(loc="upper right", fontsize=6)
    fig.suptitle(f"Figure 11. One run of {steps} iterations in {windows} windows, "
                 f"{mixture_label(mix)}", fontsize=9)
    return fig


# --------------------------------------------------------------------------------------------
# Figure 12: pattern statistics
# --------------------------------------------------------------------------------------------
_PATTERN_PANELS = (
    ("mean", "mean v̄ [{u}]"),
    ("variance", "variance γ(0) [{u2}]"),
    ("lag1", "lag-1 autocorrelation"),
    ("share_above", "share of time above the threshold"),
    ("burst_rate", "bursts per 1000 steps"),
    ("burst_mean_duration", "mean burst duration [steps]"),
)


def _stat(d: Mapping, key: str) -> tuple[float, float]:
    """(value, spread across runs) of one pattern statistic (``lag1`` from the acf)."""
    spread = d.get("run_spread") or {}
    if key == "lag1":
        return float(d["acf"][1]), float(spread.get("lag1", float("nan")))
    if key in ("burst_rate", "burst_mean_duration"):
        v = d.get({"burst_rate": "burst_rate_per_1000_steps",
                   "burst_mean_duration": "burst_mean_duration_steps"}[key])
        return (float("nan") if v is None else float(v)), float("nan")
    return float(d[key]), float(spread.get(key, float("nan")))


def figure_patterns(data_stats: Mapping, simulations: Mapping[str, Mapping], unit: str) -> Figure:
    """Figure 12 (not in the paper): pattern statistics of each simulation beside the data's.

    ``data_stats`` and each value of ``simulations`` are
    :meth:`symfall.patterns.PatternStatistics.to_dict` results (same threshold); error bars are
    the spread (std) across runs from different initial values.  The last panel is the
    autocorrelation to lag 10.
    """
    names = list(simulations)
    fig = frame(10.0, 7.2, _DPI, left=0.6, top=0.6, bottom=0.95, hspace=1.0)
    axes = fig.subplots(3, 3).ravel()
    x = np.arange(len(names))
    for ax, (key, label) in zip(axes, _PATTERN_PANELS):
        vals = [_stat(simulations[n], key) for n in names]
        ax.errorbar(x, [v for v, _ in vals], yerr=[0 if not math.isfinite(s) else s for _, s in vals],
                    fmt="o", color=_BLUE, ms=4, capsize=2, label="simulations")
        dv, _ = _stat(data_stats, key)
        if math.isfinite(dv):
            ax.axhline(dv, color=_RED, lw=1.0, ls="--", label="data")
        ax.set_title(label.format(u=unit, u2=squared_unit(unit)), fontsize=8)
        ax.set_xticks(x, names, rotation=60, fontsize=6.5, ha="right")
        ax.tick_params(axis="y", labelsize=7)
    axes[0].legend(fontsize=7)
    ax = axes[6]
    lags = np.arange(len(data_stats["acf"]))
    for n, colour in zip(names, trajectory_colours(len(names))):  # (no red: the data's)
        ax.plot(lags, simulations[n]["acf"], lw=0.8, marker=".", ms=3, label=n, color=colour)
    ax.plot(lags, data_stats["acf"], color=_RED, lw=1.6, ls="--", label="data")
    ax.set_xlabel("lag [steps]")
    ax.set_title("autocorrelation", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=5.5, ncol=2, loc="lower left")
    ax = axes[7]
    w1 = [simulations[n].get("w1") for n in names]
    ax.bar(x, [np.nan if w is None else w for w in w1], color=_BLUE, label="simulations")
    ax.legend(fontsize=6)
    ax.set_xticks(x, names, rotation=60, fontsize=6.5, ha="right")
    ax.set_title(f"W1 distance to the data's distribution [{unit}]", fontsize=8)
    ax.tick_params(axis="y", labelsize=7)
    ax = axes[8]
    ws = [(simulations[n].get("window_spread") or {}).get("mean", np.nan) for n in names]
    ax.bar(x, ws, color=_BLUE, label="simulations")
    d_ws = (data_stats.get("window_spread") or {}).get("mean")
    if d_ws is not None:
        ax.axhline(d_ws, color=_RED, lw=1.0, ls="--", label="data")
    ax.legend(fontsize=6)
    ax.set_xticks(x, names, rotation=60, fontsize=6.5, ha="right")
    ax.set_title(f"std of the mean over 9 windows [{unit}]", fontsize=8)
    ax.tick_params(axis="y", labelsize=7)
    fig.suptitle("Figure 12. Pattern statistics of the simulations (blue; in the autocorrelation "
                 "panel one colour each) beside the data's (red, dashed)", fontsize=10)
    return fig
