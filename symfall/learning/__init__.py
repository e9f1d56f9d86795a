"""Stage 3, learning the ADE: the library matrix Θ, the L1-penalised fit with cvxpy, the
stationarity diagnostic, and :func:`fit_series`, which turns a :class:`~symfall.series.Series`
into a :class:`~symfall.model.Model`.
"""

from __future__ import annotations

from .estimator import *  # noqa: F401,F403
from .estimator import __all__  # noqa: F401
