"""Stage 4, learning the ADE: the options (:mod:`~symfall.learning.options`), the library
matrix Θ (:mod:`~symfall.learning.library`), its moments corrected for the tracking noise
(:mod:`~symfall.learning.moments`), the L1-penalised fit with cvxpy
(:mod:`~symfall.learning.lasso`), the intervals (:mod:`~symfall.learning.intervals`), the
recursion's likelihood, the default model (:mod:`~symfall.learning.likelihood`,
:mod:`~symfall.learning.likelihood_fit`, :mod:`~symfall.learning.estimators`), the stationarity
diagnostic (:mod:`~symfall.learning.stationarity`), the fitted model's forecast by its Kalman
filter (:mod:`~symfall.learning.kalman`) and :func:`estimate`, the one core of every
fit, which turns a :class:`~symfall.series.Series` into a :class:`~symfall.model.Model`
(:mod:`~symfall.learning.estimator`).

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
