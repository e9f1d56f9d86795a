r"""The mixture of a model whose ε its likelihood fixed: ε held, k² from the variance identity.

A model fitted by the recursion's likelihood (:mod:`symfall.learning.estimators`) has ε and
ω² from the motion's dynamics; what a mixture (the drive's distribution) adds is the drive's
law.  So ε is held and k² is the one that makes the variance identity hold for this drive:
γ(0) = σ_η² (the paper's ε equation read for k², :func:`symfall.symbolic.epsilon.k2_for_epsilon`;
for the semi-Markov drive γ(0)/σ_η² = 1 with the drive's autocorrelation, affine in k²).  The
simulated variance is then the mixture's σ_η², the recursion's law the likelihood's.  The ε
equation with that k² has ε among its roots: it is the selected one
(:func:`symfall.symbolic.epsilon.with_selected`), whatever the smallest-spectral-radius rule
would pick, and the record says ``"source": "likelihood"``.
"""

from __future__ import annotations

from typing import Mapping

__all__ = ["held_epsilon_solution", "held_mixture_object"]


def _semi_markov(mix, omega2: float, lam: float, eps: float, disc: str, chain: Mapping):
    from ..symbolic.semi_markov_epsilon import FIRST_LAGS, variance_ratio
    from .semi_markov import chain_tables, drive_autocorrelation, semi_markov_mixture

    tables = chain_tables(chain.get("gaps"), chain.get("bursts"))
    rho = drive_autocorrelation(tables, mix)
    lags = FIRST_LAGS
    k2 = 0.0
    for _ in range(12):  # the drive's autocorrelation summed far enough: k² stops moving
        ratio = float(variance_ratio(eps, omega2, lam, 1.0, disc, rho(lags))[0])
        new = 1.0 / ratio
        if abs(new - k2) <= 1e-13 * new:
            break
        k2, lags = new, 2 * lags
    k2 = new
    solution, record, extra = semi_markov_mixture(mix, omega2, lam, k2, disc, chain)
    return k2, solution, record, extra


def held_epsilon_solution(mix, omega2: float, lam: float, eps: float, disc: str,
                          chain: Mapping | None) -> tuple:
    """(k², ε's solution with ``eps`` selected, its record, the mixture's ``noise``/``chain``
    keys) of the superposition ``mix`` with ε held (module docstring); ``chain`` as for
    :func:`symfall.mixtures.objects.mixture_object`."""
    from ..symbolic.epsilon import k2_for_epsilon, solve_epsilon, with_selected
    from .chain import chain_parameters, persistent_share

    if chain is not None and chain.get("kind") == "semi-markov":
        k2, solution, record, extra = _semi_markov(mix, omega2, lam, eps, disc, chain)
    else:
        kappa = r = 0.0
        extra: dict = {}
        record: dict = {}
        if chain is not None:
            params = chain_parameters(mix.weight, chain.get("kappa"))
            kappa, r = params["kappa"], persistent_share(mix)
            extra = {"noise": "markov", "chain": {**dict(chain), **params, "r": r}}
        k2 = k2_for_epsilon(eps, omega2, lam, disc, kappa=kappa, r=r)
        solution = solve_epsilon(omega2, lam, k2, disc, kappa=kappa, r=r)
    return k2, with_selected(solution, eps), {**record, "source": "likelihood"}, extra


def held_mixture_object(mix, source: str, omega2: float, lam: float, eps: float, disc: str,
                        chain: Mapping | None) -> dict:
    """The model file's ``mixture`` object of ``mix`` with ε held (as
    :func:`symfall.mixtures.objects.mixture_object` writes it otherwise)."""
    k2, solution, record, extra = held_epsilon_solution(mix, omega2, lam, eps, disc, chain)
    return {**mix.to_dict(), "source": source, "mean": float(mix.mean),
            "variance": float(mix.variance), "k2": k2, **extra,
            "epsilon": {**solution.to_dict(), **record}}
