r"""Learning the ADE from a velocity series: :func:`estimate`, the one core every way in uses.

Series → tracking-noise model (:mod:`symfall.series.noise`) → derivatives → library Θ →
moments corrected for the noise (:mod:`symfall.learning.moments`) → L1 fit (β9 = 1,
:mod:`symfall.learning.lasso`; least squares on the paper's four terms by default) →
reformulation (ω², c, d) of (new-model1) → parameters (v̄, σ², λ, k²) of (newmainresult) →
95 % intervals carrying the noise's uncertainty (:mod:`symfall.learning.intervals`) → two parts →
stationarity → :class:`~symfall.model.Model`.  The options and their defaults are
:class:`~symfall.learning.options.FitOptions`.

Derived parameters: v̄ = E v; σ² = var s (the signal's: var v less the noise's σ² S_vv);
λ = sqrt(E s'²/σ²) [per step]; ω² = β6/(2β9) [per step²], c = β3/β6 [velocity],
1 − d = 2β1β9/(β3β6); k² = (σ² + 2v̄c(1−d))/σ².  A fit with β9 = 0, β3 or β6 zero, ω² ≤ 0 or
k² ≤ 0 is *inadmissible*: the model is still built, with ``admissible=False`` and the reason.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import SymfallError
from ..model import Model, paper_refit_line
from ..series.differences import Derivatives, derivatives as _derivatives
from ..series.noise import NoiseModel, noise_model
from ..series.parts import two_parts
from ..series.arrays import Series
from ..series.resampling import per_second
from ..symbolic.expressions import TERM_NAMES, k2_expression, paper_betas, reformulation_function
from .intervals import coefficient_intervals, interval_record
from .lasso import LassoFit, penalized_fit
from .library import FIXED_TERM, TERM_SETS, library_matrix, minimum_samples
from .moments import Corrected, LibraryMoments, library_moments
from .options import NOT_ESTIMATED, FitOptions
from .paper_parameters import epsilon_of, parameters_at, sensitivity
from .chain_estimate import estimate_chain
from .dwell_laws import dwell_record
from .soft_lasso import paper_refit, soft_lasso_diagnostics
from .stationarity import MIN_TRAJECTORY, stationarity

__all__ = ["FitResult", "RowSummary", "row_summary", "estimate", "fit_statistics",
           "chain_record", "correct_parts", "library_moments_for"]


@dataclass(frozen=True, eq=False)
class FitResult:
    """A fit and the values it was computed from, passed forward rather than recomputed.

    Attributes
    ----------
    model : Model
        The model file's content.
    derivatives : Derivatives or None
        v, v', v'' at the library rows (as observed, noise included); None for a chunked fit.
    theta : numpy.ndarray or None
        Θᵀ over the fitted terms (``model.fit["terms"]``), shape (terms, rows); None for a
        chunked fit.
    gram, means : numpy.ndarray
        The corrected G(σ̂²) and m(σ̂²) the fit solved with (terms × terms, terms).
    moments : LibraryMoments
        The data's sums, to correct at any other noise level (:meth:`at`).
    noise : NoiseModel
        The tracking-noise model.
    options : FitOptions
        The options, checked.
    samples : dict or None
        The bootstrap replicates' values of each parameter (admissible ones), or None.
    paper_model : Model or None
        The paper's estimator's model (the same as ``model`` when it is the one chosen).
    likelihood : LikelihoodStage or None
        The recursion's likelihood fit (:mod:`symfall.learning.estimators`), or None.
    """

    model: Model
    derivatives: Derivatives | None
    theta: np.ndarray | None
    gram: np.ndarray
    means: np.ndarray
    moments: LibraryMoments
    noise: NoiseModel
    options: FitOptions
    samples: dict | None = None
    paper_model: Model | None = None
    likelihood: object = None

    def at(self, sigma2: float) -> dict:
        """The parameters (ω², c, d, k², λ, ε) refitted with the noise variance ``sigma2``
        [observation unit²] in place of the estimate (the same data, options and terms)."""
        return parameters_at(self.moments, sigma2, self.options)


@dataclass(frozen=True, eq=False)
class RowSummary:
    """What the fit reads of the library rows besides their moments: ``n`` rows, whether any
    v'' is nonzero, the mean and standard deviation of v'' [velocity per step²], the mean of
    v''² and the RMS of v' [velocity per step], as the rows give them."""

    n: int
    any_ddv: bool
    mean_ddv: float
    sd_ddv: float
    mean_ddv2: float
    rms_dv: float


