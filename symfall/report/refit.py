r"""Self-consistency: simulate a fitted model, observe it as the data were, refit, and count.

:func:`refit_check` simulates the model's recursion (newmain) under its mixture (iid or the
regime-switching drive) ``runs`` times, reads each simulation the way the model's data were read
(its measurement model: white noise of the model's level on the velocities, or on positions
integrated from the simulated velocity and differenced as a tracker's), fits it with both
estimators (:mod:`symfall.learning.estimators`: the recursion's likelihood, the default model,
and the paper's estimator) and counts, for each parameter, the runs whose 95 % interval holds
the value the simulation used: ε, ω², k², λ and the noise level from the model and its mixture,
c and d from the model (the paper's estimator only: the recursion does not identify them).
docs/paper.md §8–9 derives why the paper's estimator cannot be consistent for its own recursion
(its λ is the output's statistic, and c, d enter the recursion only through k²) while the
likelihood, whose λ is the recursion's own, is.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError

__all__ = ["REFIT_PARAMETERS", "refit_check", "refit_lines"]

#: The parameters compared, in order.
REFIT_PARAMETERS: tuple[str, ...] = ("epsilon", "omega2", "k2", "lam", "c", "d", "noise_sigma")
#: What each estimator identifies of them.
IDENTIFIED = {"likelihood": ("epsilon", "omega2", "k2", "lam", "noise_sigma"),
              "paper": ("epsilon", "omega2", "k2", "lam", "c", "d")}


def _with_mixture(model, noise: str, family: str, kappa: float | None = None):
    """The model with a mixture of the requested noise (its own when it has that one and no
    other κ is asked for)."""
    from ..mixtures.matching import mixture_for_model

    mix = model.mixture
    if mix is not None and mix.get("noise", "iid") == noise and kappa is None:
        return model
    fam = (mix or {}).get("family", family)
    return mixture_for_model(model, fam, noise=noise, kappa=kappa, where="the model")


def _noise_of(model) -> tuple[str, float]:
    """(measurement, σ) of the model's tracking noise: the likelihood's where it has one."""
    tn = model.extra.get("tracking_noise") or {}
    lik = tn.get("likelihood") if isinstance(tn.get("likelihood"), dict) else None
    src = lik or tn
    return str(src.get("observed") or "velocity"), float(src.get("sigma") or 0.0)


def _truth(model) -> dict:
    """The values the simulation runs with (None where the model has none)."""
    p, mix = model.params, model.mixture
    return {"epsilon": float(mix["epsilon"]["selected"]), "omega2": p["omega2"],
            "k2": float(mix["k2"]), "lam": p["lam"], "c": p.get("c"), "d": p.get("d"),
            "noise_sigma": _noise_of(model)[1]}


def _observe(model, v: np.ndarray, seed: int, run: int, dt: float):
    """The series a simulation's velocities ``v`` give when read as the model's data were
    (:func:`symfall.simulation.observation.observe`), and how to read it."""
    from ..series.arrays import series_from_arrays
    from ..simulation.observation import observe

    measurement, sigma = _noise_of(model)
    unit = (model.data.get("units") or {}).get("velocity", "unknown")
    y = observe(v, measurement, sigma, dt, seed, run)
    series = series_from_arrays(np.arange(y.size) * dt, y, sign="keep", velocity_unit=unit)
    return series, ("positions" if measurement == "position" else "measured")


def _rows(series, velocity_from: str, seed: int) -> dict:
    """Each estimator's estimates and 95 % intervals of the parameters on ``series``."""
    import warnings

    from ..learning.estimator import estimate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = estimate(series, seed=seed, chain="none", velocity_from=velocity_from)
    est = fit.model.extra["estimators"]
    lik, paper = est["likelihood"], est["paper"]
    rows = {"paper": {"estimate": {k: paper["params"].get(k) for k in IDENTIFIED["paper"]},
                      "interval": {k: (paper.get("intervals") or {}).get(k)
                                   for k in IDENTIFIED["paper"]}}}
    if not lik.get("error"):
        rows["likelihood"] = {"estimate": {k: lik["values"].get(k)
                                           for k in IDENTIFIED["likelihood"]},
                              "interval": {k: lik["intervals"].get(k)
                                           for k in IDENTIFIED["likelihood"]},
                              "at_boundary": lik["at_boundary"]}
    return rows


