"""The public API: lazy top-level names, functions that stay functions, old module names."""

import subprocess
import sys


def test_fit_and_simulate_are_functions_whatever_was_imported_before():
    code = (
        "import symfall, symfall.learning.estimator, symfall.simulation.setup\n"
        "import symfall.epsilon, symfall.ckernel\n"
        "assert callable(symfall.simulate) and callable(symfall.fit)\n"
        "assert type(symfall.fit).__name__ == type(symfall.simulate).__name__ == 'function'\n"
        "import numpy as np\n"
        "from symfall.series.synthetic import benchmark_path\n"
        "m = symfall.fit(benchmark_path(), replicates=0)\n"
        "assert m.fit['coefficients'] == symfall.SoftLasso(replicates=0).fit(\n"
        "    benchmark_path()).model_.fit['coefficients']\n"
        "m = symfall.mixture_for_model(m, 'uniform')\n"
        "np.testing.assert_array_equal(symfall.simulate(m, steps=5, seed=1),\n"
        "                              symfall.simulation.setup.simulate(m, steps=5, seed=1))\n"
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


def test_old_module_names_are_the_new_modules():
    """Users' `from symfall.epsilon import …` keeps working: the same module object."""
    import importlib

    import symfall

    for old, new in symfall.MOVED.items():
        assert importlib.import_module(old) is importlib.import_module(new), old
        assert getattr(symfall, old.split(".", 1)[1]) is importlib.import_module(new)
    from symfall.epsilon import solve_epsilon
    from symfall.symbolic.epsilon import solve_epsilon as same

    assert solve_epsilon is same
    from symfall import symbolic as sym
    from symfall.symbolic import expressions

    assert sym.TERM_NAMES is expressions.TERM_NAMES and sym.recursion_step is \
        expressions.recursion_step
