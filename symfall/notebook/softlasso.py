r"""``SoftLasso``: the soft-Lasso fit as an estimator in the manner of scikit-learn, and
:func:`fit`, the same fit as one call.

The constructor stores the fit's options (:class:`~symfall.learning.options.FitOptions`: its
signature is read from theirs, so every default is written once) and does nothing else;
:meth:`SoftLasso.fit` reads the data (:func:`symfall.series.frames.series_for_fit`, the reading
options of ``symfall fit`` by the same names), fits the ADE (model-equation) by
:func:`symfall.learning.estimator.estimate` and returns the estimator itself; what the fit
learnt is in attributes whose names end in ``_``.  Before the fit they raise
:class:`NotFittedError` (a :class:`~symfall.errors.SymfallError` and an ``AttributeError``, so
``hasattr(est, "coef_")`` is False).

>>> import symfall                                                      # doctest: +SKIP
>>> est = symfall.SoftLasso().fit(df, time_col="t", velocity_col="v", group_col="drop")
>>> print(est.summary())                                                # doctest: +SKIP
>>> v = est.simulate(2000, seed=1)                                      # doctest: +SKIP
>>> f = est.forecast(steps=10)                                          # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import os
from pathlib import Path

import numpy as np

from ..errors import SymfallError
from ..inputs import command_inputs, note_input
from ..learning.options import FitOptions, READING_OPTIONS, split_options
from ..model import SCHEMA, Model, save_model
from ..series.frames import series_for_fit
from ..vocabulary import MATCH_DRIVES

__all__ = ["SoftLasso", "NotFittedError", "FITTED_ATTRIBUTES", "SUPERPOSITIONS", "fit"]

#: The attributes :meth:`SoftLasso.fit` sets.
FITTED_ATTRIBUTES: tuple[str, ...] = (
    "coef_", "params_", "parts_", "diagnostics_", "model_", "series_", "admissible_",
    "n_samples_", "velocity_unit_", "tracking_noise_", "intervals_")
#: How the mixture of :meth:`SoftLasso.simulate` is built (Example 2, Example 1).
SUPERPOSITIONS: tuple[str, ...] = ("moment-matched", "rule-of-thumb")

#: The constructor's parameters and defaults: the fit's options (written once, in FitOptions).
_PARAMS: dict = {f.name: f.default for f in dataclasses.fields(FitOptions)
                 if not f.name.startswith("_")}


class NotFittedError(SymfallError, AttributeError):
    """An attribute or method of a :class:`SoftLasso` used before :meth:`SoftLasso.fit`."""


class SoftLasso:
    r"""The soft-Lasso model of a falling ball, fitted to a velocity (or position) series.

    Parameters
    ----------
    terms, alpha, constraint, tracking_noise, smooth, standardize, debias, split,
    discretisation, solver, replicates, seed
        The fit's options, with the defaults of :class:`~symfall.learning.options.FitOptions`
        (the paper's four terms by least squares with E ζ = 0, the tracking noise estimated
        from the series, :data:`~symfall.vocabulary.DEFAULT_REPLICATES` bootstrap replicates
        of the intervals, seed :data:`~symfall.vocabulary.DEFAULT_SEED`).

    Attributes
    ----------
    coef_ : dict
        Coefficient b_j of each fitted term in Σ b_j θ_j = 0 (β9 = b(``ddv^2``) = 1).
    params_ : pandas.Series
        v̄ [velocity], σ² [velocity²], λ [1/step], ω² [1/step²], c [velocity], d [1], k² [1],
        ε [1], of dtype float64 (NaN for a parameter the fit has none of, as c and d on the
        admissible boundary); a dict (None for those) without pandas.
    intervals_ : dict or None
        The model file's ``intervals`` (95 %, carrying the noise level's uncertainty).
    tracking_noise_ : dict
        The tracking-noise model (observed where, the level σ and its s.e., its share of E v''²).
    parts_ : dict
        The two-part split (threshold, weight w, m1, var1, m2, var2, range1, range2, chain).
    diagnostics_ : dict
        Stationarity tests and the fit's diagnostics (docs/model-file.md).
    model_ : symfall.Model
        The model, as ``symfall fit`` writes it.
    series_ : symfall.Series
        The validated series that was fitted (time [s], velocity [``velocity_unit_``]).
    admissible_ : bool
        Whether the model can drive the recursion (newmain).
    n_samples_ : int
        Samples fitted.
    velocity_unit_ : str
        Unit of v (``"unknown"`` unless the names, ``unit`` or ``scale`` say).
    """

    def __init__(self, **params):
        unknown = sorted(set(params) - set(_PARAMS))
        if unknown:
            raise TypeError(f"SoftLasso() got an unexpected keyword argument {unknown[0]!r}; "
                            f"its parameters are {', '.join(_PARAMS)}")
        for name, default in _PARAMS.items():
            setattr(self, name, params.get(name, default))

    __init__.__signature__ = inspect.Signature(  # scikit-learn reads the parameters from here
        [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
        + [inspect.Parameter(k, inspect.Parameter.KEYWORD_ONLY, default=v)
           for k, v in _PARAMS.items()])

    # ---- scikit-learn's parameter protocol ----------------------------------------------
    def get_params(self, deep: bool = True) -> dict:
        """The constructor's parameters, by name (``deep`` is accepted and has no effect)."""
        return {name: getattr(self, name) for name in _PARAMS}

    def set_params(self, **params) -> "SoftLasso":
        """Set constructor parameters by name; returns the estimator (an unknown name is
        refused).  A fitted estimator keeps its fit until the next :meth:`fit`."""
        unknown = sorted(set(params) - set(_PARAMS))
        if unknown:
            raise SymfallError(f"SoftLasso has no parameter {unknown[0]!r}; parameters are "
                               f"{', '.join(_PARAMS)}")
        for name, value in params.items():
            setattr(self, name, value)
        return self

    def options(self) -> FitOptions:
        """The parameters as the fit's checked :class:`~symfall.learning.options.FitOptions`."""
        return FitOptions(**self.get_params()).checked()

    def __repr__(self) -> str:
        changed = [f"{k}={v!r}" for k, v in self.get_params().items() if v != _PARAMS[k]
                   or type(v) is not type(_PARAMS[k])]
        return f"SoftLasso({', '.join(changed)})"

    def _repr_html_(self) -> str:
        """The estimator in a notebook: its parameters, and the fit's summary once fitted."""
        from .result_tables import estimator_html

        return estimator_html(self)

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        if name in FITTED_ATTRIBUTES:
            raise NotFittedError(f"this SoftLasso is not fitted yet: call fit(...) before using "
                                 f"{name}")
        raise AttributeError(f"'SoftLasso' object has no attribute {name!r}")

    def _check_fitted(self, what: str) -> None:
        if "model_" not in self.__dict__:
            raise NotFittedError(f"this SoftLasso is not fitted yet: call fit(...) before {what}")

    # ---- the fit --------------------------------------------------------------------------
    def fit(self, data, v=None, *, dt=None, groups=None, position: bool = False,
            **reading) -> "SoftLasso":
        """Fit the model to a series; returns ``self``.

        Parameters
        ----------
        data : array-like, pandas Series, DataFrame, mapping of columns, str or path-like
            The velocities (positions with ``position=True``), a table, or a file.
        v : array-like, optional
            Arrays: ``fit(t, v)`` with ``data`` the sample times [s], or ``fit(v, dt=…)``.
        dt : float, optional
            The time step [s] of arrays without times.
        groups : array-like, optional
            One trajectory (drop) label per sample of arrays.
        position : bool
            Arrays of positions: the velocity is their central difference per trajectory.
        **reading
            The reading options of ``symfall fit`` by the same names: ``time_col``,
            ``velocity_col`` or ``position_col``, ``group_col``, ``fps`` (frames per second:
            the time counts frames), ``scale`` (``"0.0125cm"``: one pixel is 0.0125 cm),
            ``mpp`` (trackpy's microns per pixel: ``scale`` in µm; with neither column named,
            the positions are the column ``y``), ``unit``, ``trim``, ``sign``, ``resample``,
            ``drop_nonfinite``, ``max_gap``, ``delimiter``.

        Warns
        -----
        UserWarning
            A non-stationary series; a flipped sign; a resampled series (as ``symfall fit``).
        """
        from ..learning.estimator import estimate

        options = self.options()
        series = series_for_fit(data, v, dt=dt, groups=groups, position=position,
                                **_reading(reading))
        result = estimate(series, options)
        self._set_fitted(series, result)
        return self

    def _set_fitted(self, series, result) -> None:
        model = result.model
        for name in FITTED_ATTRIBUTES:
            self.__dict__.pop(name, None)
        self._fit_result, self._mixtures = result, {}
        self.series_, self.model_ = series, model
        self.coef_ = {term: float(model.fit["coefficients"][term]) for term in model.fit["terms"]}
        self.parts_ = dict(model.parts)
        self.diagnostics_ = dict(model.diagnostics)
        self.admissible_ = bool(model.admissible)
        self.n_samples_ = series.n
        self.velocity_unit_ = series.velocity_unit
        self.tracking_noise_ = dict(model.extra.get("tracking_noise") or {})
        self.intervals_ = model.extra.get("intervals")

    @property
    def params_(self):
        """The parameters as a float pandas Series (a dict when pandas is not installed)."""
        self._check_fitted("params_")
        from .result_tables import PARAMETER_NAMES, as_series

        return as_series({k: self.model_.params.get(k) for k in PARAMETER_NAMES}, "params")

    # ---- results --------------------------------------------------------------------------
    def summary(self):
        """The fit in the manner of statsmodels (a :class:`~symfall.notebook.result_tables.Summary`:
        ``print`` it, or ``as_text()``, ``as_html()``; a notebook shows its HTML): the data and
        the fit, the tracking-noise model, the coefficients and the paper's β, the parameters
        with their units and 95 % intervals (which carry the noise level's uncertainty), what
        the data do not determine, the diagnostics."""
        from .result_tables import Summary

        self._check_fitted("summary()")
        return Summary(self.model_, self.series_)

    def conf_int(self, alpha: float = 0.05):
        """The (1 − ``alpha``) intervals of the model's parameters as a pandas DataFrame
        (columns ``lower``, ``upper``; a dict without pandas): for the likelihood's model
        (the default) estimate ± z se of ε, ω² + ελ, ω², k², λ, φ1, φ2, σ_u² (ω² and k² on the
        admissible boundary: their 95 % profile interval, at alpha = 0.05 only); for the
        paper's estimator's (``estimator="paper"``) the quantiles of the bootstrap replicates
        of ω², c, d, k², λ, ε."""
        from .result_tables import PARAMETER_NAMES, as_frame

        self._check_fitted("conf_int()")
        if not (isinstance(alpha, float) and 0.0 < alpha < 1.0):
            raise SymfallError(f"alpha must be a number in (0, 1), got {alpha!r}")
        if self.model_.extra.get("estimator") == "likelihood":
            from .result_tables import likelihood_conf_int

            return likelihood_conf_int(self.model_, alpha)
        samples = self._fit_result.samples
        if not samples:
            raise SymfallError("no intervals: the fit is not admissible or was made with "
                               "replicates=0")
        out = {}
        for name in PARAMETER_NAMES:
            x = samples.get(name)
            if x is None or x.size < 10:
                continue
            lo, hi = np.quantile(x, [alpha / 2, 1 - alpha / 2])
            out[name] = (float(lo), float(hi))
        return as_frame(out)

    def velocity_frame(self):
        """The velocity read (pandas DataFrame indexed by group and time [s]; columns ``v``
        [velocity unit] and, for positions, ``position``)."""
        from .result_tables import velocity_frame

        self._check_fitted("velocity_frame()")
        return velocity_frame(self.series_)

    def matched(self, family: str = "uniform", superposition: str = "moment-matched",
                supports=None, drive: str = "iid", kappa: float | None = None, *,
                noise: str | None = None) -> Model:
        """The model with its ``mixture`` (what ``symfall match`` writes): the two-part
        superposition of ``family`` matched to the data's parts (``"moment-matched"``,
        Example 2) or on fixed supports (``"rule-of-thumb"``, Example 1; ``supports`` default
        the parts' observed ranges ``range1``, ``range2``), and its ε (epsilonequation).

        ``drive="markov"`` (beyond the paper, docs/paper.md §7): the part of each draw follows
        the two-state chain of persistence κ (dimensionless; default the fit's
        ``parts_["chain"]["kappa"]``, estimated from the data), ε from the generalised ε
        equation; ``"semi-markov"``: the explicit-duration chain of the fit's dwell laws
        ``parts_["dwell"]`` (the weight its stationary share); ``"memory"``: the two-state
        chain of the likelihood's drive memory (κ and r fitted with the recursion and the
        tracking noise, :mod:`symfall.mixtures.memory_drive`); ``"iid"`` (default) is the paper's
        model (``kappa`` is the two-state chain's only).  ``noise=``, the keyword's old name,
        still works and warns (one release)."""
        from ..mixtures.matching import mixture_for_model

        self._check_fitted("matched()")
        drive = _drive(drive, noise)
        if superposition not in SUPERPOSITIONS:
            raise SymfallError(f"unknown superposition {superposition!r}; choose one of "
                               f"{', '.join(SUPERPOSITIONS)}")
        if superposition == "rule-of-thumb" and supports is None:
            supports = (tuple(self.parts_["range1"]), tuple(self.parts_["range2"]))
        if drive not in MATCH_DRIVES:
            raise SymfallError(f"unknown drive {drive!r}; choose one of "
                               f"{', '.join(MATCH_DRIVES)}")
        if drive != "markov" and kappa is not None:
            raise SymfallError("kappa is the regime-switching drive's: give drive=\"markov\"")
        key = (family, superposition, None if supports is None else
               tuple(tuple(float(x) for x in s) for s in supports), drive,
               None if kappa is None else float(kappa))
        if key not in self._mixtures:
            self._mixtures[key] = mixture_for_model(self.model_, family, supports=supports,
                                                    where="the fit", noise=drive, kappa=kappa)
        return self._mixtures[key]

    def simulate(self, steps: int, *, seed, family: str = "uniform",
                 superposition: str = "moment-matched", trajectories: int = 1, supports=None,
                 burn_in: int = 0, backend: str = "c", drive: str = "iid",
                 kappa: float | None = None, noise: str | None = None) -> np.ndarray:
        """Simulate the recursion (newmain) of the fitted model under a matched mixture.

        The mixture is :meth:`matched` (``family``, ``superposition``, ``supports``, ``drive``:
        ``"iid"``, the paper's, ``"markov"``, the regime-switching noise whose chain is the
        fit's ``parts_["chain"]`` unless ``kappa`` is given, or ``"semi-markov"``, the
        explicit-duration chain of the fit's ``parts_["dwell"]``); then :func:`symfall.simulate`.
        Time is in steps (one step = one sample of the data, dt seconds), velocities in the
        data's unit.  Returns shape (``steps``,) for one trajectory,
        (``trajectories``, ``steps``) for several; the same ``seed`` gives the same numbers.
        """
        from ..patterns.fused import simulate

        self._check_fitted("simulate()")
        if not (isinstance(trajectories, (int, np.integer)) and trajectories >= 1):
            raise SymfallError(f"trajectories must be an integer >= 1, got {trajectories!r}")
        model = self.matched(family, superposition, supports, drive=_drive(drive, noise),
                             kappa=kappa)
        out = simulate(model, steps=steps, seed=seed, backend=backend, burn_in=burn_in,
                       trajectories=None if trajectories == 1 else int(trajectories))
        return np.asarray(out)

    def forecast(self, data=None, *, steps: int = 1) -> np.ndarray:
        """The fitted model's forecast of the observed velocity, 1 … ``steps`` steps ahead of
        every origin: shape (n, ``steps``), row i, column h − 1 the velocity h steps after
        sample i given its trajectory up to sample i [the data's unit].  The model's Kalman
        filter (:func:`symfall.learning.kalman.forecast`): the recursion (φ1, φ2, the drive's
        σ_u² and memory κ, r) under the tracking noise σ, around v̄.  ``data``: the fitted
        series (default), another :class:`~symfall.series.Series` read the same way, or
        arrays of velocities one step (dt) apart."""
        from ..learning.kalman import forecast

        self._check_fitted("forecast()")
        return forecast(self.model_, self.series_ if data is None else data, steps)

    def predict(self, data=None, *, steps: int = 1) -> np.ndarray:
        """The ``steps``-ahead prediction aligned with the data, as statsmodels' ``predict``:
        element i predicts sample i from its trajectory up to sample i − ``steps`` (NaN for a
        trajectory's first ``steps`` samples); shape (n,), the data's unit (:meth:`forecast`)."""
        from ..learning.kalman import predict

        self._check_fitted("predict()")
        return predict(self.model_, self.series_ if data is None else data, steps)

    def plot(self, *, steps: int | None = None, seed: int = 0, family: str = "uniform",
             superposition: str = "moment-matched", drive: str = "iid",
             noise: str | None = None):
        """A matplotlib Figure: the data (one colour per drop, with a legend) above a simulation
        on the same time axis [s] (``drive``: ``"iid"``, the paper's, or ``"markov"``, the
        regime-switching drive) and both histograms, when the fit is simulable; else the data
        and the fitted (v, v'') curve.  Nothing touches pyplot's state (safe under Agg)."""
        from .plots import fit_figure

        self._check_fitted("plot()")
        drive = _drive(drive, noise)
        simulation, why = None, None
        if self.admissible_:
            try:
                n = int(steps) if steps is not None else min(self.n_samples_, 20000)
                simulation = self.simulate(n, seed=seed, family=family,
                                           superposition=superposition, drive=drive)
            except SymfallError as exc:
                why = str(exc)
        else:
            why = self.model_.reason
        return fit_figure(self.series_, self.model_, self._fit_result.derivatives, simulation,
                          why, drive)

    def save(self, path: str | os.PathLike, *, family: str | None = None,
             superposition: str = "moment-matched", overwrite: bool = False,
             drive: str = "iid", kappa: float | None = None,
             noise: str | None = None) -> Path:
        """Write the model file (symfall.model/1) through :func:`symfall.model.save_model`.

        With ``family`` the model is saved with its mixture (:meth:`matched`, with ``drive`` and
        ``kappa`` as there), ready for ``symfall simulate``.  As the command line does, the fitted data file is never
        replaced, nor a directory or special file; and an existing file that is not a symfall
        model file is refused unless ``overwrite=True``.  Returns the path written.
        """
        self._check_fitted("save()")
        drive = _drive(drive, noise)
        if family is None and (drive != "iid" or kappa is not None):
            raise SymfallError("drive and kappa choose the mixture's drive: give family= too")
        model = self.model_ if family is None else self.matched(family, superposition,
                                                                drive=drive, kappa=kappa)
        _check_replaceable(Path(path), overwrite)
        with command_inputs():
            if self.series_.path:
                note_input(self.series_.path)
            return save_model(model, path)


