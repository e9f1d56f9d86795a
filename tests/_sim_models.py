"""Model dicts with a mixture for the simulator's tests (test helper, not a test module).

The fit is plausible, not measured: β9 = 1 and ω² = 0.05, c = 1, d = 0.9 give the coefficients
through the inverse of (new-model1); λ = 0.1.  The mixtures are the paper's Example 2
moment-matched components with w = 0.9683; their mean and variance come from
symfall.mixtures.superposition, k² from symfall.symbolic.k2_expression and ε from
symfall.symbolic.epsilon.
"""

from __future__ import annotations

import copy

from symfall import symbolic as sym
from symfall.mixtures.superposition import superposition_from_dict
from symfall.symbolic.epsilon import solve_epsilon

OMEGA2, LAM, C, D = 0.05, 0.1, 1.0, 0.9
WEIGHT = 0.9683

#: Example 2 of the paper (NOTES.md §5).
EXAMPLE2 = {
    "uniform": [{"a": 0.5470, "b": 3.5392}, {"a": 5.4610, "b": 8.5577}],
    "wigner": [{"a": 0.3155, "b": 3.7706}, {"a": 5.2216, "b": 8.7973}],
    "triangular": [{"a": 0.6740, "mode": 0.9752, "b": 4.4800},
                   {"a": 5.1118, "mode": 6.5112, "b": 9.4053}],
}


def coefficients() -> dict[str, float]:
    beta9 = 1.0
    beta6 = 2 * beta9 * OMEGA2
    beta3 = C * beta6
    beta1 = (1 - D) * beta3 * beta6 / (2 * beta9)
    coefs = {name: 0.0 for name in sym.TERM_NAMES}
    coefs.update({"ddv^2": beta9, "v*ddv": beta6, "ddv": -beta3, "v": -beta1})
    return coefs


def make_model(family: str = "uniform", discretisation: str = "paper",
               omega2: float = OMEGA2, lam: float = LAM) -> dict:
    """A complete symfall.model/1 dict with a moment-matched mixture and its ε."""
    mixture = {"family": family, "source": "moment-matched", "weight": WEIGHT,
               "components": copy.deepcopy(EXAMPLE2[family])}
    sp = superposition_from_dict(mixture)
    mean, var = float(sp.mean), float(sp.variance)
    k2 = float(sym.k2_expression(var, mean, C, D))
    sol = solve_epsilon(omega2, lam, k2, discretisation)
    mixture.update(mean=mean, variance=var, k2=k2, epsilon=sol.to_dict())
    return {
        "schema": "symfall.model/1", "symfall_version": "0.1.0",
        "data": {"path": "synthetic.csv", "sha256": "0" * 64, "n": 1000, "dt": 0.01,
                 "units": {"time": "s", "velocity": "cm/s"}, "resampled": False, "sign": "keep",
                 "groups": [], "smooth": None},
        "fit": {"alpha": 0.01, "alpha_rule": None, "normalization": "beta9=1",
                "terms": list(sym.TERM_NAMES), "support": ["v", "ddv", "v*ddv", "ddv^2"],
                "coefficients": coefficients(), "residual": 0.0, "standardize": False,
                "debias": False, "path": None},
        "params": {"vbar": mean, "sigma2": var, "lam": lam, "omega2": omega2, "c": C, "d": D,
                   "k2": k2},
        "parts": {"threshold": 4.5, "weight": WEIGHT, "m1": 2.0431, "var1": 0.7461,
                  "m2": 7.0094, "var2": 0.7991, "range1": [0.5, 4.4], "range2": [5.0, 9.5]},
        "diagnostics": {"stationary": True},
        "admissible": True, "reason": None, "discretisation": discretisation,
        "mixture": mixture,
    }


#: A non-geometric dwell law of each part (steps), for the semi-Markov chain's tests: bursts of
#: 10 to 30 steps (a triangular pmf peaked at 20) with a 5 % geometric tail from 31 on, gaps
#: uniform on 100 … 299 steps (70 %) with a geometric tail from 300 on (mean excess 199 steps).
BURSTS = {"pmf": [0.0] * 9 + [(11 - abs(d - 20)) / 121 * 0.95 for d in range(10, 31)],
          "tail_ratio": 0.8}
GAPS = {"pmf": [0.0] * 99 + [0.7 / 200] * 200, "tail_ratio": 199 / 200}


def semi_markov_model(family: str = "uniform", discretisation: str = "paper",
                      gaps: dict | None = None, bursts: dict | None = None) -> dict:
    """make_model's model with the semi-Markov chain's noise (``gaps``, ``bursts`` the two dwell
    laws, default GAPS and BURSTS), its weight the chain's stationary share, and the drive's ε."""
    from symfall.mixtures.objects import mixture_object
    from symfall.mixtures.semi_markov import stationary_share

    gaps, bursts = copy.deepcopy(gaps or GAPS), copy.deepcopy(bursts or BURSTS)
    m = make_model(family, discretisation)
    sp = superposition_from_dict({**m["mixture"], "weight": stationary_share(gaps, bursts)})
    m["mixture"] = mixture_object(sp, "moment-matched", OMEGA2, LAM, C, D, discretisation,
                                  {"kind": "semi-markov", "estimator": "given", "gaps": gaps,
                                   "bursts": bursts})
    return m


def assert_backends_agree(model, steps: int) -> None:
    """The python, casadi and c backends give the same trajectories bit for bit: M = 5 (four in
    the C loop's interleaved lanes, one alone), a burn-in, fixed and random initial values."""
    import numpy as np

    import symfall

    for random_init in (False, True):
        runs = [symfall.simulate(model, steps, seed=11, backend=b, trajectories=5, burn_in=9,
                                 random_init=random_init) for b in ("python", "casadi", "c")]
        assert np.array_equal(runs[0], runs[1])
        assert np.array_equal(runs[0], runs[2])


def assert_fused_statistics_match(model) -> None:
    """The statistics fused into the simulation (``stats=True``) are those of the trajectories
    the same seed gives (two of 50 000 steps): mean, variance and acf to rounding, excursions
    exactly."""
    import numpy as np
    import pytest

    import symfall
    from symfall.patterns.statistics import pattern_statistics

    fused = symfall.simulate(model, 50_000, seed=8, trajectories=2, stats=True)
    x = symfall.simulate(model, 50_000, seed=8, trajectories=2)
    ref = pattern_statistics(x, threshold=fused.threshold)
    assert fused.mean == pytest.approx(ref.mean, rel=1e-12)
    assert fused.variance == pytest.approx(ref.variance, rel=1e-12)
    assert np.allclose(fused.acf, ref.acf, rtol=0, atol=1e-12)
    assert fused.excursions == ref.excursions
