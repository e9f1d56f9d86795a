"""The public API keeps its functions whatever was imported before."""

import subprocess
import sys


def test_simulate_and_fit_stay_callable_after_their_submodules_are_imported():
    code = (
        "import symfall.simulate, symfall.fit, symfall\n"
        "from symfall.simulate import simulate\n"
        "from symfall.fit import fit\n"
        "assert callable(symfall.simulate) and callable(symfall.fit)\n"
        "assert symfall.simulate.__call__ is not None\n"
        "import numpy as np\n"
        "from symfall.benchmark_data import benchmark_path\n"
        "m = symfall.fit(benchmark_path(), alpha=0.0, terms='paper')\n"
        "assert m.fit['coefficients'] == fit(benchmark_path(), alpha=0.0, terms='paper').fit['coefficients']\n"
        "from symfall.matching import mixture_for_model\n"
        "m = mixture_for_model(m, 'uniform')\n"
        "np.testing.assert_array_equal(symfall.simulate(m, steps=5, seed=1), simulate(m, steps=5, seed=1))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_lazy_names_resolve():
    import symfall

    for name in symfall.__all__:
        assert getattr(symfall, name) is not None
