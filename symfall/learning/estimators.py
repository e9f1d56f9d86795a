r"""The two estimators of a fit, and the model symfall simulates (docs/paper.md §8).

* ``"likelihood"`` (the default): the recursion (newmain) fitted by its Whittle likelihood with
  the tracking noise in it (:mod:`symfall.learning.likelihood_fit`): ε and s = ω² + ελ from the
  motion's dynamics, the noise level jointly, λ the recursion's own, ω² = s − ελ, k² from
  the variance identity; within the paper's admissible region, on its boundary if the data's
  dynamics lie outside it (said, with the likelihood-ratio test).  This model is always
  admissible, so a file the reader accepts always gives a model.
* ``"paper"``: the paper's own (:mod:`symfall.learning.estimator`): the four-term ADE by least
  squares with E ζ = 0, the completed square's ω², c, d, k², ε from the ε equation.

Both run on the same data; the model file's ``estimator`` names the one whose ``params`` and
``intervals`` the model carries, and ``estimators`` holds both (``estimators.paper``: its
params, intervals, admissibility; ``estimators.likelihood``: the fit's record).

**The measurement model** (:func:`choose_measurement`): positions (``--position-col``) carry
position noise; a velocity column carries white velocity noise (``velocity_from="measured"``)
or, when it is the central difference of tracked positions as Tracker exports it
(``velocity_from="positions"``), the positions' noise differenced: uncorrelated at lag 1,
correlated −½ at lag 2.  ``"auto"`` (the default) fits the recursion both ways and takes the
one of higher likelihood (the two have the same parameters), and says which.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np

from ..errors import SymfallError
from ..model import Model
from ..series.noise import NoiseModel, given_sigma, noise_model, noise_shape
from ..series.resampling import per_second
from .options import VELOCITY_FROM

__all__ = ["LikelihoodStage", "choose_measurement",
           "likelihood_stage", "likelihood_model", "estimators_record"]

#: ℓ lower by more than this for differenced positions: a column said to be measured is warned.
_SIGNATURE = 10.0


class LikelihoodStage:
    """The likelihood's part of a fit: the ``measurement`` (with ``why``), the noise model it
    used (``noise``), the :class:`~symfall.learning.likelihood_fit.LikelihoodFit` (``fit``) or
    why there is none (``error``)."""

    def __init__(self, measurement: str, why: str, noise: NoiseModel, fit=None, error=None,
                 comparison: dict | None = None):
        self.measurement, self.why, self.noise = measurement, why, noise
        self.fit, self.error, self.comparison = fit, error, comparison or {}

    def record(self) -> dict:
        out = {"measurement": self.measurement, "measurement_why": self.why}
        if self.comparison:
            out["measurement_nll"] = dict(self.comparison)
        if self.fit is None:
            return {**out, "error": self.error}
        return {**self.fit.to_dict(), **out}


def _length_unit(series) -> str:
    unit = series.velocity_unit
    return unit.split("/")[0] if "/" in unit else unit


def _noise_for(series, spec, measurement: str) -> NoiseModel:
    """The noise model the likelihood fits under: the level free (auto), held (given), or 0."""
    dt = series.dt
    shape = noise_shape(measurement, dt)
    unit = series.velocity_unit if measurement == "velocity" else _length_unit(series)
    if spec.mode == "none":
        return NoiseModel(measurement, "none", 0.0, 0.0, unit, shape, {"spec": "none"})
    if spec.mode == "given":
        sigma, unit = given_sigma(spec, series, measurement)
        return NoiseModel(measurement, "given", sigma, 0.0, unit, shape, {"spec": spec.text()})
    return NoiseModel(measurement, "estimated", 0.0, 0.0, unit, shape, {"spec": "auto"})


def spectral_of(series, measurement: str, with_batches: bool = True):
    """(the :class:`~symfall.learning.spectral.SpectralData` of ``series`` read as
    ``measurement``, those of its batches or None): ``series`` a Series, or the chunked fit's
    stream (one trajectory, read block by block: never all in memory)."""
    from .spectral import SpectralSums, blocks, spectral_data
    from .likelihood_fit import batch_bounds

    if hasattr(series, "v"):
        pieces = [np.asarray(series.v[s], dtype=float) for s in series.segments()]
        data = spectral_data(pieces, series.dt, measurement)
        bounds = batch_bounds([p.size for p in pieces]) if with_batches else None
        batches = None if bounds is None else [
            spectral_data([pieces[i][a:b] for i, a, b in group], series.dt, measurement)
            for group in bounds]
        return data, batches

    def read(lo: int, hi: int):
        sums = SpectralSums()
        for a, b in blocks(hi - lo):
            sums.add(series.read(lo + a, lo + b))
        return sums.data(series.dt, measurement)

    bounds = batch_bounds([series.n]) if with_batches else None
    return read(0, series.n), (None if bounds is None else
                               [read(a, b) for (_, a, b), in bounds])


def _quick_nll(series, noise: NoiseModel, discretisation: str) -> float:
    from .likelihood import solve

    data, _ = spectral_of(series, noise.observed, with_batches=False)
    mode = ("free", 0.0) if noise.method == "estimated" else ("fixed", noise.variance)
    return solve(data, discretisation, mode, False).nll


def choose_measurement(series, velocity_from: str, spec, discretisation: str = "paper"):
    """(measurement, why, ℓ of each reading where both were fitted) of ``series`` (module
    docstring)."""
    if velocity_from not in VELOCITY_FROM:
        raise SymfallError(f"unknown velocity_from {velocity_from!r}; choose one of "
                           f"{', '.join(VELOCITY_FROM)}")
    if getattr(series, "position", None) is not None:
        if velocity_from == "measured":
            raise SymfallError("velocity_from='measured' applies to a velocity column; the "
                               "series was read from positions, whose noise is the positions'")
        return "position", "read from positions (their noise differenced)", {}
    if velocity_from == "positions":
        return "position", "the velocity column is central differences of positions (said)", {}
    if spec.mode == "none":
        return "velocity", "no tracking noise (--tracking-noise none)", {}
    if spec.mode == "given" and spec.unit is not None:
        if "/" not in spec.unit:
            raise SymfallError(f"--tracking-noise {spec.text()}: the data are velocities, so the "
                               "noise is a velocity (such as 0.08cm/s); a length applies to "
                               "--position-col input, or to a velocity column of differenced "
                               "positions (--velocity-from positions)")
        return "velocity", "the noise level was given as a velocity", {}
    try:
        nll = {m: _quick_nll(series, _noise_for(series, spec, m), discretisation)
               for m in ("velocity", "position")}
    except (SymfallError, ArithmeticError, RuntimeError, ValueError):
        return "velocity", "the velocity column is taken as measured (the readings could not be " \
                           "compared)", {}
    if velocity_from == "measured":
        if nll["velocity"] - nll["position"] > _SIGNATURE:
            warnings.warn(
                "the velocity column looks like central differences of tracked positions (its "
                "noise is correlated -1/2 at lag 2: the likelihood is higher by "
                f"{nll['velocity'] - nll['position']:.3g}); say velocity_from='positions' "
                "(--velocity-from positions) if it is", stacklevel=4)
        return "velocity", "the velocity column is measured (said)", nll
    best = min(nll, key=nll.get)
    gain = abs(nll["velocity"] - nll["position"])
    why = ("the velocity column reads as central differences of tracked positions (noise "
           f"correlated -1/2 at lag 2; the likelihood higher by {gain:.3g})" if best == "position"
           else f"the velocity column reads as measured (white noise; the likelihood higher by "
                f"{gain:.3g} than as differenced positions)")
    return best, why + "; say --velocity-from measured|positions to choose", nll


def likelihood_stage(series, options) -> LikelihoodStage:
    """The likelihood's part of a fit with the (checked) ``options``: never raises for the
    data's sake (an error is recorded, and the paper's estimator is the model then)."""
    from .likelihood_fit import fit_spectral

    spec = options.tracking_noise
    measurement, why, nll = choose_measurement(series, options.velocity_from, spec,
                                               options.discretisation)
    noise = _noise_for(series, spec, measurement)
    try:
        data, batches = spectral_of(series, measurement)
        fit = fit_spectral(data, batches, noise, options.discretisation)
    except (SymfallError, ArithmeticError, RuntimeError, ValueError) as exc:
        return LikelihoodStage(measurement, why, noise, error=str(exc), comparison=nll)
    if noise.method == "estimated":
        v, se = fit.values["noise_variance"], fit.se.get("noise_variance", math.nan)
        sigma = math.sqrt(max(v, 0.0))
        noise = replace(noise, sigma=sigma,
                        sigma_se=0.5 * se / sigma if sigma > 0 and math.isfinite(se) else 0.0,
                        details={"spec": "auto", "estimator": "the recursion's likelihood "
                                 "(jointly with its parameters)",
                                 "variance_se": se if math.isfinite(se) else 0.0})
    return LikelihoodStage(measurement, why, noise, fit=fit, comparison=nll)


def _interval_record(fit) -> dict:
    """The model file's ``intervals`` of a likelihood model (the same keys as the paper's)."""
    rec: dict = {"level": 0.95, "method": f"estimate ± 1.96 se, se the {fit.se_method}; on the "
                 "boundary omega2 by the profile likelihood", "se": {
                     k: v for k, v in fit.se.items() if math.isfinite(v)}}
    for key, iv in fit.intervals.items():
        rec[key] = [iv[0], iv[1]] if all(math.isfinite(x) for x in iv) else None
    if fit.at_boundary:
        rec["k2_at_least"] = fit.intervals["k2"][0]
    rec.update({"c": None, "d": None, "undetermined": [*fit.undetermined, "c", "d"],
                "at_boundary": fit.at_boundary})
    return rec


def likelihood_model(paper: Model, stage: LikelihoodStage, dt: float) -> Model:
    """The model of the likelihood's fit, built on the paper's ``paper`` (same data, fit of the
    ADE, parts, diagnostics): its ``params`` and ``intervals`` are the likelihood's."""
    fit = stage.fit
    v = fit.values
    params = {"vbar": paper.params.get("vbar"), "sigma2": v["gamma0"], "lam": v["lam"],
              "omega2": v["omega2"], "c": None, "d": None, "k2": v["k2"],
              "lam_per_s": per_second(v["lam"], dt, 1, "lambda"),
              "omega2_per_s2": per_second(v["omega2"], dt, 2, "omega2"),
              "epsilon": v["epsilon"], "s": v["s"], "phi1": v["phi1"], "phi2": v["phi2"],
              "sigma_u2": v["sigma_u2"]}
    extra = dict(paper.extra)
    extra["intervals"] = _interval_record(fit)
    tn = dict(extra.get("tracking_noise") or {})
    tn["likelihood"] = {"sigma": stage.noise.sigma, "sigma_se": stage.noise.sigma_se,
                        "variance": v["noise_variance"], "observed": stage.measurement,
                        "unit": stage.noise.unit, "method": stage.noise.method}
    extra["tracking_noise"] = tn
    return replace(paper, params=params, admissible=True, reason=None, extra=extra)