def row_summary(d: Derivatives) -> RowSummary:
    """The :class:`RowSummary` of the rows ``d``."""
    return RowSummary(n=d.n, any_ddv=bool(np.any(d.ddv)), mean_ddv=float(d.ddv.mean()),
                      sd_ddv=float(d.ddv.std()),
                      mean_ddv2=float(np.mean(d.ddv**2)) if d.n else 0.0,
                      rms_dv=float(np.sqrt(np.mean(d.dv**2))))


# --------------------------------------------------------------------------------------------
# The steps of the fit
# --------------------------------------------------------------------------------------------
def _check_samples(series: Series, names: Sequence[str]) -> None:
    """Refuse a series with too few library rows (m − 2 per trajectory of m samples)."""
    need = minimum_samples(names, series.n_groups)
    sizes = [s.stop - s.start for s in series.segments()]
    rows = sum(max(0, m - 2) for m in sizes)
    short = [(series.groups[k] if series.groups else None, m)
             for k, m in enumerate(sizes) if m < MIN_TRAJECTORY]
    if rows < len(names) or series.n < need or short:
        where = f" ({series.path})" if series.path else ""
        detail = ""
        if short:
            g, m = short[0]
            detail = (f"; trajectory {g!r} has {m} samples, each needs at least {MIN_TRAJECTORY}"
                      if g is not None else "")
        raise SymfallError(
            f"too few samples for the fit{where}: {series.n} samples give {rows} library rows; "
            f"the {len(names) - 1} free coefficients need at least {len(names)} rows, i.e. at "
            f"least {need} samples in {series.n_groups} trajector{'y' if series.n_groups == 1 else 'ies'} "
            f"(each loses 2 to the central differences){detail}")


def _derived(betas: dict, vbar: float, sigma2: float):
    """(ω², c, d, k²) and the reason when inadmissible (None when admissible)."""
    b9, b6, b3, b1 = betas["beta9"], betas["beta6"], betas["beta3"], betas["beta1"]
    if b9 == 0:
        return (None,) * 4, "beta9 = 0: the reformulation divides by beta9"
    if b6 == 0:
        return (None,) * 4, ("beta6 (the v*ddv coefficient) is zero: omega2 = beta6/(2 beta9) = 0 "
                             "and c = beta3/beta6 is undefined")
    if b3 == 0:
        return (None,) * 4, "beta3 (minus the ddv coefficient) is zero: 1-d = 2 beta1 beta9/(beta3 beta6) is undefined"
    omega2, c, d = (float(x) for x in reformulation_function()(b9, b6, b3, b1))
    k2 = float(k2_expression(sigma2, vbar, c, d))
    vals = [x if math.isfinite(x) else None for x in (omega2, c, d, k2)]
    if any(x is None for x in vals):
        return tuple(vals), "omega2, c, d or k2 is not finite"
    if omega2 <= 0:
        return tuple(vals), f"omega2 = beta6/(2 beta9) = {omega2:.6g} <= 0"
    if k2 <= 0:
        return tuple(vals), f"k2 = (sigma2 + 2 vbar c (1-d))/sigma2 = {k2:.6g} <= 0"
    return tuple(vals), None


