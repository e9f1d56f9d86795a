"""The public API: lazy top-level names, functions that stay functions, one simulate, no import
hook for the names of an earlier layout."""

import importlib
import subprocess
import sys

import pytest


def test_fit_and_simulate_are_functions_whatever_was_imported_before():
    code = (
        "import symfall, symfall.learning.estimator, symfall.simulation.setup\n"
        "import symfall.simulation.backends, symfall.patterns.fused\n"
        "assert callable(symfall.simulate) and callable(symfall.fit)\n"
        "assert type(symfall.fit).__name__ == type(symfall.simulate).__name__ == 'function'\n"
        "import numpy as np\n"
        "from symfall.series.synthetic import benchmark_path\n"
        "m = symfall.fit(benchmark_path(), replicates=0)\n"
        "assert m.fit['coefficients'] == symfall.SoftLasso(replicates=0).fit(\n"
        "    benchmark_path()).model_.fit['coefficients']\n"
        "m = symfall.mixture_for_model(m, 'uniform')\n"
        "assert symfall.simulate is symfall.patterns.fused.simulate\n"
        "np.testing.assert_array_equal(symfall.simulate(m, steps=5, seed=1), symfall.simulation\n"
        "                              .backends.simulate_velocities(m, steps=5, seed=1))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_lazy_names_resolve_and_are_listed():
    import symfall

    for name in symfall.__all__:
        assert getattr(symfall, name) is not None
    assert {"fit", "simulate", "read_series", "Model", "SoftLasso", "load_model",
            "save_model"} <= set(dir(symfall))


def test_fit_takes_arrays_and_a_path_alike():
    """symfall.fit(t, v) and symfall.fit(v, dt=…) fit what the file of the same numbers gives."""
    import numpy as np

    import symfall
    from symfall.series.synthetic import benchmark_path, load_benchmark

    t, v = load_benchmark()
    t, v = t[:3000], v[:3000]
    a = symfall.fit(t, v, alpha=0.0, terms="paper")
    b = symfall.fit(v, dt=float(np.median(np.diff(t))), alpha=0.0, terms="paper")
    assert a.fit["coefficients"] == b.fit["coefficients"]
    assert a.data["path"] is None and symfall.fit(benchmark_path(), alpha=0.0,
                                                  terms="paper").data["path"]


def test_one_public_simulate():
    """symfall.simulate is the one: the simulation stage exports none of its own."""
    import symfall
    import symfall.simulation
    import symfall.simulation.setup

    assert symfall.simulate.__module__ == "symfall.patterns.fused"
    for module in (symfall.simulation, symfall.simulation.setup):
        assert not hasattr(module, "simulate"), module.__name__


@pytest.mark.parametrize("old", ["symfall.epsilon", "symfall.ckernel", "symfall.matching",
                                 "symfall.distributions", "symfall.codegen", "symfall.figures",
                                 "symfall.benchmark_data", "symfall.mixtures.distributions"])
def test_no_import_hook_serves_an_earlier_layouts_names(old):
    import symfall

    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(old)
    assert not hasattr(symfall, "MOVED") and not hasattr(symfall, old.rsplit(".", 1)[1])
    assert not any(type(f).__module__.startswith("symfall") for f in sys.meta_path)
