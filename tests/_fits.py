"""The plain estimators the lower-level tests fit with (test helper, not a test module).

``fit_series`` is the paper's estimator alone (the nine-term L1 fit with no constraint and no
tracking-noise correction: the fit those tests check, the Lasso, the refit, the diagnostics),
its penalised solution itself (``debias=False``: the default refits the selected support),
written with today's one core :func:`symfall.learning.estimator.estimate` without the
recursion's likelihood beside it; ``plain`` its FitResult.  The default (the likelihood's
model, the paper's four terms, E ζ = 0, the noise estimated) is tested through ``estimate``.
"""

from __future__ import annotations

from symfall.learning.estimator import estimate

PLAIN = {"terms": "all", "constraint": "none", "tracking_noise": "none", "replicates": 0,
         "debias": False}


def plain(series, **options):
    """The FitResult of the plain fit (``options`` override :data:`PLAIN`)."""
    return estimate(series, with_likelihood=False, **{**PLAIN, **options})


def fit_series(series, **options):
    """The Model of the plain fit (``options`` override :data:`PLAIN`)."""
    return plain(series, **options).model
