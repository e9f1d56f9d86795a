"""symfall: the soft-Lasso model of a ball falling in a non-Newtonian fluid.

A data-driven, symbolic, stochastic toolkit: learn a sparse quadric ADE from a velocity series
(cvxpy), reformulate it by completing the square, solve the soft-Lasso ε equation (CasADi), and
simulate the recursion (newmain) with generated C.  See README.md for a tour.

The public API is imported lazily, so that ``symfall --help`` stays fast.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "solve_epsilon": "symfall.epsilon",
    "EpsilonSolution": "symfall.epsilon",
    "check_identities": "symfall.identities",
    "load_model": "symfall.model",
    "fit": "symfall.fit",
    "fit_series": "symfall.fit",
    "read_series": "symfall.series",
    "simulate": "symfall.simulate",
    "pattern_statistics": "symfall.patterns",
    "save_model": "symfall.model",
    "match_moments": "symfall.matching",
    "mixture_for_model": "symfall.matching",
    "run_report": "symfall.report",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'symfall' has no attribute {name!r}")
