"""Stage 4, learning the ADE: the library matrix Θ (:mod:`~symfall.learning.library`), the
L1-penalised fit with cvxpy (:mod:`~symfall.learning.lasso`), the stationarity diagnostic
(:mod:`~symfall.learning.stationarity`), the block bootstrap (:mod:`~symfall.learning.bootstrap`)
and :func:`fit_series`/:func:`estimate`, which turn a :class:`~symfall.series.Series` into a
:class:`~symfall.model.Model` (:mod:`~symfall.learning.estimator`).

The estimator's names are re-exported here, imported on first use (PEP 562): the estimator
loads CasADi and cvxpy, which the command line must not pay for at start-up.
"""

from __future__ import annotations

import importlib


def __getattr__(name: str):
    estimator = importlib.import_module(f"{__name__}.estimator")
    if name == "__all__" or name in estimator.__all__:
        return getattr(estimator, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
