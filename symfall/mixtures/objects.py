r"""The model file's ``mixture`` object of a superposition: v̄, σ_η², k² and ε (docs/paper.md §3).

:func:`mixture_object` is what ``symfall match`` writes into a model (through
:func:`symfall.mixtures.matching.mixture_for_model`): the superposition's components, its mean
and variance, k² (newmainresult) and the ε that makes the simulated variance the data's
(epsilonequation), for the paper's iid drive or a regime chain's.
"""

from __future__ import annotations

import math
from typing import Mapping

from .superposition import Superposition

__all__ = ["mixture_k2", "mixture_object"]


def mixture_k2(mix: Superposition, c: float, d: float) -> tuple[float, float, float]:
    """(v̄, σ_η², k²) of a superposition (docs/paper.md §3): its mean and variance, and
    k² = (σ_η² + 2 v̄ c (1 − d))/σ_η² (newmainresult) with the fit's c and d.

    Raises :class:`~symfall.errors.InadmissibleError` when k² is not > 0.
    """
    from .. import symbolic
    from ..errors import InadmissibleError

    vbar, sigma2 = float(mix.mean), float(mix.variance)
    k2 = float(symbolic.k2_expression(sigma2, vbar, c, d))
    if not (math.isfinite(k2) and k2 > 0):
        raise InadmissibleError(
            f"k² = (σ_η² + 2 v̄ c (1 − d))/σ_η² = {k2:.6g} is not > 0 for this mixture "
            f"(v̄ = {vbar:.6g}, σ_η² = {sigma2:.6g}, c = {c:.6g}, d = {d:.6g})"
        )
    return vbar, sigma2, k2


def mixture_object(mix: Superposition, source: str, omega2: float, lam: float, c: float | None,
                   d: float | None, discretisation: str = "paper", chain: Mapping | None = None,
                   epsilon: float | None = None) -> dict:
    """The model file's ``mixture`` object of a superposition (docs/model-file.md).

    docs/paper.md §3: v̄ and σ_η² are the superposition's mean and variance,
    k² = (σ_η² + 2 v̄ c (1 − d))/σ_η² with the fit's c and d, and ε solves (epsilonequation) for
    ``discretisation``; the admissible root with the smallest spectral radius is selected.

    ``chain`` (beyond the paper, docs/paper.md §7): ``{"kappa": κ, "estimator": …, …}`` makes the noise
    the two-state chain over the parts (:mod:`symfall.mixtures.chain`): the object gains
    ``"noise": "markov"`` and ``"chain"`` (κ, p, q for the mixture's weight, r the persistent share
    of σ_η², the other keys given), and ε solves the generalised equation γ(0) = σ_η² for κ and r
    (:func:`symfall.symbolic.epsilon.solve_epsilon`).  None: the paper's iid noise (no ``noise``
    key, the object as before).
    ``epsilon``: ε held (a likelihood model's; c, d unused): k² from the variance identity
    (:mod:`symfall.mixtures.held_epsilon`).
    Raises :class:`~symfall.errors.InadmissibleError` when k² ≤ 0 or no root is admissible.
    """
    from ..symbolic.epsilon import solve_epsilon
    from .chain import chain_parameters, persistent_share

    if epsilon is not None:
        from .held_epsilon import held_mixture_object

        return held_mixture_object(mix, source, omega2, lam, epsilon, discretisation, chain)
    vbar, sigma2, k2 = mixture_k2(mix, c, d)
    extra: dict = {}
    kappa = r = 0.0
    record: dict = {}
    if chain is not None and chain.get("kind") == "semi-markov":
        from .semi_markov import semi_markov_mixture

        solution, record, extra = semi_markov_mixture(mix, omega2, lam, k2, discretisation,
                                                      chain)
    else:
        if chain is not None:
            params = chain_parameters(mix.weight, chain.get("kappa"))
            kappa, r = params["kappa"], persistent_share(mix)
            extra = {"noise": "markov", "chain": {**dict(chain), **params, "r": r}}
        solution = solve_epsilon(omega2, lam, k2, discretisation, kappa=kappa, r=r)
    solution.require_admissible()
    return {
        **mix.to_dict(),
        "source": source,
        "mean": vbar,
        "variance": sigma2,
        "k2": k2,
        **extra,
        "epsilon": {**solution.to_dict(), **record},
    }