def _coefficients(names: Sequence[str], b: np.ndarray) -> dict[str, float]:
    """b_j of every library term (0 for the terms left out of the fit)."""
    coefficients = {name: 0.0 for name in TERM_NAMES}
    for j, name in enumerate(names):
        coefficients[name] = float(b[j])
    return coefficients


def _parameters(rows: RowSummary, corr: Corrected, coefficients: dict, dt: float):
    """(v̄, σ² [velocity²], λ [per step]) from the corrected moments, (ω² [per step²], c, d, k²)
    from the coefficients (newmainresult), and the reason when inadmissible."""
    vbar, sigma2 = float(corr.vbar), float(corr.var)
    lam = math.sqrt(float(corr.dv2) / sigma2) if sigma2 > 0 and corr.dv2 >= 0 else None
    betas = paper_betas(coefficients)
    if not rows.any_ddv:
        (omega2, c, dd, k2), reason = (None,) * 4, (
            "v'' is identically zero (the data have no curvature): the ddv^2 term vanishes")
    elif sigma2 <= 0:
        (omega2, c, dd, k2), reason = (None,) * 4, (
            "the velocity has no variance left once the tracking noise's is removed"
            if corr.var is not None else "the velocity has no variance on the library rows")
    else:
        (omega2, c, dd, k2), reason = _derived(betas, vbar, sigma2)
    params = {
        "vbar": vbar, "sigma2": sigma2, "lam": lam, "omega2": omega2, "c": c, "d": dd, "k2": k2,
        "lam_per_s": per_second(lam, dt, 1, "lambda"),
        "omega2_per_s2": per_second(omega2, dt, 2, "omega2"),
        "betas": betas,
    }
    return params, reason


def _diagnostics(series, stationary: dict, rows: RowSummary, gram: np.ndarray, fixed: int,
                 polished: bool) -> dict:
    """Stationarity tests, mean v'' [per step², per s²], RMS v', cond(G_ff), the KKT polish."""
    diag = dict(stationary)
    free = [j for j in range(gram.shape[0]) if j != fixed]
    w, _ = np.linalg.eigh(gram[np.ix_(free, free)])
    sd = rows.sd_ddv
    diag.update({
        "mean_ddv": rows.mean_ddv,
        "mean_ddv_per_s2": per_second(rows.mean_ddv, series.dt, 2, "the mean of v''"),
        "mean_ddv_over_sd": rows.mean_ddv / sd if sd > 0 else None,
        "rms_dv": rows.rms_dv,
        "rms_dv_per_s": per_second(rows.rms_dv, series.dt, 1, "RMS v'"),
        "gram_condition": float(w[-1] / w[0]) if w[0] > 0 else None,
        "gram_positive": bool(w[0] > 0),
        "polished": bool(polished),
    })
    return diag


def _warn_if_not_stationary(series, diag: dict) -> None:
    """Warn (at the caller of :func:`estimate`) of a non-stationary series."""
    if not diag["stationary"]:
        where = series.path or "the series"
        warnings.warn(
            f"{where} does not look stationary (see diagnostics): the soft-Lasso model assumes a "
            "stationary regime", stacklevel=5)


def _fit_section(lasso: LassoFit, names: Sequence[str], coefficients: dict, residual: float,
                 options: FitOptions, rows: int) -> dict:
    """The model file's ``fit`` object."""
    return {
        "alpha": float(lasso.alpha), "alpha_rule": lasso.alpha_rule, "alpha_max": lasso.alpha_max,
        "normalization": "beta9=1", "terms": list(names),
        "support": [name for name in names if coefficients[name] != 0.0],
        "coefficients": coefficients, "residual": residual,
        "standardize": bool(options.standardize), "debias": bool(options.debias),
        "path": lasso.path, "rows": rows, "solver": options.solver,
        "constraint": lasso.constraint, "options": options.to_dict(),
    }


