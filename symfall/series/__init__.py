"""Stage 2, the measured series: reading a CSV into a validated :class:`Series`, its numerical
derivatives (:mod:`~symfall.series.differences`), the two-part split of its velocity
(:mod:`~symfall.series.parts`) and the shipped synthetic benchmark (:mod:`~symfall.series.synthetic`).

Re-exports :mod:`symfall.series.reading` (the old ``symfall.series`` module).
"""

from __future__ import annotations

from .reading import *  # noqa: F401,F403
from .reading import __all__  # noqa: F401
