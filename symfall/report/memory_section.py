r"""The report's memory numbers: correlation times and the initial-value test (Figure 10).

For each superposition's simulation, :func:`correlation_time` gives the integrated
autocorrelation time τ = 1 + 2 Σ_{k≥1} ρ_k both estimated from the simulated runs (Sokal's
automatic window) and exact, from the recursion's AR(2) coefficients (φ1, φ2)
(:mod:`symfall.patterns.memory`, docs/paper.md §3).

:func:`initial_value_comparison` tests whether the statistics depend on the initial values:
``runs_per_start`` runs from each of nine starts v0 = v1 spread over the mixture's support (its
quantiles at 0, 1/8, …, 1, the support's ends included), with no burn-in, against as many runs
from the stationary law (v0, v1 drawn from the mixture, then ceil(20/(1 − ρ)) burn-in steps
dropped, ρ^burn-in ≤ e⁻²⁰), all 2L steps long with L = ceil(5/(1 − ρ)) the transient (ρ the
spectral radius).  The windows compared are the first L steps and the next L (after the
transient); the streams are the report's ``initial_values`` (:data:`symfall.report.settings.STREAMS`).
A recursion whose memory is longer than :data:`MAX_TRANSIENT_STEPS` (ρ within 5·10⁻⁵ of 1: a
near unit root, as a fit to data that drift gives) is not tested: the record says so and why.
Time in steps, velocities in the data's unit.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .settings import stream
from ..patterns.memory import (ar2_integrated_time, ar2_start_response, envelope_window,
                               initial_value_test, sokal_integrated_time,
                               transient_length)

__all__ = ["MAX_TRANSIENT_STEPS", "START_QUANTILES", "RUNS_PER_START", "correlation_time",
           "initial_value_comparison", "mixture_starts"]

#: Quantiles of the mixture at which the started runs begin (v0 = v1), the support's ends included.
START_QUANTILES = tuple(j / 8 for j in range(9))
#: Runs from each start (the stationary group has as many runs as the started one).
RUNS_PER_START = 32
#: The longest transient L the initial-value test runs: its 2·9·32 runs of 2L steps are then
#: 1.2·10⁸ samples (0.9 GiB, a few seconds); a longer memory is reported untested.
MAX_TRANSIENT_STEPS = 100_000


def correlation_time(traj, model: Any) -> dict:
    """τ of a superposition's runs: ``{"estimate": Sokal's dict, "exact", "spectral_radius",
    "phi1", "phi2"}`` (steps; the exact τ from the model's recursion)."""
    from ..simulation.setup import setup_from_model

    setup = setup_from_model(model)
    phi1, phi2 = setup.coefficients[:2]
    window = envelope_window(setup.spectral_radius)  # the recursion's acf may oscillate
    return {"estimate": sokal_integrated_time(traj, min_window=window),
            "exact": ar2_integrated_time(phi1, phi2),
            "spectral_radius": setup.spectral_radius, "phi1": phi1, "phi2": phi2}


def mixture_starts(model: Any, quantiles: Sequence[float] = START_QUANTILES) -> list[float]:
    """The mixture's quantiles (velocity units); 0 and 1 are the ends of the union of supports."""
    from ..mixtures.superposition import superposition_from_dict

    sp = superposition_from_dict(model.mixture if hasattr(model, "mixture") else model["mixture"])
    lo = min(sp.first.a, sp.second.a)
    hi = max(sp.first.b, sp.second.b)
    return [lo if q <= 0 else hi if q >= 1 else float(sp.quantile(q)) for q in quantiles]


def initial_value_comparison(model: Any, seed: int, index: tuple[int, ...],
                             starts: Sequence[float] | None = None,
                             runs_per_start: int = RUNS_PER_START,
                             horizon: int | None = None) -> dict:
    """The initial-value test of one model (module docstring).

    ``starts`` default :func:`mixture_starts`; ``horizon`` the window length L (default
    ceil(5/(1 − ρ))).  Streams: the report's ``initial_values`` of ``index`` (superposition
    i's: ``(i,)``); start j's runs ``(*index, j)``, the stationary runs ``(*index, number of
    starts)`` (:func:`symfall.report.settings.stream`).  Returns ``{"spectral_radius", "transient_steps"
    (L), "starts", "runs_per_start", "stationary_runs", "stationary_burn_in", "first" (steps
    0 … L−1), "after" (steps L … 2L−1)}``, each window as
    :func:`symfall.patterns.memory.initial_value_test` gives it, with ``exact_shift`` (the
    starts' exact effect on the started group's mean window mean, from the recursion's
    deterministic response :func:`~symfall.patterns.memory.ar2_start_response`) and
    ``expected_z_mean`` (that shift over ``se_difference``: the z_mean the starts should give).
    """
    from ..patterns.fused import simulate
    from ..simulation.setup import setup_from_model

    setup = setup_from_model(model)
    rho = setup.spectral_radius
    length = int(horizon) if horizon is not None else transient_length(rho)
    if length > MAX_TRANSIENT_STEPS:
        return {"spectral_radius": rho, "transient_steps": length,
                "skipped": (f"not run: the recursion's memory, L = ceil(5/(1 − ρ)) = {length:.3g} "
                            f"steps (ρ = {rho:.12g}), is longer than the {MAX_TRANSIENT_STEPS} "
                            "steps the test runs; such a model is all but a unit root")}
    starts = [float(x) for x in (mixture_starts(model) if starts is None else starts)]
    started = np.vstack([
        simulate(model, steps=2 * length, trajectories=runs_per_start, v0=x, v1=x,
                 seed=stream(seed, "initial_values", *index, j))
        for j, x in enumerate(starts)])
    burn = transient_length(rho, 20.0)
    stationary = simulate(model, steps=2 * length, trajectories=started.shape[0],
                          random_init=True, burn_in=burn,
                          seed=stream(seed, "initial_values", *index, len(starts)))
    first, after = initial_value_test(started, stationary, setup.vbar,
                                      [(0, length), (length, 2 * length)])
    phi1, phi2 = setup.coefficients[:2]
    response = np.mean([ar2_start_response(phi1, phi2, x - setup.vbar, 2 * length)
                        for x in starts], axis=0)
    for window in (first, after):
        lo, hi = window["steps"]
        window["exact_shift"] = float(response[lo:hi].mean())
        window["expected_z_mean"] = (window["exact_shift"] / window["se_difference"]
                                     if window["se_difference"] > 0 else None)
    return {"spectral_radius": rho, "transient_steps": length, "starts": starts,
            "runs_per_start": int(runs_per_start), "stationary_runs": int(started.shape[0]),
            "stationary_burn_in": burn, "first": first, "after": after}
