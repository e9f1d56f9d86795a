"""Stage 8, beside the report and the sweeps: the notebook API.

:class:`SoftLasso` (:mod:`~symfall.notebook.softlasso`) is the whole method as an estimator in
the manner of scikit-learn and statsmodels: ``SoftLasso(...).fit(df, t="t", v="v",
groups="drop")`` on arrays, pandas objects or a file, then ``coef_``, ``params_``, ``summary()``
(:mod:`~symfall.notebook.result_tables`), ``simulate()``, ``forecast()`` and ``predict()`` (the
model's Kalman filter, :mod:`~symfall.learning.kalman`), ``plot()`` (:mod:`~symfall.notebook.plots`)
and ``save()``.
"""

from __future__ import annotations

from .softlasso import FITTED_ATTRIBUTES, SUPERPOSITIONS, NotFittedError, SoftLasso

__all__ = ["SoftLasso", "NotFittedError", "FITTED_ATTRIBUTES", "SUPERPOSITIONS"]
