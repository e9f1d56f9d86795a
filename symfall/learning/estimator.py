r"""Learning the ADE from a velocity series: the L1 fit, the derived parameters, the model.

Pipeline: :class:`~symfall.series.Series` → :class:`~symfall.series.differences.Derivatives`
→ library matrix Θ (the nine quadric terms of (model-equation), :mod:`symfall.learning.library`)
→ L1 fit (:mod:`symfall.learning.lasso`) → reformulation (ω², c, d) of (new-model1) →
parameters (v̄, σ², λ, k²) of (newmainresult) → two-part split (:mod:`symfall.series.parts`) →
stationarity diagnostic (:mod:`symfall.learning.stationarity`) → :class:`~symfall.model.Model`,
the object the model file stores.  :func:`estimate` returns the model together with the values
it was computed from (:class:`FitResult`), so later steps need not recompute them.

* ``terms="paper"`` keeps only the four terms of the compressed model ``v``, ``ddv``, ``v*ddv``,
  ``ddv^2``; with α = 0 it is plain least squares (α, ``standardize`` and ``debias``:
  :mod:`symfall.learning.lasso`).
* ``constraint="soft-lasso"`` adds the soft Lasso's E ζ = 0 as m·b = 0, m the column means of Θ
  (docs/paper.md §2, :mod:`symfall.learning.lasso`); ``"none"`` (default) is the plain fit.
* When the nine-term fit keeps a term outside the paper's four, the derived parameters and the
  admissibility are those of the least-squares refit on the four (same constraint), recorded in
  ``diagnostics.paper_refit`` with a warning (:mod:`symfall.learning.soft_lasso`); the ``fit``
  section stays the nine-term fit's.  ``diagnostics.soft_lasso`` holds E ζ/sd ζ, the k² of the
  formula and the measured E ξ²/E η².

Derived parameters
------------------
From the data (the library rows, so the same samples the fit sees): v̄ = E v, σ² = var v,
λ = sqrt(E(v')² / E(v − v̄)²) [per step].  From the coefficients, through
:func:`symfall.symbolic.paper_betas` and :func:`symfall.symbolic.reformulation_function`
(docs/paper.md §1): ω² = β6/(2β9) [per step²], c = β3/β6 [velocity], 1 − d = 2β1β9/(β3β6); and
k² = (σ² + 2v̄c(1−d))/σ² (:func:`symfall.symbolic.k2_expression`).  A fit with β9 = 0, β3 or β6
zero, ω² ≤ 0 or k² ≤ 0 is *inadmissible*: the model is still built, with ``admissible=False`` and
the reason.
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
from ..series.parts import otsu_threshold, two_parts
from ..series.reading import Series
from ..series.resampling import per_second
from ..series.regimes import estimate_chain
from ..symbolic.expressions import TERM_NAMES, k2_expression, paper_betas, reformulation_function
from ..vocabulary import DISCRETISATIONS
from .lasso import (
    DEFAULT_ALPHA_RATIO,
    PATH_POINTS,
    PATH_RATIO,
    LassoFit,
    alpha_mode,
    constraint_mode,
    lasso_gram,
    penalized_fit,
)
from .library import FIXED_TERM, TERM_SETS, gram_matrix, library_gram, library_matrix, minimum_samples
from .soft_lasso import paper_refit, soft_lasso_diagnostics
from .stationarity import MIN_TRAJECTORY, adf_test, drift_test, stationarity

__all__ = [
    "DEFAULT_ALPHA_RATIO",
    "PATH_POINTS",
    "PATH_RATIO",
    "TERM_SETS",
    "library_matrix",
    "gram_matrix",
    "lasso_gram",
    "minimum_samples",
    "otsu_threshold",
    "two_parts",
    "stationarity",
    "adf_test",
    "drift_test",
    "fit_series",
    "fit",
    "FitResult",
    "estimate",
]


@dataclass(frozen=True, eq=False)
class FitResult:
    """A fit and the values it was computed from, passed forward rather than recomputed.

    Attributes
    ----------
    model : Model
        What :func:`fit_series` returns (the model file's content).
    derivatives : Derivatives
        v, v', v'' at the library rows (smoothed when the fit was).
    theta : numpy.ndarray
        Θᵀ over the fitted terms (``model.fit["terms"]``), shape (terms, rows).
    gram : numpy.ndarray
        G = ΘᵀΘ/n on the raw scale (symmetrized), terms × terms.
    means : numpy.ndarray
        m_j = E θ_j, the column means of Θ over the fitted terms (the soft-Lasso constraint m·b = 0).
    """

    model: Model
    derivatives: Derivatives
    theta: np.ndarray
    gram: np.ndarray
    means: np.ndarray | None = None


# --------------------------------------------------------------------------------------------
# The steps of the fit
# --------------------------------------------------------------------------------------------
def _check_choices(terms: str, discretisation: str) -> None:
    """Refuse an unknown term set or discretisation."""
    if terms not in TERM_SETS:
        raise SymfallError(f"unknown term set {terms!r}; choose one of {', '.join(TERM_SETS)}")
    if discretisation not in DISCRETISATIONS:
        raise SymfallError(
            f"unknown discretisation {discretisation!r}; choose one of {', '.join(DISCRETISATIONS)}")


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
            f"(each loses 2 to the central differences){detail}"
        )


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
    vals = [omega2, c, d, k2]
    vals = [x if math.isfinite(x) else None for x in vals]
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


def _parameters(d: Derivatives, coefficients: dict, dt: float) -> tuple[dict, str | None]:
    """(v̄, σ², λ [per step]) from the rows, (ω² [per step²], c, d, k²) from the coefficients
    (newmainresult), and the reason when inadmissible."""
    v = d.v
    vbar = float(v.mean())
    sigma2 = float(v.var())
    lam = math.sqrt(float(np.mean(d.dv**2)) / sigma2) if sigma2 > 0 else None
    betas = paper_betas(coefficients)
    if not np.any(d.ddv):
        (omega2, c, dd, k2), reason = (None,) * 4, (
            "v'' is identically zero (the data have no curvature): the ddv^2 term vanishes")
    elif sigma2 <= 0:
        (omega2, c, dd, k2), reason = (None,) * 4, "the velocity has no variance on the library rows"
    else:
        (omega2, c, dd, k2), reason = _derived(betas, vbar, sigma2)
    params = {
        "vbar": vbar, "sigma2": sigma2, "lam": lam, "omega2": omega2, "c": c, "d": dd, "k2": k2,
        "lam_per_s": per_second(lam, dt, 1, "lambda"),
        "omega2_per_s2": per_second(omega2, dt, 2, "omega2"),
        "betas": betas,
    }
    return params, reason


def _diagnostics(series: Series, d: Derivatives, g_raw: np.ndarray, fixed: int,
                 polished: bool) -> dict:
    """Stationarity tests, mean v'' [per step², per s²], RMS v', cond(G_ff), the KKT polish."""
    diag = stationarity(series)
    free = [j for j in range(g_raw.shape[0]) if j != fixed]
    w, _ = np.linalg.eigh(g_raw[np.ix_(free, free)])
    diag.update({
        "mean_ddv": float(d.ddv.mean()),
        "mean_ddv_per_s2": per_second(float(d.ddv.mean()), series.dt, 2, "the mean of v''"),
        "mean_ddv_over_sd": float(d.ddv.mean() / d.ddv.std()) if d.ddv.std() > 0 else None,
        "rms_dv": float(np.sqrt(np.mean(d.dv**2))),
        "rms_dv_per_s": per_second(float(np.sqrt(np.mean(d.dv**2))), series.dt, 1, "RMS v'"),
        "gram_condition": float(w[-1] / w[0]) if w[0] > 0 else None,
        "polished": bool(polished),
    })
    if d.noise is not None:  # smooth="auto": the noise estimate behind the chosen smoothing
        diag["measurement_noise"] = {k: _json_number(x) for k, x in d.noise.items()}
    return diag


def _json_number(x):
    """A number as the model file stores it: a float, or null when not finite (JSON has no NaN)."""
    if isinstance(x, bool) or not isinstance(x, (int, float, np.floating)):
        return x
    return float(x) if np.isfinite(x) else None


def _warn_if_not_stationary(series: Series, diag: dict) -> None:
    """Warn (at the caller of :func:`fit_series` / :func:`estimate`) of a non-stationary series."""
    if not diag["stationary"]:
        where = series.path or "the series"
        warnings.warn(
            f"{where} does not look stationary (see diagnostics): the soft-Lasso model assumes a "
            "stationary regime", stacklevel=4)


def _fit_section(lasso: LassoFit, names: Sequence[str], coefficients: dict, residual: float,
                 options: dict, rows: int) -> dict:
    """The model file's ``fit`` object."""
    return {
        "alpha": float(lasso.alpha),
        "alpha_rule": lasso.alpha_rule,
        "alpha_max": lasso.alpha_max,
        "normalization": "beta9=1",
        "terms": list(names),
        "support": [name for name in names if coefficients[name] != 0.0],
        "coefficients": coefficients,
        "residual": residual,
        "standardize": bool(options["standardize"]),
        "debias": bool(options["debias"]),
        "path": lasso.path,
        "rows": rows,
        "solver": options["solver"],
        "constraint": lasso.constraint,
    }


def _derive(series: Series, d: Derivatives, theta: np.ndarray, g_raw: np.ndarray,
            means: np.ndarray, names: Sequence[str], lasso: LassoFit):
    """(params, reason, the ``soft_lasso`` and ``paper_refit`` diagnostics): from the fit's
    coefficients, or from the four-term refit's when the fit keeps other terms (warned)."""
    coefficients = _coefficients(names, lasso.b)
    refit = paper_refit(g_raw, names, lasso.b, means, lasso.constraint)
    source = coefficients if refit is None else refit[0]
    params, reason = _parameters(d, source, series.dt)
    soft = soft_lasso_diagnostics(theta, names, source, d, params)
    if soft is not None:
        soft.update(coefficients_from="fit" if refit is None else "paper_refit",
                    constraint=lasso.constraint)
    if refit is not None:
        warnings.warn(paper_refit_line(refit[1]), stacklevel=4)
    return params, reason, soft, None if refit is None else refit[1]


def _estimate(series: Series, options: dict) -> FitResult:
    """The fit, step by step (the options of :func:`fit_series`)."""
    terms, discretisation = options["terms"], options["discretisation"]
    _check_choices(terms, discretisation)
    mode = alpha_mode(options["alpha"])
    constraint = constraint_mode(options["constraint"])
    names = TERM_SETS[terms]
    _check_samples(series, names)
    d = _derivatives(series, options["smooth"])
    theta = library_matrix(d, names)
    g_raw = library_gram(theta, d)
    means = theta.mean(axis=1)
    lasso = penalized_fit(g_raw, names, mode, standardize=options["standardize"],
                          debias=options["debias"], solver=options["solver"], rows=d.n,
                          means=means, constraint=constraint)
    b = lasso.b
    coefficients = _coefficients(names, b)
    residual = 0.5 * float(b @ g_raw @ b)
    params, reason, soft, refit = _derive(series, d, theta, g_raw, means, names, lasso)
    parts = two_parts(d.v, options["split"])
    parts["chain"] = estimate_chain(d.v, parts).to_dict()  # κ of the regimes (issue 13)
    diag = _diagnostics(series, d, g_raw, names.index(FIXED_TERM), lasso.polished)
    if soft is not None:
        diag["soft_lasso"] = soft
    if refit is not None:
        diag["paper_refit"] = refit
    _warn_if_not_stationary(series, diag)
    data = series.to_dict()
    data["smooth"] = list(d.smooth) if d.smooth is not None else None
    model = Model(
        data=data, fit=_fit_section(lasso, names, coefficients, residual, options, d.n),
        params=params, parts=parts, diagnostics=diag,
        admissible=reason is None, reason=reason, discretisation=discretisation,
    )
    return FitResult(model=model, derivatives=d, theta=theta, gram=g_raw, means=means)


# --------------------------------------------------------------------------------------------
# The fit
# --------------------------------------------------------------------------------------------
def estimate(
    series: Series,
    *,
    alpha: float | str | None = None,
    terms: str = "all",
    standardize: bool = False,
    debias: bool = False,
    smooth: tuple[int, int] | None = None,
    split: float | None = None,
    discretisation: str = "paper",
    solver: str = "CLARABEL",
    constraint: str = "none",
) -> FitResult:
    """:func:`fit_series`, returning the model with its derivatives, Θᵀ, G and the column means
    of Θ (:class:`FitResult`)."""
    _require_series(series, "estimate")
    return _estimate(series, {
        "alpha": alpha, "terms": terms, "standardize": standardize, "debias": debias,
        "smooth": smooth, "split": split, "discretisation": discretisation, "solver": solver,
        "constraint": constraint})


def _require_series(series, caller: str) -> None:
    """Refuse a DataFrame, arrays or a path given to :func:`fit_series` or :func:`estimate`
    (:func:`fit` takes them)."""
    if not isinstance(series, Series):
        raise SymfallError(f"{caller} takes a symfall Series (from symfall.read_series), got "
                           f"{type(series).__name__}; for a DataFrame, arrays or a path use "
                           "symfall.fit (or symfall.SoftLasso().fit)")


def fit_series(
    series: Series,
    *,
    alpha: float | str | None = None,
    terms: str = "all",
    standardize: bool = False,
    debias: bool = False,
    smooth: tuple[int, int] | None = None,
    split: float | None = None,
    discretisation: str = "paper",
    solver: str = "CLARABEL",
    constraint: str = "none",
) -> Model:
    """Fit the ADE to a validated series and return the model (what the model file stores).

    Parameters
    ----------
    series : Series
        From :func:`symfall.series.read_series` or :func:`symfall.series.series_from_arrays`.
    alpha : float, ``"path"`` or None
        The L1 weight α (≥ 0); None: ``DEFAULT_ALPHA_RATIO`` × α_max; ``"path"``: selected by BIC
        along a log-spaced path (:mod:`symfall.learning.lasso`).
    terms : {"all", "paper"}
        The nine-term library or the paper's four terms (``v``, ``ddv``, ``v*ddv``, ``ddv^2``).
    standardize : bool
        Penalize coefficients of unit-RMS columns.
    debias : bool
        Refit least squares on the selected support.
    smooth : (window, order), optional
        Savitzky–Golay smoothing before differencing (:func:`symfall.series.differences.derivatives`).
    split : float, optional
        Threshold of the two-part split (velocity units); default Otsu's.
    discretisation : {"paper", "consistent"}
        Recorded for the later ε solve (docs/paper.md §3).
    constraint : {"none", "soft-lasso"}
        ``"soft-lasso"``: also require the sample mean of Θb to vanish (m·b = 0, m the column
        means of Θ), the soft Lasso's E ζ = 0 (docs/paper.md §2); recorded as ``fit.constraint``.

    Returns
    -------
    Model
        ``admissible`` False (with ``reason``) when the fit cannot drive the recursion; it is not
        an exception here: the CLI writes the model and then exits with status 3.

    Warns
    -----
    UserWarning
        A non-stationary series; a nine-term fit that keeps terms outside the paper's four (the
        parameters are then the four-term refit's, ``diagnostics.paper_refit``).

    Raises
    ------
    SymfallError
        Bad arguments (unknown terms, discretisation, constraint; not a Series), few samples.
    """
    _require_series(series, "fit_series")
    return _estimate(series, {
        "alpha": alpha, "terms": terms, "standardize": standardize, "debias": debias,
        "smooth": smooth, "split": split, "discretisation": discretisation,
        "solver": solver, "constraint": constraint}).model


def fit(
    data,
    v=None,
    *,
    dt: float | None = None,
    groups=None,
    time_col: str | None = None,
    velocity_col: str | None = None,
    group_col: str | None = None,
    position_col: str | None = None,
    delimiter: str | None = None,
    drop_nonfinite: bool = False,
    resample: bool = True,
    sign: str = "auto",
    max_gap: float | None = None,
    fps: float | None = None,
    scale=None,
    trim=None,
    constraint: str = "none",
    **fit_options,
) -> Model:
    """Fit a series file, arrays or a DataFrame (:func:`symfall.series.frames.series_for_fit`,
    then :func:`fit_series`).

    ``fit(path)`` reads a file (:func:`symfall.series.read_series`; ``time_col``,
    ``velocity_col`` or ``position_col``, ``group_col``, ``delimiter``, ``fps``, ``scale``,
    ``trim`` as there); ``fit(t, v)`` takes the sample times [s] and the velocities;
    ``fit(v, dt=…)`` the velocities and the time step [s]; ``groups`` is one trajectory label
    per sample; ``fit(df, time_col=…, velocity_col=…, group_col=…)`` a DataFrame (or a mapping
    of columns), by default its columns ``t`` and ``v``, else as a file's.  ``constraint``
    (``"none"`` or ``"soft-lasso"``) and the keyword arguments after the reading ones go to
    :func:`fit_series`.  Anything else is refused with a :class:`~symfall.errors.SymfallError`.
    """
    from ..series.frames import series_for_fit

    series = series_for_fit(
        data, v, dt=dt, groups=groups, time_col=time_col, velocity_col=velocity_col,
        group_col=group_col, position_col=position_col, delimiter=delimiter, fps=fps,
        scale=scale, trim=trim, drop_nonfinite=drop_nonfinite, resample=resample, sign=sign,
        max_gap=max_gap)
    return fit_series(series, constraint=constraint, **fit_options)
