"""symfall: the soft-Lasso model of a ball falling in a non-Newtonian fluid.

A data-driven, symbolic, stochastic toolkit: learn a sparse quadric ADE from a velocity series
(cvxpy), reformulate it by completing the square, solve the soft-Lasso ε equation (CasADi), and
simulate the recursion (newmain) with generated C.  See README.md, and the documentation site
built from docs/, for a tour.

The package is laid out by the method's stages, each importing only from those before it:
:mod:`symfall.symbolic` → :mod:`symfall.series` → :mod:`symfall.model` → :mod:`symfall.learning`
→ :mod:`symfall.mixtures` → :mod:`symfall.simulation` → :mod:`symfall.patterns` →
:mod:`symfall.report`, :mod:`symfall.sweep` and :mod:`symfall.notebook` →
:mod:`symfall.campaign` → :mod:`symfall.commands` (the command line).

In a notebook::

    import symfall
    est = symfall.SoftLasso().fit(df, time_col="t", velocity_col="v", group_col="drop")
    print(est.summary())
    v = est.simulate(2000, seed=1)
    f = est.forecast(steps=10)   # the fitted model's Kalman forecast, (n, 10) [cm/s]

The public API (``dir(symfall)``) is imported lazily, so that ``symfall --help`` stays fast.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "SoftLasso": "symfall.notebook.softlasso",
    "NotFittedError": "symfall.notebook.softlasso",
    "SymfallError": "symfall.errors",
    "InadmissibleError": "symfall.errors",
    "solve_epsilon": "symfall.symbolic.epsilon",
    "EpsilonSolution": "symfall.symbolic.epsilon",
    "check_identities": "symfall.symbolic.identities",
    "read_series": "symfall.series.reading",
    "inspect_series": "symfall.series.inspection",
    "Inspection": "symfall.series.inspection",
    "Series": "symfall.series.arrays",
    "load_model": "symfall.model",
    "save_model": "symfall.model",
    "Model": "symfall.model",
    "fit": "symfall.notebook.softlasso",
    "estimate": "symfall.learning.estimator",
    "FitOptions": "symfall.learning.options",
    "series_from_arrays": "symfall.series.arrays",
    "series_from_data": "symfall.series.frames",
    "benchmark_path": "symfall.series.synthetic",
    "match_moments": "symfall.mixtures.matching",
    "mixture_for_model": "symfall.mixtures.matching",
    "forecast": "symfall.learning.kalman",
    "predict": "symfall.learning.kalman",
    "simulate": "symfall.patterns.fused",
    "setup_from_model": "symfall.simulation.setup",
    "export_c": "symfall.simulation.export",
    "pattern_statistics": "symfall.patterns.statistics",
    "run_report": "symfall.report.pipeline",
    "Campaign": "symfall.campaign.api",
}

__all__ = ["__version__", *_LAZY]

#: Old names kept for one release (each warns): old → new.  Not in ``__all__``, so that
#: ``from symfall import *`` does not shadow the standard library's ``inspect``.
_RENAMED = {"inspect": "inspect_series"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if name in _RENAMED:
        import warnings

        new = _RENAMED[name]
        warnings.warn(f"symfall.{name} is deprecated and will be removed in the next release; "
                      f"use symfall.{new}", FutureWarning, stacklevel=2)
        return __getattr__(new)
    raise AttributeError(f"module 'symfall' has no attribute {name!r}")


def __dir__():
    """The public API and the subpackages (not this module's own imports)."""
    own = {"annotations", "importlib"}
    return sorted((set(globals()) - own) | set(__all__))