def _psd(g: np.ndarray) -> np.ndarray:
    """G's nearest positive semi-definite matrix (eigenvalues clipped at 0): the convex surrogate
    an L1 fit needs when the noise correction leaves G indefinite."""
    w, u = np.linalg.eigh(g)
    return (u * np.clip(w, 0.0, None)) @ u.T


def _lasso(corr: Corrected, names, options: FitOptions, rows: int) -> LassoFit:
    gram = corr.gram if options.alpha == 0 else _psd(corr.gram)
    return penalized_fit(gram, names, options.alpha, standardize=options.standardize,
                         debias=options.debias, solver=options.solver, rows=rows,
                         means=corr.means, constraint=options.constraint)


def _derive(series, rows: RowSummary, corr: Corrected, names: Sequence[str],
            lasso: LassoFit):
    """(params, reason, the ``soft_lasso`` and ``paper_refit`` diagnostics): from the fit's
    coefficients, or from the four-term refit's when the fit keeps other terms (warned)."""
    coefficients = _coefficients(names, lasso.b)
    refit = paper_refit(corr.gram, names, lasso.b, corr.means, lasso.constraint)
    source = coefficients if refit is None else refit[0]
    params, reason = _parameters(rows, corr, source, series.dt)
    soft = soft_lasso_diagnostics(corr, names, source, params)
    if soft is not None:
        soft.update(coefficients_from="fit" if refit is None else "paper_refit",
                    constraint=lasso.constraint)
    if refit is not None:
        warnings.warn(paper_refit_line(refit[1]), stacklevel=5)
    return params, reason, soft, None if refit is None else refit[1]


def _noise_record(noise: NoiseModel, rows: RowSummary) -> dict:
    """The model file's ``tracking_noise``: the model, the level, the noise's share of E v''²."""
    rec = noise.to_dict()
    raw = rows.mean_ddv2
    rec["share_ddv2"] = float(noise.variance * noise.shape[2, 2] / raw) if raw > 0 else None
    return rec


def _parts(series: Series, d: Derivatives, options: FitOptions, noise: NoiseModel) -> dict:
    """The two parts of the velocity (:func:`~symfall.series.parts.two_parts`, by the options'
    split), corrected for the tracking noise (:func:`correct_parts`), with the regimes' chain
    (:func:`chain_record`)."""
    split = options.split
    parts = two_parts(d.v, *((None, split) if isinstance(split, str) else (split,)))
    parts = correct_parts(parts, noise)
    if options.chain == "none":
        return {**parts, "chain_error": NOT_ESTIMATED}
    parts.update(chain_record(lambda: estimate_chain(series, noise, parts["weight"])))
    if options.chain == "semi-markov":
        parts.update(dwell_record([series.v[s] for s in series.segments()], parts["threshold"]))
    return parts


def correct_parts(parts: dict, noise: NoiseModel) -> dict:
    """The parts with each part's variance less the tracking noise's σ² S_vv (the raw ones kept
    as ``var1_raw``, ``var2_raw``) and ``noise_variance``."""
    nv = noise.variance * float(noise.shape[0, 0])
    if nv > 0:
        for key in ("var1", "var2"):
            parts[f"{key}_raw"] = parts[key]
            if parts[key] - nv > 0:
                parts[key] = parts[key] - nv
        parts["noise_variance"] = nv
    return parts


def _noise_context(reason: str | None, record: dict) -> str | None:
    """The reason of an inadmissible fit, with the tracking noise's part in it when that is large
    (more than half of the raw E v''²: then the noise, not the ball, may have decided)."""
    share = record.get("share_ddv2")
    if reason is None or record.get("method") == "none" or not share or share <= 0.5:
        return reason
    return (f"{reason} (the tracking noise is {100 * share:.0f} % of the raw E v''², so the "
            "data may not determine it: give the noise level measured on a still ball, "
            "--tracking-noise LEVEL, or read the intervals)")