def refit_check(model, *, steps: int | None = None, seed: int = 0, noise: str = "iid",
                family: str = "uniform", kappa: float | None = None, runs: int = 1) -> dict:
    """Simulate ``model`` ``runs`` times (``steps`` samples each, default the data's;
    ``noise`` ``"iid"`` or ``"markov"``, with the fit's κ or ``kappa``; the model's mixture,
    else ``family`` moment-matched), observe, refit both ways and count (module docstring):
    ``{"truth", "runs", "coverage", "last", ...}``."""
    from ..patterns.fused import simulate

    if noise not in ("iid", "markov"):
        raise SymfallError(f"--drive takes iid or markov, got {noise!r}")
    model = _with_mixture(model, noise, family, kappa)
    n = int(steps if steps is not None else model.data.get("n") or 40_000)
    if n < 1000:
        raise SymfallError(f"the refit needs at least 1000 steps, got {n}")
    seed = _integer(seed)
    dt = float(model.data["dt"])
    truth = _truth(model)
    counts: dict = {}
    last = None
    for run in range(int(runs)):
        v = np.asarray(simulate(model, steps=n, seed=seed + run, burn_in=2000)).ravel()
        series, read_as = _observe(model, v, seed, run, dt)
        last = _rows(series, read_as, seed + run)
        for which, row in last.items():
            for k, iv in row["interval"].items():
                slot = counts.setdefault(which, {}).setdefault(k, [0, 0])
                ok = _covers(iv, truth[k])
                if ok is not None:
                    slot[0] += ok
                    slot[1] += 1
    coverage = {which: {k: {"covered": c, "runs": r} for k, (c, r) in ks.items()}
                for which, ks in counts.items()}
    recovered = {which: {k: _covers(row["interval"].get(k), truth[k])
                         for k in row["interval"]} for which, row in last.items()}
    return {"truth": truth, **last, "recovered": recovered, "coverage": coverage, "runs": runs,
            "steps": n, "seed": seed, "noise": noise, "family": model.mixture.get("family"),
            "read_as": read_as, "not_identified_by_the_recursion": ["c", "d"]}


def _integer(seed) -> int:
    """The refit's own seed as an integer: itself, or the first draw of a SeedSequence."""
    if isinstance(seed, np.random.SeedSequence):
        return int(seed.generate_state(1)[0])
    return int(seed)


def _covers(interval, value) -> bool | None:
    if not interval or interval[0] is None or value is None:
        return None
    hi = math.inf if interval[1] is None else interval[1]
    return bool(interval[0] <= value <= hi)


def refit_lines(result: dict) -> list[str]:
    """The table ``symfall check --refit`` prints: per parameter and estimator, the runs whose
    95 % interval holds the simulation's value."""
    cov = result["coverage"]
    head = f"{'parameter':<12}{'true':>12}  {'recursion likelihood (default)':<32}{'paper estimator':<32}"
    lines = [f"refit of {result['runs']} simulations of {result['steps']} steps "
             f"({result['noise']} noise, {result['family']} mixture, read as "
             f"{result['read_as']} with the model's noise, seeds {result['seed']}..): the runs "
             "whose 95 % interval holds the true value", head, "-" * len(head)]

    def cell(which, k):
        if k not in IDENTIFIED[which]:
            return "not identified"
        c = (cov.get(which) or {}).get(k)
        if not c or not c["runs"]:
            return "-"
        return f"{c['covered']} of {c['runs']} ({100 * c['covered'] / c['runs']:.0f} %)"

    for k in REFIT_PARAMETERS:
        true = result["truth"].get(k)
        shown = "-" if true is None else f"{true:.5g}"
        lines.append(f"{k:<12}{shown:>12}  {cell('likelihood', k):<32}{cell('paper', k):<32}")
    return lines


def refit_passes(result: dict, share: float = 0.85) -> bool:
    """Whether the default estimator (the likelihood) covers each parameter it identifies in
    at least ``share`` of the runs, within the binomial 1 % tolerance of that many runs."""
    from scipy.stats import binom

    cov = result["coverage"].get("likelihood") or {}
    for k in IDENTIFIED["likelihood"]:
        c = cov.get(k)
        if not c or not c["runs"]:
            return False
        if c["covered"] < binom.ppf(0.01, c["runs"], share):
            return False
    return True


__all__ += ["refit_passes", "IDENTIFIED"]
