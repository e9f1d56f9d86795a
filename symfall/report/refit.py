r"""Self-consistency: simulate a fitted model, refit the simulation, and see what comes back.

:func:`refit_check` simulates the model's recursion (newmain) under its mixture (iid or the
regime-switching drive), fits the simulated velocity with the default method
(:class:`~symfall.learning.options.FitOptions`: the paper's estimator with the tracking-noise
correction) and with the recursion's own likelihood (:mod:`symfall.learning.recursion`, λ held
at the model's), and compares each with the parameters the simulation used: ω², λ, c, d from the
model, ε and k² from its mixture, the AR coefficients (φ1, φ2) they give.  A parameter is
recovered when its 95 % interval holds the true value.  docs/paper.md §8 derives why the paper's
estimator cannot be consistent for its own recursion (the recursion's λ is not the data's, and
c, d enter it only through k²); the recursion's likelihood recovers what the recursion
identifies (ε, ω² given λ, k², φ1, φ2).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError

__all__ = ["REFIT_PARAMETERS", "refit_check", "refit_lines"]

#: The parameters compared, in order.
REFIT_PARAMETERS: tuple[str, ...] = ("omega2", "c", "d", "k2", "lam", "epsilon", "phi1", "phi2")


def _with_mixture(model, noise: str, family: str, kappa: float | None = None):
    """The model with a mixture of the requested noise (its own when it has that one and no
    other κ is asked for)."""
    from ..mixtures.matching import mixture_for_model

    mix = model.mixture
    if mix is not None and mix.get("noise", "iid") == noise and kappa is None:
        return model
    fam = (mix or {}).get("family", family)
    return mixture_for_model(model, fam, noise=noise, kappa=kappa, where="the model")


def _truth(model) -> dict:
    """The parameters the simulation runs with, and its AR coefficients (derived step)."""
    from ..symbolic.expressions import ar2_coefficients_function

    p, mix = model.params, model.mixture
    eps, k2 = float(mix["epsilon"]["selected"]), float(mix["k2"])
    phi1, phi2, _, _ = (float(x) for x in ar2_coefficients_function(model.discretisation)(
        eps, p["omega2"], p["lam"], mix["mean"], math.sqrt(k2)))
    return {"omega2": p["omega2"], "c": p["c"], "d": p["d"], "k2": k2, "lam": p["lam"],
            "epsilon": eps, "phi1": phi1, "phi2": phi2}


def _paper_row(fit_model) -> dict:
    """The default fit's estimates and 95 % intervals (and its AR coefficients)."""
    from ..symbolic.expressions import ar2_coefficients_function

    p, iv = fit_model.params, fit_model.extra.get("intervals") or {}
    est = {k: p.get(k) for k in ("omega2", "c", "d", "k2", "lam", "epsilon")}
    inter = {k: iv.get(k) for k in est}
    if all(est[k] is not None for k in ("omega2", "lam", "epsilon", "k2")):
        phi = ar2_coefficients_function(fit_model.discretisation)(
            est["epsilon"], est["omega2"], est["lam"], p["vbar"], math.sqrt(est["k2"]))
        est["phi1"], est["phi2"] = float(phi[0]), float(phi[1])
    return {"estimate": est, "interval": inter}


def _recursion_row(series, model, noise: str) -> dict:
    from ..learning.recursion import fit_recursion
    from ..series.noise import noise_model

    chain = (model.mixture or {}).get("chain") or {}
    kr = {"kappa": float(chain.get("kappa", 0.0)), "r": float(chain.get("r", 0.0))}
    rec = fit_recursion(series, noise_model(series, "auto"), lam=model.params["lam"],
                        drive=noise, discretisation=model.discretisation, **kr)
    est = {k: rec.params.get(k) for k in REFIT_PARAMETERS if k in rec.params and k != "lam"}
    return {"estimate": est, "interval": {k: list(rec.intervals[k]) for k in est
                                          if k in rec.intervals}, "fit": rec.to_dict()}