def chain_record(estimate) -> dict:
    """``{"chain": …}``: the regimes' chain that ``estimate()`` fits jointly with the recursion,
    from what the recursion leaves unexplained (:func:`symfall.learning.chain_estimate.estimate_chain`),
    its κ for the parts' weight; ``{"chain_error": why}`` when it cannot be estimated."""
    try:
        return {"chain": estimate().to_dict()}
    except (SymfallError, np.linalg.LinAlgError, FloatingPointError) as exc:
        return {"chain_error": str(exc)}


def _check_options(options: FitOptions | None, keywords: dict) -> FitOptions:
    if options is not None and keywords:
        raise SymfallError("give the fit's options either as FitOptions or as keywords, not both")
    if options is None:
        unknown = sorted(set(keywords) - set(FitOptions.names()))
        if unknown:
            raise SymfallError(f"estimate: unknown option {unknown[0]!r}; the options are "
                               f"{', '.join(FitOptions.names())}")
        options = FitOptions(**keywords)
    if not isinstance(options, FitOptions):
        raise SymfallError(f"options must be a FitOptions, got {type(options).__name__}")
    return options.checked()


def _check_series(series) -> None:
    if not isinstance(series, Series):
        raise SymfallError(f"estimate takes a symfall Series (from symfall.read_series), got "
                           f"{type(series).__name__}; for a DataFrame, arrays or a path use "
                           "symfall.fit (or symfall.SoftLasso().fit)")


def estimate(series: Series, options: FitOptions | None = None, *,
             with_likelihood: bool = True, **keywords) -> FitResult:
    """Fit the ADE to a validated series (module docstring); the one core of every fit.

    Parameters
    ----------
    series : Series
        From :func:`symfall.read_series`, :func:`symfall.series_from_data` or arrays.
    options : FitOptions, optional
        The options (:class:`~symfall.learning.options.FitOptions`); or give them as keywords.
    with_likelihood : bool
        Fit the recursion's likelihood too (:mod:`symfall.learning.estimators`); False: the
        paper's estimator alone (its model, with no ``estimators`` record).

    Returns
    -------
    FitResult
        Its ``model`` is what the model file stores: ``admissible`` False (with ``reason``)
        when the fit cannot drive the recursion (the CLI writes it and exits with status 3);
        ``tracking_noise`` and ``intervals`` among its top-level keys.

    Warns
    -----
    UserWarning
        A non-stationary series; a nine-term fit that keeps terms outside the paper's four.

    Raises
    ------
    SymfallError
        Bad options, not a Series, too few samples, a noise level that cannot be used.
    """
    from dataclasses import replace

    from .estimators import combine, likelihood_stage, paper_noise

    _check_series(series)
    options = _check_options(options, keywords)
    names = TERM_SETS[options.terms]
    _check_samples(series, names)
    stage = likelihood_stage(series, options) if with_likelihood else None
    noise = (paper_noise(series, options, stage) if stage is not None
             else noise_model(series, options.tracking_noise))
    d = _derivatives(series, options.smooth)
    theta9 = library_matrix(d, TERM_NAMES)
    moments = library_moments(d, names, noise.shape, theta9)
    result = fit_statistics(
        series, options, noise, moments, row_summary(d),
        stationary=lambda: stationarity(series), parts=lambda: _parts(series, d, options, noise),
        intervals=lambda params: _intervals(moments, theta9, series, params, noise, options),
        smooth=d.smooth, derivatives=d, theta=theta9[[TERM_NAMES.index(t) for t in names]],
        refit_intervals=lambda b: coefficient_intervals(
            moments, theta9, series.v, b, noise, replicates=options.replicates,
            seed=options.seed, constrained=options.constraint == "soft-lasso"))
    if stage is None:
        return replace(result, paper_model=result.model)
    return replace(result, model=combine(result.model, stage, options.estimator, series.dt),
                   paper_model=result.model, likelihood=stage)


