"""Every figure symfall draws, drawn here and read through matplotlib's objects (not pixels):
each axis that says what it shows has a unit, every mark is in a legend (or is drawn in the
style of a mark that is), every title fits inside its figure, a trajectory has one colour and
one name wherever it is drawn, and the campaign figure shows v̄ with its points on the axes and
no error bar below a physical bound."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PathCollection
from matplotlib.colors import to_hex
from matplotlib.container import ErrorbarContainer
from matplotlib.lines import Line2D

import symfall
from symfall.model import load_model
from symfall.report import figures as F
from symfall.report.burst_figure import figure_bursts
from symfall.report.validation_figure import figure_validation

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
TRACKS = ROOT / "tests" / "series" / "data" / "trackpy-video.csv"
#: The colours of helper lines (group boundaries, the zero line): grey and black.
_HELPER_COLOURS = {to_hex((127 / 255,) * 3), to_hex("black")}


def _legend_styles(fig) -> tuple[set, set]:
    """The labels and the (colour, line style, marker) of every legend entry of ``fig``."""
    labels, styles = set(), set()
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes)]
    for legend in (lg for lg in legends if lg is not None):
        labels |= {t.get_text() for t in legend.get_texts()}
        for h in legend.legend_handles:
            if isinstance(h, Line2D):
                styles.add((to_hex(h.get_color()), h.get_linestyle(), h.get_marker()))
    return labels, styles


def _unlegended_marks(fig) -> list[str]:
    """The lines and points of ``fig`` that no legend names, in no legend entry's style (grey
    helper lines, grids and the zero line excepted)."""
    labels, styles = _legend_styles(fig)
    missing = []
    for ax in fig.axes:
        legended = {id(x) for c in ax.containers if c.get_label() in labels
                    for x in (c.lines if isinstance(c, ErrorbarContainer) else c)
                    for x in (x if isinstance(x, tuple) else (x,)) if x is not None}
        for line in ax.get_lines():
            if id(line) in legended:
                continue  # an error bar's marks, the bar named in a legend
            label = line.get_label()
            style = (to_hex(line.get_color()), line.get_linestyle(), line.get_marker())
            helper = to_hex(line.get_color()) in _HELPER_COLOURS and \
                line.get_linestyle() in (":", "-") and line.get_marker() in ("None", "", None)
            if label in labels or style in styles or (label.startswith("_") and helper):
                continue
            if len(line.get_xdata()) <= 2 and line.get_linestyle() == "None":
                continue  # an error bar's cap
            missing.append(f"{ax.get_title() or ax.get_ylabel()}: {label} {style}")
    return missing


def _check(fig, name: str) -> None:
    FigureCanvasAgg(fig)
    renderer = fig.canvas.get_renderer()
    fig.draw_without_rendering()
    width = fig.bbox.width
    for ax in fig.axes:
        if not ax.get_visible() or not ax.has_data():
            continue
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            quantity = label.strip().split(" ")[0] if label else ""
            if quantity in ("v", "t", "v''") or label.startswith(("t ", "v ")):
                assert "[" in label, f"{name}: no unit on {label!r}"
        for title in (ax.title, ax._left_title, ax._right_title):
            if title.get_text():
                box = title.get_window_extent(renderer)
                assert box.x0 >= -1 and box.x1 <= width + 1, f"{name}: title cut: {title}"
    for text in (t for t in (fig._suptitle,) if t is not None):
        box = text.get_window_extent(renderer)
        assert box.x0 >= -1 and box.x1 <= width + 1, f"{name}: title cut: {text.get_text()}"
    assert any(ax.get_xlabel() for ax in fig.axes) or fig._supxlabel, f"{name}: no x label"
    assert any(ax.get_ylabel() for ax in fig.axes if ax.has_data()) or \
        any(ax.get_title() for ax in fig.axes), f"{name}: no y label"
    missing = _unlegended_marks(fig)
    assert not missing, f"{name}: marks in no legend: {missing}"


@pytest.fixture(scope="module")
def drawn():
    """Every figure: inspect's plot, SoftLasso.plot(), the report's Figures 1–14 and the
    campaign figure, drawn from the committed model files and the shipped data."""
    model = load_model(MODELS / "mm-triangular.json")
    models = [load_model(p) for p in sorted(MODELS.glob("*-*.json")) if p.name[0] != "."]
    series = F.series_for_model(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        info = symfall.inspect_series(str(TRACKS), fps=50, position_col="y", scale="0.0125cm")
        est = symfall.SoftLasso(replicates=0, chain="none").fit(
            str(TRACKS), fps=50, position_col="y", scale="0.0125cm")
        plot = est.plot()
    report = json.loads((ROOT / "reports" / "default" / "report.json").read_text())
    pats = report["patterns"]
    rng = np.random.default_rng(0)
    stretch = {k: 2.0 + rng.normal(size=400) for k in ("data", "iid", "markov")}
    bursts = {**report["bursts"], "stretch": {**stretch, "dt": 0.02, "steps": 400}}
    validation = report["bursts"]["validation"]
    validation = {**validation, "stretch": {
        **{k: 2.0 + rng.normal(size=400) for k in ("data", "iid", "markov", "semi-markov",
                                                   "memory")}, "dt": 0.02, "steps": 400}}
    from symfall.campaign.figures import draw_condition

    rows = [{"status": "ok", "admissible": True, "velocity_unit": "cm/s", "noise_unit": "cm/s",
             "concentration_mM": c, "vbar": 2.0 + 0.1 * c / 40, "epsilon": 0.07,
             "epsilon_lo": 0.06, "epsilon_hi": 0.08, "noise_sigma": s, "noise_sigma_se": se,
             "k2": k2, "k2_lo": k2 / 2, "k2_hi": None, "undetermined": ""}
            for c, s, se, k2 in ((40, 0.05, 0.04, 3e2), (80, 0.09, 0.001, 5e8))]
    return {
        "inspect": info.figure(), "SoftLasso.plot": plot,
        "Figure 1": F.figure_series(series, model), "Figure 2": F.figure_scatter(series, model),
        "Figure 3": F.figure_histogram(series, models),
        "Figure 9": F.figure_simulations(model, 9, seed=1, steps=300, burn_in=10),
        "Figure 10": F.figure_initial_values(model, seed=1, steps=200),
        "Figure 11": F.figure_long_time(model, seed=1, steps=900),
        "Figure 12": F.figure_patterns(pats["data"], pats["simulations"], "cm/s"),
        "Figure 13": figure_bursts(bursts, "cm/s"),
        "Figure 14": figure_validation(validation, "cm/s"),
        "campaign": draw_condition(rows, "concentration_mM"),
        "_info": info, "_est": est, "_rows": rows}


@pytest.mark.parametrize("name", ["inspect", "SoftLasso.plot", "Figure 1", "Figure 2",
                                  "Figure 3", "Figure 9", "Figure 10", "Figure 11", "Figure 12",
                                  "Figure 13", "Figure 14", "campaign"])
def test_each_figure_has_units_legends_for_its_marks_and_titles_that_fit(drawn, name):
    _check(drawn[name], name)


def test_the_checks_catch_a_mark_without_a_legend_and_a_title_cut_off(drawn):
    """The negative twins: the checks above fail on a broken figure."""
    fig = F.figure_simulations(load_model(MODELS / "mm-triangular.json"), 9, seed=1, steps=100,
                               burn_in=10)
    fig.axes[0].get_legend().remove()
    with pytest.raises(AssertionError, match="marks in no legend"):
        _check(fig, "no legend")
    fig = F.figure_scatter(F.series_for_model(load_model(MODELS / "fit.json")),
                           load_model(MODELS / "fit.json"))
    fig.axes[0].set_title("x" * 300)
    with pytest.raises(AssertionError, match="title cut"):
        _check(fig, "long title")


def test_a_trajectory_has_one_colour_and_one_name_in_every_figure(drawn):
    """trackpy's particle 1: the same colour and the same legend word in ``inspect --plot``,
    ``SoftLasso.plot()`` and the report's Figure 1."""
    est = drawn["_est"]
    model = est.model_
    fig1 = F.figure_series(est.series_, model)

    def entries(fig) -> dict:
        out = {}
        for ax in fig.axes:
            for line in ax.get_lines():
                if line.get_label().startswith("particle"):
                    out[line.get_label()] = to_hex(line.get_color())
        return out

    seen = [entries(drawn["inspect"]), entries(drawn["SoftLasso.plot"]), entries(fig1)]
    assert seen[0] == seen[1] == seen[2] and set(seen[0]) == {"particle 0", "particle 1",
                                                              "particle 2"}, seen
    assert len(set(seen[0].values())) == 3  # three colours


def test_the_campaign_figure_shows_vbar_its_points_and_no_bar_below_zero(drawn):
    fig = drawn["campaign"]
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == "v̄ [cm/s]" and "tracking noise σ̂ [cm/s]" in titles
    assert "c [cm/s]" in titles
    sigma = fig.axes[titles.index("tracking noise σ̂ [cm/s]")]
    for container in sigma.containers:
        if isinstance(container, ErrorbarContainer):
            for seg in container.lines[2][0].get_segments():
                assert min(seg[:, 1]) >= 0.0, seg  # σ̂ − 1.96 se held at 0
    k2 = fig.axes[titles.index("k²")]
    assert k2.get_yscale() == "log"  # 3e2 and 5e8 both visible
    xlims = {tuple(np.round(ax.get_xlim(), 9)) for ax in fig.axes if ax.has_data()}
    assert len(xlims) == 1  # one x-range for every panel
    points = [c for ax in fig.axes for c in ax.collections if isinstance(c, PathCollection)]
    assert not points or all(len(c.get_offsets()) for c in points)
