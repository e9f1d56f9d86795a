"""symfall: the soft-Lasso model of a ball falling in a non-Newtonian fluid.

A data-driven, symbolic, stochastic toolkit: learn a sparse quadric ADE from a velocity series
(cvxpy), reformulate it by completing the square, solve the soft-Lasso ε equation (CasADi), and
simulate the recursion (newmain) with generated C.  See README.md for a tour.

The package is laid out by the method's stages, each importing only from those before it:
:mod:`symfall.symbolic` → :mod:`symfall.series` → :mod:`symfall.model` → :mod:`symfall.learning`
→ :mod:`symfall.mixtures` → :mod:`symfall.simulation` → :mod:`symfall.patterns` →
:mod:`symfall.report`, :mod:`symfall.sweep` and :mod:`symfall.notebook` →
:mod:`symfall.commands` (the command line).

In a notebook::

    import symfall
    est = symfall.SoftLasso(terms="paper", alpha=0).fit(df, t="t", v="v", groups="drop")
    print(est.summary(ci=True))
    v = est.simulate(2000, seed=1)

The public API (``dir(symfall)``) is imported lazily, so that ``symfall --help`` stays fast.
The modules of the earlier flat layout (``symfall.epsilon``, ``symfall.ckernel``, …) stay
importable under their old names: each is the same module object as its new home (:data:`MOVED`).
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys

__version__ = "0.1.0"

_LAZY = {
    "SoftLasso": "symfall.notebook.estimator",
    "NotFittedError": "symfall.notebook.estimator",
    "SymfallError": "symfall.errors",
    "InadmissibleError": "symfall.errors",
    "solve_epsilon": "symfall.symbolic.epsilon",
    "EpsilonSolution": "symfall.symbolic.epsilon",
    "check_identities": "symfall.symbolic.identities",
    "read_series": "symfall.series.reading",
    "Series": "symfall.series.reading",
    "load_model": "symfall.model",
    "save_model": "symfall.model",
    "Model": "symfall.model",
    "fit": "symfall.learning.estimator",
    "fit_series": "symfall.learning.estimator",
    "estimate": "symfall.learning.estimator",
    "series_from_arrays": "symfall.series.reading",
    "series_from_data": "symfall.series.frames",
    "benchmark_path": "symfall.series.synthetic",
    "coefficient_intervals": "symfall.learning.bootstrap",
    "match_moments": "symfall.mixtures.matching",
    "mixture_for_model": "symfall.mixtures.matching",
    "simulate": "symfall.patterns.fused",
    "setup_from_model": "symfall.simulation.setup",
    "export_c": "symfall.simulation.export",
    "pattern_statistics": "symfall.patterns.statistics",
    "run_report": "symfall.report.pipeline",
}

#: Old module name (flat layout) → the module that holds that code now.  ``symfall.fit`` and
#: ``symfall.simulate`` are not here: they are the functions of the API.
MOVED = {
    "symfall.algebra": "symfall.symbolic.algebra",
    "symfall.derivations": "symfall.symbolic.derivations",
    "symfall.identities": "symfall.symbolic.identities",
    "symfall.epsilon": "symfall.symbolic.epsilon",
    "symfall.derivatives": "symfall.series.differences",
    "symfall.benchmark_data": "symfall.series.synthetic",
    "symfall.distributions": "symfall.mixtures.distributions",
    "symfall.matching": "symfall.mixtures.matching",
    "symfall.ckernel": "symfall.simulation.kernel",
    "symfall.codegen": "symfall.simulation.export",
    "symfall.baselines": "symfall.simulation.baselines",
    "symfall.bench": "symfall.simulation.bench",
    "symfall.figures": "symfall.report.figures",
}

__all__ = ["__version__", *_LAZY]


class _MovedModules:
    """Import an old module name as the very module object of its new home.

    A meta path finder and its loader by protocol: importing ``importlib.abc`` for the base
    classes would add 40 ms to every start, time in which a Ctrl-C is still Python's own.
    """

    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED:
            return importlib.machinery.ModuleSpec(fullname, self)
        return None

    def create_module(self, spec):
        module = importlib.import_module(MOVED[spec.name])
        self._spec = module.__spec__  # the import system overwrites __spec__ with the alias's
        return module

    def exec_module(self, module):  # executed already, under its new name
        module.__spec__ = self._spec


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.append(_MovedModules())


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    old = f"symfall.{name}"
    if old in MOVED:
        return importlib.import_module(old)
    raise AttributeError(f"module 'symfall' has no attribute {name!r}")


def __dir__():
    """The public API and the subpackages (not this module's own imports)."""
    own = {"annotations", "importlib", "sys"}
    return sorted((set(globals()) - own) | set(__all__))