def fit_statistics(series, options: FitOptions, noise: NoiseModel, moments: LibraryMoments,
                   rows: RowSummary, *, stationary, parts, intervals, smooth=None,
                   derivatives: Derivatives | None = None, theta: np.ndarray | None = None,
                   refit_intervals=None) -> FitResult:
    """The fit from what it reads of the data (the one core of :func:`estimate` and of the
    chunked fit, :mod:`symfall.learning.chunked`): the library's ``moments`` (sums over the
    rows), ``rows`` (:class:`RowSummary`), the noise model; ``stationary()`` the stationarity
    diagnostic, ``parts()`` the model file's ``parts``, ``intervals(params)`` the intervals and
    the replicates' values (called when the intervals are made), ``refit_intervals(b)`` the
    intervals of a nine-term fit's refitted coefficients (``intervals.coefficients``; called
    when the fit's coefficients are a least squares on their support, debiased or α = 0).
    ``series`` gives ``dt``, ``path`` and ``to_dict()``; ``options`` are checked."""
    names = TERM_SETS[options.terms]
    corr = moments.at(noise.variance)
    lasso = _lasso(corr, names, options, rows.n)
    coefficients = _coefficients(names, lasso.b)
    residual = 0.5 * float(lasso.b @ corr.gram @ lasso.b)
    params, reason, soft, refit = _derive(series, rows, corr, names, lasso)
    params["epsilon"] = epsilon_of(params, options.discretisation) if reason is None else None
    diag = _diagnostics(series, stationary(), rows, corr.gram, names.index(FIXED_TERM),
                        lasso.polished)
    diag.update({k: v for k, v in (("soft_lasso", soft), ("paper_refit", refit)) if v is not None})
    _warn_if_not_stationary(series, diag)
    data = series.to_dict()
    data["smooth"] = list(smooth) if smooth is not None else None
    extra, samples = {"tracking_noise": _noise_record(noise, rows)}, None
    reason = _noise_context(reason, extra["tracking_noise"])
    if options.replicates and rows.any_ddv and params["sigma2"] > 0:  # inadmissible too:
        extra["intervals"], samples = intervals(params)  # the intervals say what data allow
        if refit_intervals is not None and names != TERM_SETS["paper"] and \
                (options.debias or options.alpha == 0):
            extra["intervals"]["coefficients"] = refit_intervals(lasso.b)
    extra["tracking_noise"]["sensitivity"] = sensitivity(moments, noise, options)
    model = Model(data=data, fit=_fit_section(lasso, names, coefficients, residual, options,
                                              rows.n),
                  params=params, parts=parts(), diagnostics=diag,
                  admissible=reason is None, reason=reason,
                  discretisation=options.discretisation, extra=extra)
    return FitResult(model=model, derivatives=derivatives, theta=theta, gram=corr.gram,
                     means=corr.means, moments=moments, noise=noise, options=options,
                     samples=samples)


def _intervals(moments, theta9, series, params, noise, options) -> tuple[dict, dict]:
    """The intervals of the four-term fit (the parameters' source), on those four terms."""
    paper = TERM_SETS["paper"]
    m4 = moments if moments.names == paper else library_moments_for(moments, theta9, paper)
    return interval_record(m4, theta9, series.v, params, noise, replicates=options.replicates,
                           seed=options.seed, constrained=options.constraint == "soft-lasso",
                           discretisation=options.discretisation)


def library_moments_for(moments: LibraryMoments, theta9: np.ndarray,
                        names: Sequence[str]) -> LibraryMoments:
    """The same rows' sums over other terms (the paper's four of a nine-term fit)."""
    idx = [TERM_NAMES.index(t) for t in names]
    th = theta9[idx]
    gg = th @ th.T
    return LibraryMoments(names=tuple(names), n=moments.n, gg=0.5 * (gg + gg.T), t9=moments.t9,
                          shape=moments.shape)