def _drive(drive: str, noise: str | None) -> str:
    """``drive``, or the deprecated keyword ``noise`` (its old name) with a FutureWarning."""
    if noise is None:
        return drive
    import warnings

    warnings.warn("noise= is deprecated and will be removed in the next release; use drive= "
                  "(\"noise\" is the tracking noise everywhere else)", FutureWarning,
                  stacklevel=3)
    return noise


def _check_replaceable(path: Path, overwrite: bool) -> None:
    """Refuse to replace an existing regular file that is not a symfall model file."""
    if overwrite or not path.is_file():
        return
    try:
        ok = path.stat().st_size < (64 << 20)  # a model file is a few kB
        obj = json.loads(path.read_bytes().decode("utf-8-sig")) if ok else None
        ok = isinstance(obj, dict) and obj.get("schema") == SCHEMA
    except (OSError, ValueError, RecursionError):
        ok = False
    if not ok:
        raise SymfallError(f"cannot write {path}: it exists and is not a symfall model file; "
                           "name a new file or pass overwrite=True")


def _reading(reading: dict) -> dict:
    """The reading options (:data:`~symfall.learning.options.READING_OPTIONS` and trackpy's
    ``mpp``, microns per pixel); an unknown name is refused."""
    reading = dict(reading)
    mpp = reading.pop("mpp", None)
    unknown = sorted(set(reading) - set(READING_OPTIONS))
    if unknown:
        raise SymfallError(f"fit: unknown reading option {unknown[0]!r}; the reading options are "
                           f"{', '.join(READING_OPTIONS + ('mpp',))}")
    if mpp is not None:  # read by the one reading door (symfall.series.frames.series_for_fit)
        reading["mpp"] = mpp
    return reading


def fit(data, v=None, **options) -> Model:
    """Fit a series file, arrays or a DataFrame and return the :class:`~symfall.model.Model`:
    ``SoftLasso(**fit options).fit(data, v, **reading options).model_`` (the options by the
    names of :class:`SoftLasso` and :meth:`SoftLasso.fit`, which are ``symfall fit``'s).

    ``fit(path)`` reads a file; ``fit(t, v)`` takes sample times [s] and velocities;
    ``fit(v, dt=…)`` the velocities and the time step [s]; ``fit(df, time_col=…,
    velocity_col=…, group_col=…)`` a DataFrame.  Anything else is refused with a
    :class:`~symfall.errors.SymfallError`.
    """
    array_keys = {k: options.pop(k) for k in ("dt", "groups", "position") if k in options}
    reading, fitting = split_options({k: x for k, x in options.items() if k != "mpp"})
    if "mpp" in options:
        reading["mpp"] = options["mpp"]
    return SoftLasso(**fitting).fit(data, v, **array_keys, **reading).model_
