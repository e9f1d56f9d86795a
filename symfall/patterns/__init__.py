"""Stage 7, pattern statistics of trajectories (mean, variance, autocorrelation, sudden
accelerations, W1, long-time spread).  Re-exports :mod:`symfall.patterns.statistics` (the old
``symfall.patterns`` module).
"""

from __future__ import annotations

from .statistics import *  # noqa: F401,F403
from .statistics import __all__  # noqa: F401
