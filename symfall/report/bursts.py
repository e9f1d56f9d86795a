r"""The report's section "Persistent bursts (beyond the paper)": its numbers and jobs.

The paper's noise η_n is independent from step to step (docs/paper.md §3), so its bursts are
short and frequent; the regime-switching noise (docs/paper.md §7, :mod:`symfall.mixtures.chain`)
draws the part of η_n from a two-state Markov chain of persistence κ = 1 − p − q, estimated
from the data (the fit's ``parts.chain``, :func:`symfall.learning.chain_estimate.estimate_chain`).  This
module sets the two models side by side on the same superposition and scores the chain's one
against the data.

The superposition: the moment-matched uniform one (Example 2, ``mm-uniform``), the report's
simplest, whose parts have the data's part moments exactly; the moment-matched triangular, then
Wigner one when it could not be built (:data:`symfall.report.settings.BURST_FAMILIES`).  The iid model is that
superposition as section 6 simulates it; the regime-switching model is the same superposition
with ``noise = "markov"`` and the fit's κ̂ (:func:`symfall.mixtures.matching.mixture_for_model`),
its ε solved from the generalised ε equation.

Simulations (newmain, ``stats_runs`` runs of ``stats_steps`` steps from random initial values,
1000 burn-in steps dropped, as section 6): the iid model from the report's stream ``patterns``
(i) — the very runs of section 6's row of superposition i — and the regime-switching one from
the stream ``bursts`` (i) (:data:`symfall.report.settings.STREAMS`).  The statistics are
:func:`symfall.patterns.statistics.pattern_statistics` with ``max_lag`` = :data:`BURST_LAG`
(its acf: γ(k)/γ(0), γ(k) the mean of the lag-k products of deviations from the pooled mean
within each trajectory), threshold the data's split, W1 target the data's sample.  The
bursts (rate, mean duration, the dwell laws) are the ones robust to tracking noise
(:mod:`symfall.patterns.bursts`: hysteresis of band 2 σ_e about the split, σ_e the fit's
tracking noise on the velocity, and a minimum dwell of 3 steps), the simulations' computed in
observation space: each simulation read as the data were (the fit's tracking noise added,
:func:`symfall.patterns.bursts.observe`, the report's stream ``observation``).  The plain
single-threshold excursions are kept beside them (``excursion_*``).

Monte Carlo error of the regime-switching simulation's mean and variance (batch means): each run
is cut into :data:`BATCHES_PER_RUN` consecutive batches of L = ⌊N/10⌋ steps; with m̂ the pooled
mean, the batch means b_j of v and c_j of (v − m̂)² give SE(m̂) = sd(b)/√B and SE(γ̂(0)) =
sd(c)/√B over the B batches (sd with ddof 1).  They are honest when L is many correlation
times; the section records L beside the chain's τ = (1 + κ)/(1 − κ) (steps) and says when
L < 20 τ.  The simulation's checks against its mixture: :mod:`symfall.report.burst_targets`;
the out-of-sample validation, the section's targets: :mod:`symfall.report.validation`.

Units: time in steps, except Figure 13's axis in seconds (step × dt); velocities in the data's
unit.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ..errors import SymfallError
from ..mixtures.superposition import triangular_midpoints
from .settings import BURST_FAMILIES, stream
from .validation import validation_numbers

__all__ = ["BURST_LAG", "BATCHES_PER_RUN", "STRETCH_STEPS",
           "burst_models", "burst_backend", "batch_errors", "burst_numbers", "burst_jobs",
           "validation_job", "public_numbers"]

#: The autocorrelation's largest lag in the section (steps).
BURST_LAG = 50
#: Batches per run of the batch-means Monte Carlo error.
BATCHES_PER_RUN = 10
#: Steps of Figure 13's stretches (at most; fewer when the data or the runs are shorter).
STRETCH_STEPS = 4000
#: The statistics kept in report.json (steps, velocity units).
_KEEP = ("runs", "steps", "mean", "variance", "acf", "share_above",
         "excursion_rate_per_1000_steps", "excursion_mean_duration_steps", "excursions",
         "burst_rate_per_1000_steps", "burst_mean_duration_steps", "bursts", "burst_band",
         "burst_min_dwell", "w1")
_BURN_IN = 1000


def burst_models(fit_model, models: Mapping) -> tuple[str, Any, Any]:
    """(name, iid model, regime-switching model) of the section's superposition.

    The first of :data:`~symfall.report.settings.BURST_FAMILIES` whose moment-matched superposition (``mm-FAMILY``) is
    among the report's ``models``; its regime-switching twin has the same mixture with
    ``noise = "markov"`` and the fit's κ̂ (``parts.chain.kappa``).  Raises
    :class:`SymfallError` (the section's reason for not being there) when none is built, the fit
    has no chain or the chain's ε equation has no admissible root.
    """
    from ..mixtures.matching import mixture_for_model

    name = next((f"mm-{f}" for f in BURST_FAMILIES if f"mm-{f}" in models), None)
    if name is None:
        raise SymfallError("no moment-matched superposition was built")
    chain = (fit_model.parts or {}).get("chain")
    if not isinstance(chain, Mapping) or chain.get("kappa") is None:
        why = (fit_model.parts or {}).get("chain_error")
        raise SymfallError("the fit has no regime chain (parts.chain)"
                           + (f": {why}" if why else ""))
    iid = models[name]
    kwargs = ({"midpoints": triangular_midpoints(iid)} if iid.mixture["family"] == "triangular"
              else {})
    markov = mixture_for_model(fit_model, iid.mixture["family"], noise="markov",
                               where="the fit", **kwargs)
    return name, iid, markov


def burst_backend(model, backend: str = "c") -> str:
    """The backend the section simulates ``model`` with: ``backend`` (the report's generated C)
    when it draws this model's noise as the reference backend does (one 256-step trajectory,
    seed 0, against ``backend="python"``, to 1e-9 relative), else ``"python"``.

    All backends draw the chain identically per seed (docs/paper.md §7); this check keeps the
    section right on a build whose C kernel does not draw the chain yet, at a cost of
    milliseconds.
    """
    from ..patterns.fused import simulate

    if backend == "python":
        return backend
    ref = simulate(model, 256, seed=0, backend="python")
    try:
        got = simulate(model, 256, seed=0, backend=backend)
    except SymfallError:
        return "python"
    return backend if np.allclose(got, ref, rtol=1e-9, atol=0.0) else "python"


def batch_errors(traj: np.ndarray, batches_per_run: int = BATCHES_PER_RUN) -> dict:
    """Batch-means standard errors of the pooled mean and (ddof 0) variance of ``traj`` (M, N).

    Each run is cut into ``batches_per_run`` batches of L = ⌊N/batches_per_run⌋ steps (the last
    N mod batches_per_run steps of a run left out); returns {"batch_steps": L, "batches": B,
    "se_mean", "se_variance"} (velocity units, squared for the variance).
    """
    traj = np.atleast_2d(np.asarray(traj, dtype=float))
    m, n = traj.shape
    length = n // batches_per_run
    if length < 1:
        raise SymfallError(f"a run of {n} steps is too short for {batches_per_run} batches")
    cut = traj[:, :length * batches_per_run].reshape(m * batches_per_run, length)
    mean = float(traj.mean())
    b = cut.mean(axis=1)
    c = ((cut - mean) ** 2).mean(axis=1)
    k = b.size
    return {"batch_steps": int(length), "batches": int(k),
            "se_mean": float(b.std(ddof=1) / math.sqrt(k)),
            "se_variance": float(c.std(ddof=1) / math.sqrt(k))}


def _statistics(traj, threshold: float, target, band: float, observed=None) -> dict:
    """The pattern statistics to lag :data:`BURST_LAG` (the kept keys), as plain numbers; the
    robust bursts (band ``band``, :data:`~symfall.patterns.bursts.MIN_DWELL`) of ``observed``
    (the simulation read as the data were) when it is given, else of ``traj``."""
    from ..patterns.bursts import MIN_DWELL
    from ..patterns.statistics import pattern_statistics

    d = pattern_statistics(traj, threshold=threshold, target=target, max_lag=BURST_LAG,
                           threshold_rule="model", burst_band=band, burst_min_dwell=MIN_DWELL,
                           observed=observed).to_dict()
    return {k: d.get(k) for k in _KEEP}


def _simulate(model, seeds, steps: int, runs: int, backend: str) -> np.ndarray:
    """``runs`` runs of ``steps`` steps from random initial values (1000 burn-in steps dropped)."""
    from ..patterns.fused import simulate

    return simulate(model, steps=steps, trajectories=runs, backend=backend, seed=seeds,
                    random_init=True, burn_in=_BURN_IN)


def _stretch_length(series, steps: int) -> int:
    """Figure 13's stretch: :data:`STRETCH_STEPS`, or fewer for a shorter run or first group."""
    first = next(iter(series.segments()), slice(0, series.n))
    return int(min(STRETCH_STEPS, steps, len(range(*first.indices(series.n)))))


def burst_numbers(name: str, index: int, iid, markov, series, threshold: float, seed: int,
                  stats_steps: int, stats_runs: int, backend: str = "c",
                  parts: Mapping | None = None, noise: Mapping | None = None) -> dict:
    """The section's numbers (one job of the report): the data's, the iid and the
    regime-switching simulations' statistics, the Monte Carlo errors, the checks against the
    mixture, the fit's split and chain (from ``parts``), and the stretches of Figure 13 (module
    docstring for the streams and the estimators).

    The bursts are the ones robust to tracking noise (:mod:`symfall.patterns.bursts`), with the
    band 2 σ_e of the fit's tracking noise ``noise`` (:func:`~symfall.patterns.bursts.
    reading_noise`; None: no noise), the simulations' read as the data were (that noise added,
    the report's stream ``observation`` (0 iid, 1 regime-switching; i)); the moments, acf and W1
    are the simulations' own (the checks against the mixture need them)."""
    from ..patterns.bursts import MIN_DWELL, burst_runs, observe, robust_band
    from ..patterns.dwell import dwell_summary
    from .burst_targets import mixture_checks

    v = np.asarray(series.v, dtype=float)
    used = burst_backend(markov, backend)
    runs = {"iid": _simulate(iid, stream(seed, "patterns", index), stats_steps, stats_runs,
                             backend),
            "markov": _simulate(markov, stream(seed, "bursts", index), stats_steps, stats_runs,
                                used)}
    noise = noise or {"observed": "velocity", "sigma": 0.0, "velocity_sd": 0.0}
    band = robust_band(noise["velocity_sd"])
    observed = {k: observe(t, noise, stream(seed, "observation", j, index))
                for j, (k, t) in enumerate(runs.items())}
    stats = {"data": _statistics(v, threshold, None, band),
             **{k: _statistics(t, threshold, v, band, observed[k]) for k, t in runs.items()}}
    mc = batch_errors(runs["markov"])
    chain = dict(markov.mixture["chain"])
    tau = (1 + chain["kappa"]) / (1 - chain["kappa"])
    mc.update(chain_tau_steps=tau, enough=bool(mc["batch_steps"] >= 20 * tau))
    n = _stretch_length(series, stats_steps)
    first = next(iter(series.segments()), slice(0, series.n))
    return {
        "superposition": name, "family": iid.mixture["family"], "source": "moment-matched",
        "chain": chain, "weight": markov.mixture["weight"],
        "epsilon": {"iid": iid.mixture["epsilon"]["selected"],
                    "markov": markov.mixture["epsilon"]["selected"]},
        "r": markov.mixture["epsilon"].get("r"), "backend": {"iid": backend, "markov": used},
        "mixture": {"mean": markov.mixture["mean"], "variance": markov.mixture["variance"]},
        "threshold": threshold, "stats_steps": stats_steps, "stats_runs": stats_runs,
        "max_lag": BURST_LAG, "statistics": stats, "mc_error": mc,
        "checks": mixture_checks(stats["markov"], markov.mixture, mc),
        "split": (parts or {}).get("split"), "fit_chain": (parts or {}).get("chain"),
        "burst_band": band, "burst_min_dwell": MIN_DWELL, "reading_noise": dict(noise),
        "dwell": {k: {w: dwell_summary(getattr(b, w)) for w in ("durations", "gaps")}
                  for k, b in (("data", burst_runs([v[s] for s in series.segments()], threshold,
                                                   band, MIN_DWELL)),
                               *((k, burst_runs(t, threshold, band, MIN_DWELL))
                                 for k, t in observed.items()))},
        "stretch": {"dt": float(series.dt), "steps": n, "data": v[first][:n].copy(),
                    "iid": runs["iid"][0, :n].copy(), "markov": runs["markov"][0, :n].copy()},
    }


def validation_job(series, fit_model, seed: int, runs: int) -> dict:
    """The out-of-sample numbers (:func:`symfall.report.validation.validation_numbers`), or
    ``{"error": why}`` when the training part cannot make the models."""
    try:
        return validation_numbers(series, fit_model, seed, max(int(runs), 2))
    except SymfallError as exc:
        return {"error": str(exc)}


def public_numbers(bursts: Mapping | None) -> dict | None:
    """The section's numbers for report.json (Figures 13's and 14's stretches left out)."""
    if bursts is None:
        return None
    out = {k: v for k, v in bursts.items() if k != "stretch"}
    if isinstance(out.get("validation"), Mapping):
        out["validation"] = {k: v for k, v in out["validation"].items() if k != "stretch"}
    return out


def burst_jobs(jobs: list, figure, series, fit_model, models: Mapping, seed: int,
               stats_steps: int, stats_runs: int, skipped: dict,
               want: set[int] = frozenset({13, 14})) -> str | None:
    """Add the section's jobs (keys ``"bursts"`` and ``"validation"``) and those of Figures 13
    and 14 among ``want``, which wait for them; returns the section's key, or None when neither
    figure is wanted or, with ``skipped["13"]`` (and ``["14"]``) the reason, when the section
    cannot be made."""
    if not want & {13, 14}:
        return None
    from .burst_figure import figure_bursts
    from .validation_figure import figure_validation
    from .figures import velocity_unit
    from .rendering import Job
    from .settings import SUPERPOSITIONS

    try:
        name, iid, markov = burst_models(fit_model, models)
    except SymfallError as exc:
        for key in sorted(want & {13, 14}):
            skipped[str(key)] = f"no regime-switching model: {exc}"
        return None
    index = [s[0] for s in SUPERPOSITIONS].index(name)
    from ..patterns.bursts import reading_noise

    thr = float(fit_model.parts["threshold"])
    noise = reading_noise(fit_model, float(series.dt))
    jobs.append(Job("bursts", burst_numbers, (name, index, iid, markov, series, thr, seed,
                                              stats_steps, stats_runs, "c", fit_model.parts,
                                              noise)))
    jobs.append(Job("validation", validation_job, (series, fit_model, seed, stats_runs)))
    if 13 in want:
        figure(13, "fig13-bursts.png", figure_bursts,
               lambda r: (r["bursts"], velocity_unit(fit_model)), needs=("bursts",))
    if 14 in want:
        figure(14, "fig14-out-of-sample.png", figure_validation,
               lambda r: (r["validation"], velocity_unit(fit_model)), needs=("validation",))
    return "bursts"
