"""Stage 2, the measured series: a validated :class:`Series` (:mod:`~symfall.series.arrays`),
read from a CSV (:mod:`~symfall.series.reading`, with :mod:`~symfall.series.tables`,
:mod:`~symfall.series.columns` and :mod:`~symfall.series.layout` for the table's layout,
:mod:`~symfall.series.units` for frames, scales and units, :mod:`~symfall.series.positions` for
velocities from positions, :mod:`~symfall.series.trimming` for release transients and
:mod:`~symfall.series.resampling` for its time grid; docs/input-format.md), its numerical
derivatives (:mod:`~symfall.series.differences`), the two-part split of its velocity
(:mod:`~symfall.series.parts`) and the shipped synthetic benchmark (:mod:`~symfall.series.synthetic`).

The package's names are those of :mod:`~symfall.series.arrays`, :mod:`~symfall.series.reading`
and the two parts (:func:`otsu_threshold`, :func:`two_parts`).
"""

from __future__ import annotations

from . import arrays, parts, reading
from .arrays import *  # noqa: F401,F403
from .parts import *  # noqa: F401,F403
from .reading import *  # noqa: F401,F403

__all__ = [*arrays.__all__, *reading.__all__, *parts.__all__]