def estimators_record(paper: Model, stage: LikelihoodStage) -> dict:
    """The model file's ``estimators``: the paper's estimate and the likelihood's, side by side."""
    return {"paper": {"params": dict(paper.params), "admissible": paper.admissible,
                      "reason": paper.reason,
                      "intervals": (paper.extra.get("intervals") or None)},
            "likelihood": stage.record()}


def combine(paper: Model, stage: LikelihoodStage, estimator: str, dt: float) -> Model:
    """The fit's model: ``estimator``'s, with both estimates under ``estimators``; the paper's
    when the likelihood could not be fitted (said in ``estimators.likelihood.error``)."""
    record = estimators_record(paper, stage)
    chosen = estimator if stage.fit is not None else "paper"
    model = likelihood_model(paper, stage, dt) if chosen == "likelihood" else paper
    return model.with_extra(estimator=chosen, estimators=record)


def paper_noise(series, options, stage: LikelihoodStage) -> NoiseModel:
    """The paper's estimator's noise model: the model-free band estimate (or the level given,
    or none) where the readings are positions or measured velocities; for a velocity column of
    differenced positions, whose noise the band estimate (white on the velocity) does not
    describe, the likelihood's level and shape."""
    if stage.measurement == "position" and getattr(series, "position", None) is None:
        return stage.noise
    return noise_model(series, options.tracking_noise)


def likelihood_model_of(result) -> Model | None:
    """The likelihood's model of a fit (a :class:`~symfall.learning.estimator.FitResult`),
    whichever estimator it was asked for; None when the likelihood could not be fitted."""
    stage = getattr(result, "likelihood", None)
    if stage is None or stage.fit is None or result.paper_model is None:
        return None
    return combine(result.paper_model, stage, "likelihood", result.paper_model.data["dt"])


__all__ += ["combine", "paper_noise", "likelihood_model_of", "spectral_of"]
