r"""The regime-switching simulation checked against its own mixture (computed, never asserted).

The generalised ε equation (docs/paper.md §7) makes the stationary mean and variance of the
chain-driven recursion the mixture's v̄ and σ_η²; :func:`mixture_checks` scores the simulation of
:mod:`symfall.report.bursts` against them, one row each: |m̂ − v̄| ≤ z·SE(m̂) and
|γ̂(0) − σ_η²| ≤ z·SE(γ̂(0)), z = :data:`Z95` (two-sided 95 % of the normal law), the standard
errors the batch means' (:func:`symfall.report.bursts.batch_errors`).  These check the model's
construction, not its fit to the data: how well the models predict the data is the out-of-sample
validation's (:mod:`symfall.report.validation`).  Each row: ``target`` (words), ``required``
(the bound), ``value`` (the difference), ``met``, ``missed_by`` (past the bound; 0 when met),
``unit`` and ``detail``.
"""

from __future__ import annotations

from typing import Mapping

__all__ = ["Z95", "mixture_checks"]

#: The two-sided 95 % quantile of the normal law.
Z95 = 1.959963984540054


def _mc_row(what: str, value: float, expected: float, se: float, unit: str) -> dict:
    """A Monte Carlo check: |value − expected| ≤ Z95·se."""
    diff = value - expected
    bound = Z95 * se
    met = bool(abs(diff) <= bound)
    return {"target": f"{what} within Monte Carlo error of the mixture's",
            "required": f"abs(Δ) ≤ {Z95:.2f}·SE = {bound:.4g}", "value": diff, "unit": unit,
            "met": met, "missed_by": 0.0 if met else abs(diff) - bound,
            "detail": f"simulated {value:.6g}, mixture {expected:.6g}, SE {se:.3g}, "
                      f"z = {diff / se:.2f}" if se > 0 else f"simulated {value:.6g}"}


def mixture_checks(sim: Mapping, mixture: Mapping, mc: Mapping) -> list[dict]:
    """The two rows (module docstring): ``sim`` the regime-switching simulation's statistics,
    ``mixture`` its model's mixture (v̄ ``mean``, σ_η² ``variance``), ``mc`` its batch-means
    errors."""
    return [_mc_row("mean", sim["mean"], mixture["mean"], mc["se_mean"], "velocity"),
            _mc_row("variance", sim["variance"], mixture["variance"], mc["se_variance"],
                    "velocity²")]