def refit_check(model, *, steps: int | None = None, seed: int = 0, noise: str = "iid",
                family: str = "uniform", kappa: float | None = None) -> dict:
    """Simulate ``model`` (``steps`` samples, default the data's; ``noise`` ``"iid"`` or
    ``"markov"``, with the fit's κ or ``kappa``; the model's mixture, else ``family``
    moment-matched), refit it both ways and compare (module docstring):
    ``{"truth", "paper", "recursion", "recovered", ...}``."""
    import warnings

    from ..learning.estimator import estimate
    from ..patterns.fused import simulate
    from ..series.arrays import series_from_arrays

    if noise not in ("iid", "markov"):
        raise SymfallError(f"--noise takes iid or markov, got {noise!r}")
    model = _with_mixture(model, noise, family, kappa)
    n = int(steps if steps is not None else model.data.get("n") or 40_000)
    if n < 1000:
        raise SymfallError(f"the refit needs at least 1000 steps, got {n}")
    dt = float(model.data["dt"])
    v = np.asarray(simulate(model, steps=n, seed=seed, burn_in=2000))
    series = series_from_arrays(np.arange(n) * dt, v, sign="keep",
                                velocity_unit=(model.data.get("units") or {}).get("velocity",
                                                                                  "unknown"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paper = _paper_row(estimate(series, seed=_integer(seed)).model)
    rows = {"paper": paper, "recursion": _recursion_row(series, model, noise)}
    truth = _truth(model)
    recovered = {which: {k: _covers(rows[which]["interval"].get(k), truth[k])
                         for k in REFIT_PARAMETERS if k in rows[which]["estimate"]}
                 for which in rows}
    return {"truth": truth, **rows, "recovered": recovered, "steps": n, "seed": _integer(seed),
            "noise": noise, "family": model.mixture.get("family"),
            "not_identified_by_the_recursion": ["c", "d"]}


def _integer(seed) -> int:
    """The refit's own seed as an integer: itself, or the first draw of a SeedSequence."""
    if isinstance(seed, np.random.SeedSequence):
        return int(seed.generate_state(1)[0])
    return int(seed)


def _covers(interval, value) -> bool | None:
    if not interval or interval[0] is None or value is None:
        return None
    return bool(interval[0] <= value <= interval[1])


def refit_lines(result: dict) -> list[str]:
    """The table ``symfall check --refit`` prints."""
    def cell(which, k):
        e = result[which]["estimate"].get(k)
        iv = result[which]["interval"].get(k)
        if e is None:
            return "-"
        ok = result["recovered"][which].get(k)
        mark = {True: "yes", False: "NO", None: "?"}[ok]
        span = f" [{iv[0]:.4g}, {iv[1]:.4g}]" if iv else ""
        return f"{e:.5g}{span} {mark}"

    head = f"{'parameter':<10}{'true':>12}  {'paper estimator (default)':<40}{'recursion likelihood':<40}"
    lines = [f"refit of {result['steps']} simulated steps ({result['noise']} noise, "
             f"{result['family']} mixture, seed {result['seed']}): estimate [95% interval] "
             "recovered?", head, "-" * len(head)]
    for k in REFIT_PARAMETERS:
        rec = ("not identified (enters only via k2)" if k in
               result["not_identified_by_the_recursion"] else
               "held at the model's (the data's statistic)" if k == "lam" else cell("recursion", k))
        lines.append(f"{k:<10}{result['truth'][k]:>12.5g}  {cell('paper', k):<40}{rec:<40}")
    n_paper = sum(bool(x) for x in result["recovered"]["paper"].values())
    n_rec = sum(bool(x) for x in result["recovered"]["recursion"].values())
    lines.append(f"recovered: paper estimator {n_paper} of {len(result['recovered']['paper'])}, "
                 f"recursion likelihood {n_rec} of {len(result['recovered']['recursion'])} "
                 "(docs/paper.md section 8 says why)")
    return lines
