r"""The report's figures' frames: fixed margins in inches, instead of a layout engine.

matplotlib's constrained layout measures every tick label of every axes before it draws, which
was half of each figure's time; the report's figures have few shapes, so each gets its margins
and gaps written once here (:func:`frame`), and a figure is laid out in the time it is drawn.
One model has one colour in every figure that shows it (:data:`MODEL_COLOURS`).
"""

from __future__ import annotations

from matplotlib.figure import Figure

__all__ = ["frame", "MODEL_COLOURS"]

#: The colour of the data and of each model of §8 (Figures 13 and 14).
MODEL_COLOURS = {"data": "#1f5fa8", "iid": "#7f7f7f", "markov": "#2ca02c",
                 "semi-markov": "#9467bd", "memory": "#d62728"}


def frame(width: float, height: float, dpi: float, left: float = 0.75, right: float = 0.2,
          bottom: float = 0.55, top: float = 0.45, wspace: float = 0.25,
          hspace: float = 0.3) -> Figure:
    """A ``width`` × ``height`` inch figure with the given margins [inches] (``top`` above the
    axes, room for a title) and gaps between axes (``wspace``, ``hspace``: fractions of an
    axes' width and height, as matplotlib takes them), no layout engine."""
    fig = Figure(figsize=(width, height), dpi=dpi)
    fig.subplots_adjust(left=left / width, right=1.0 - right / width, bottom=bottom / height,
                        top=1.0 - top / height, wspace=wspace, hspace=hspace)
    return fig
