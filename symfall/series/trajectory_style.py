"""One look for one trajectory, in every figure and tool: its colour, its label, its order.

``symfall inspect --plot`` (:mod:`symfall.series.inspection`), :meth:`symfall.SoftLasso.plot`
(:mod:`symfall.notebook.plots`) and the report's Figure 1 (:mod:`symfall.report.figures`) draw
the trajectories (drops, particles) of a series in the order they were read, trajectory k in
``trajectory_colours(n)[k]`` and labelled ``trajectory_label(column, name)``: the group column's
own word and the trajectory's name ("particle 0" for trackpy's column, "drop 2" for a ``drop``
column), so that a trajectory has the same colour and name wherever it is drawn.  The palette
has no red: red marks the data's statistics and the thresholds in the report's figures.
"""

from __future__ import annotations

__all__ = ["PALETTE", "trajectory_colours", "trajectory_label", "trajectory_word"]

#: The trajectories' colours, in order (no red).
PALETTE: tuple[str, ...] = ("#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#17becf", "#bcbd22",
                            "#e377c2", "#7f7f7f", "#ff7f0e", "#393b79")


def trajectory_colours(n: int) -> list:
    """The colours of ``n`` trajectories: :data:`PALETTE`, or evenly spaced on a continuous
    colour map when there are more trajectories than it has colours."""
    if n <= len(PALETTE):
        return list(PALETTE[:max(n, 0)])
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(0.05 + 0.9 * k / (n - 1)) for k in range(n)]


def trajectory_word(column: str | None) -> str:
    """The word a trajectory is called by: the group column's name, else ``trajectory``."""
    return str(column) if column else "trajectory"


def trajectory_label(column: str | None, name) -> str:
    """A trajectory's legend entry: ``"particle 0"`` (the column's word and the name), drawn
    literally (a ``$`` in a user's column or group name is not read as math:
    :func:`symfall.series.text.literal_label`)."""
    from .text import literal_label

    return literal_label(f"{trajectory_word(column)} {name}")
