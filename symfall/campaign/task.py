r"""One run of a campaign, on a worker: read, fit, match, simulate, the statistics, one row.

:func:`run_one` does for one data file what the commands do for it alone, with the same
defaults and the run's seed S:

1. ``symfall fit FILE [reading options] --seed S [--tracking-noise LEVEL]``: the default method
   (the paper's four terms, E ζ = 0, the moments corrected for the tracking noise, estimated
   unless given) with its 95 % intervals (:func:`symfall.learning.estimator.estimate`);
2. ``symfall match --model MODEL --family F`` and ``… --drive markov``: the moment-matched
   superposition with its ε, for the iid and the regime-switching noise (κ the fit's);
3. ``symfall simulate MODEL --steps N --seed S --stats-only`` for both: the pattern statistics
   computed in the C loop (threshold the fit's split, W1 to the mixture);
4. the burst statistics (:mod:`symfall.campaign.bursts`, the one place that computes them).

It never raises: a run that cannot be read or fitted is a row with ``status = "failed"`` and the
error; a fit that cannot drive the recursion (or has no admissible ε) is ``"inadmissible"`` with
its reason and every number it has.
"""

from __future__ import annotations

import time
import warnings
from typing import Any, Mapping

from ..errors import InadmissibleError
from .rows import PARAMETERS, STATISTICS
from .spec import Run

__all__ = ["run_one", "run_record", "failed_record", "warm_up"]


def warm_up() -> None:
    """Import the fit's and the simulator's modules and load the C kernel (a worker's start)."""
    from ..learning import estimator  # noqa: F401  (cvxpy, CasADi)
    from ..sweep.task import warm_kernel

    warm_kernel()


def _fit(run: Run):
    """(series, fit result) of a run: ``symfall fit``'s reader and estimator."""
    from ..learning.estimator import estimate
    from ..learning.options import FitOptions
    from ..series.reading import read_series

    series = read_series(run.path, **run.read_options())
    options = FitOptions(tracking_noise=run.tracking_noise, seed=run.setting("seed"),
                         replicates=run.setting("replicates"))
    return series, estimate(series, options)


def _fit_columns(series, model) -> dict:
    """The columns of the read line, the noise model, the parameters, the parts and κ."""
    p, parts = model.params, model.parts or {}
    noise = model.extra.get("tracking_noise") or {}
    intervals = model.extra.get("intervals") or {}
    chain = parts.get("chain") or {}
    row = {"read": series.describe(), "samples": series.n, "trajectories": series.n_groups,
           "dt": series.dt, "velocity_unit": series.velocity_unit,
           "stationary": model.diagnostics.get("stationary"),
           "noise_observed": noise.get("observed"), "noise_method": noise.get("method"),
           "noise_sigma": noise.get("sigma"), "noise_sigma_se": noise.get("sigma_se"),
           "noise_unit": noise.get("unit"), "noise_share_ddv2": noise.get("share_ddv2"),
           "vbar": p.get("vbar"), "sigma2": p.get("sigma2"),
           "omega2_per_s2": p.get("omega2_per_s2"), "lam_per_s": p.get("lam_per_s"),
           "undetermined": ",".join(intervals.get("undetermined") or []) or None,
           "kappa": chain.get("kappa"), "kappa_se": chain.get("se"),
           "kappa_lo": (chain.get("interval") or (None, None))[0],
           "kappa_hi": (chain.get("interval") or (None, None))[1],
           "kappa_determined": chain.get("determined"), "kappa_why": chain.get("why"),
           "admissible": model.admissible, "reason": model.reason}
    for name in (*PARAMETERS, "s"):
        lo_hi = intervals.get(name) or (None, None)
        row.update({name: p.get(name), f"{name}_lo": lo_hi[0], f"{name}_hi": lo_hi[1]})
    row.update({k: parts.get(k) for k in ("threshold", "weight", "m1", "var1", "m2", "var2")})
    return {**row, **_estimator_columns(model, noise)}


def _estimator_columns(model, noise) -> dict:
    """The estimator's columns: which made the model, how the motion was read, whether the
    paper's family holds it (the likelihood-ratio test), and the paper's own estimate."""
    est = model.extra.get("estimators") or {}
    lik, paper = est.get("likelihood") or {}, est.get("paper") or {}
    pp = paper.get("params") or {}
    out = {"estimator": model.extra.get("estimator", "paper"),
           "measurement": lik.get("measurement"), "at_boundary": lik.get("at_boundary"),
           "p_contained": lik.get("p_contained"),
           "paper_admissible": paper.get("admissible"), "paper_reason": paper.get("reason"),
           **{f"paper_{k}": pp.get(k) for k in ("omega2", "c", "d", "k2", "epsilon")}}
    model_noise = noise.get("likelihood") if out["estimator"] == "likelihood" else None
    if isinstance(model_noise, dict):  # the model's noise level is the likelihood's
        out.update(noise_sigma=model_noise.get("sigma"), noise_sigma_se=model_noise.get("sigma_se"),
                   noise_sigma_band=noise.get("sigma"), noise_observed=model_noise.get("observed"),
                   noise_unit=model_noise.get("unit"))
    return out


def _statistics(model, steps: int, seed: int, prefix: str) -> dict:
    """``symfall simulate MODEL --steps N --seed S --stats-only``'s statistics, as columns."""
    from ..patterns.fused import simulate

    d = simulate(model, steps=steps, seed=seed, stats=True).to_dict()
    flat = {**d, "acf_1": d["acf"][1]}
    return {f"{prefix}_{k}": flat[k] for k in STATISTICS}


def _matched(model, run: Run) -> tuple[Any, Any, dict]:
    """(iid model, regime-switching model or None, their columns): ``symfall match``'s mixture
    of the run's family, for either noise.  An iid mixture without admissible ε raises."""
    from ..mixtures.matching import mixture_for_model
    from ..sweep.rows import one_line

    family = run.setting("family")
    iid = mixture_for_model(model, family, where=run.name)
    cols = {"family": family, "mixture_k2": iid.mixture["k2"],
            "epsilon_iid": iid.mixture["epsilon"]["selected"]}
    try:
        markov = mixture_for_model(model, family, where=run.name, noise="markov")
    except Exception as exc:  # noqa: BLE001 - the regime-switching model is optional
        return iid, None, {**cols, "markov_error": one_line(exc)}
    cols.update(epsilon_markov=markov.mixture["epsilon"]["selected"],
                markov_r=markov.mixture["epsilon"].get("r"))
    return iid, markov, cols


def run_record(run: Run) -> dict:
    """The run's record: ``row`` (its columns, :mod:`symfall.campaign.rows`) and ``model`` (the
    fitted model file with its iid mixture, or None); raises what a run can fail with."""
    from .bursts import burst_columns, validation_columns

    series, fit = _fit(run)
    model = fit.model
    row = {"status": "ok", **_fit_columns(series, model)}
    if not model.admissible:
        return {"row": {**row, "status": "inadmissible", "error": model.reason},
                "model": model.to_dict()}
    try:
        iid, markov, cols = _matched(model, run)
    except InadmissibleError as exc:
        return {"row": {**row, "status": "inadmissible", "error": str(exc)},
                "model": model.to_dict()}
    steps, seed = run.setting("steps"), run.setting("seed")
    row.update(cols, steps=steps, seed=seed, **_statistics(iid, steps, seed, "iid"))
    if markov is not None:
        row.update(_statistics(markov, steps, seed, "markov"))
    row.update(burst_columns(series, model, iid, markov, run))
    row.update(validation_columns(series, model, run))
    return {"row": row, "model": iid.to_dict()}


def run_one(run: Run, worker: str | None = None) -> dict:
    """The run's record (:func:`run_record`), never raising: a failure is a ``failed`` row."""
    from ..sweep.rows import one_line

    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            record = run_record(run)
        except Exception as exc:  # noqa: BLE001 - the row says what went wrong
            record = {"row": {"status": "failed", "error": one_line(exc)}, "model": None}
    said = list(dict.fromkeys(" ".join(str(w.message).split()) for w in caught))
    _sign(record["row"], run, t0, worker, "; ".join(said) or None)
    return record


def failed_record(run: Run, error: str, worker: str | None = None) -> dict:
    """The record of a run that did not run (its task was lost): ``failed`` with the error."""
    record = {"row": {"status": "failed", "error": error}, "model": None}
    _sign(record["row"], run, time.perf_counter(), worker or "", None)
    return record


def _sign(row: dict, run: Run, t0: float, worker: str | None, said: str | None) -> None:
    """Add the run's identity and the bookkeeping columns to its row."""
    from .. import __version__
    from ..sweep.rows import now

    row.update(_identity(run), warnings=said, wall_s=time.perf_counter() - t0,
               worker=_worker() if worker is None else worker, finished_at=now(),
               symfall_version=__version__)


def _identity(run: Run) -> Mapping[str, Any]:
    return {"name": run.name, "key": run.key, "data": run.data, "data_sha256": run.data_sha256,
            "steps": run.setting("steps"), "seed": run.setting("seed"),
            "family": run.setting("family")}


def _worker() -> str:
    """The Dask worker's address, else this process's."""
    import os

    try:
        from distributed import get_worker

        return str(get_worker().address)
    except Exception:  # noqa: BLE001 - not on a worker
        return f"pid {os.getpid()}"
