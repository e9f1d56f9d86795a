r"""``SoftLasso``: the soft-Lasso fit as an estimator in the manner of scikit-learn.

The constructor stores its parameters and does nothing else (:meth:`SoftLasso.get_params`,
:meth:`SoftLasso.set_params`); :meth:`SoftLasso.fit` reads the data
(:func:`symfall.series.frames.series_from_data`), fits the ADE (model-equation) by
:func:`symfall.learning.estimator.estimate` and returns the estimator itself; what the fit
learnt is in attributes whose names end in ``_``.  Before the fit they raise
:class:`NotFittedError` (a :class:`~symfall.errors.SymfallError` and an ``AttributeError``, so
``hasattr(est, "coef_")`` is False).

>>> import symfall                                                      # doctest: +SKIP
>>> est = symfall.SoftLasso(terms="paper", alpha=0).fit(df, t="t", v="v", groups="drop")
>>> print(est.summary(ci=True))                                         # doctest: +SKIP
>>> v = est.simulate(2000, seed=1)                                      # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SymfallError
from ..io import command_inputs, note_input
from ..model import SCHEMA, Model, save_model
from ..series.differences import parse_smooth
from ..series.frames import series_from_data

__all__ = ["SoftLasso", "NotFittedError", "FITTED_ATTRIBUTES", "SUPERPOSITIONS"]

#: The attributes :meth:`SoftLasso.fit` sets.
FITTED_ATTRIBUTES: tuple[str, ...] = (
    "coef_", "params_", "parts_", "diagnostics_", "model_", "series_", "admissible_",
    "n_samples_", "velocity_unit_")
#: How the mixture of :meth:`SoftLasso.simulate` is built (Example 2, Example 1).
SUPERPOSITIONS: tuple[str, ...] = ("moment-matched", "rule-of-thumb")

_PARAMS: dict[str, Any] = {
    "terms": "paper", "alpha": None, "smooth": None, "trim": None, "constraint": "none",
    "standardize": False, "debias": False, "split": None, "discretisation": "paper",
    "sign": "auto", "resample": True, "drop_nonfinite": False, "max_gap": None,
    "solver": "CLARABEL",
}


class NotFittedError(SymfallError, AttributeError):
    """An attribute or method of a :class:`SoftLasso` used before :meth:`SoftLasso.fit`."""


class SoftLasso:
    r"""The soft-Lasso model of a falling ball, fitted to a velocity (or position) series.

    Parameters
    ----------
    terms : {"paper", "all"}
        The paper's four terms ``v``, ``ddv``, ``v*ddv``, ``ddv^2`` of the compressed model, or
        the nine-term quadric library (model-equation).
    alpha : float, "path" or None
        The L1 weight α ≥ 0 (0: least squares); None: a fixed fraction of α_max; ``"path"``: by
        BIC along a path (:mod:`symfall.learning.lasso`).
    smooth : None, "auto", "W,O" or (window, order)
        Savitzky–Golay smoothing of v before differencing (:mod:`symfall.series.differences`).
    trim : None, "auto" or float
        The start of each trajectory dropped: the release transient found from the data
        (``"auto"``, :mod:`symfall.series.trimming`) or that many seconds.
    constraint : {"none", "soft-lasso"}
        ``"soft-lasso"`` also requires E ζ = 0 (m·b = 0; docs/paper.md §2).
    standardize, debias, split, discretisation, solver
        As for :func:`symfall.learning.estimator.fit_series`.
    sign, resample, drop_nonfinite, max_gap
        As for :func:`symfall.series.read_series`.

    Attributes (after :meth:`fit`)
    ------------------------------
    coef_ : dict
        Coefficient b_j of each fitted term in Σ b_j θ_j = 0 (β9 = b(``ddv^2``) = 1).
    params_ : dict
        v̄ [velocity], σ² [velocity²], λ [1/step], ω² [1/step²], c [velocity], d [1], k² [1]
        (keys ``vbar``, ``sigma2``, ``lam``, ``omega2``, ``c``, ``d``, ``k2``; None when the fit
        is not admissible).
    parts_ : dict
        The two-part split (threshold, weight w, m1, var1, m2, var2, range1, range2).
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

    def __init__(self, terms: str = "paper", alpha=None, smooth=None, trim=None,
                 constraint: str = "none", standardize: bool = False, debias: bool = False,
                 split: float | None = None, discretisation: str = "paper", sign: str = "auto",
                 resample: bool = True, drop_nonfinite: bool = False, max_gap=None,
                 solver: str = "CLARABEL"):
        self.terms = terms
        self.alpha = alpha
        self.smooth = smooth
        self.trim = trim
        self.constraint = constraint
        self.standardize = standardize
        self.debias = debias
        self.split = split
        self.discretisation = discretisation
        self.sign = sign
        self.resample = resample
        self.drop_nonfinite = drop_nonfinite
        self.max_gap = max_gap
        self.solver = solver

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

    def __repr__(self) -> str:
        changed = [f"{k}={v!r}" for k, v in self.get_params().items() if v != _PARAMS[k]
                   or type(v) is not type(_PARAMS[k])]
        return f"SoftLasso({', '.join(changed)})"

    def __getattr__(self, name: str):
        if name in FITTED_ATTRIBUTES:
            raise NotFittedError(f"this SoftLasso is not fitted yet: call fit(...) before using "
                                 f"{name}")
        raise AttributeError(f"'SoftLasso' object has no attribute {name!r}")

    def _check_fitted(self, what: str) -> None:
        if "model_" not in self.__dict__:
            raise NotFittedError(f"this SoftLasso is not fitted yet: call fit(...) before {what}")

    # ---- the fit --------------------------------------------------------------------------
    def fit(self, data, t=None, *, v=None, dt=None, groups=None, position: bool = False,
            scale=None, fps=None, unit: str | None = None) -> "SoftLasso":
        """Fit the model to a series; returns ``self``.

        Parameters
        ----------
        data : array-like, pandas Series, DataFrame, mapping of columns, str or path-like
            The velocities (positions with ``position=True``), a table, or a file.
        t : array-like or str, optional
            Sample times [s] for arrays; the time column's name for a table or a file.
        v : str, optional
            The velocity (or position) column of a table or a file.
        dt : float, optional
            The time step [s] when there is no time.
        groups : array-like or str, optional
            One trajectory (drop) label per sample, or the group column's name.
        position : bool
            The values are positions: the velocity is their central difference per trajectory.
        scale : str or (float, str), optional
            Length of one position unit with its unit (``"0.0125cm"``: one pixel is
            0.0125 cm; the velocity is then in cm/s).
        fps : float, optional
            Frames per second: the time counts frames (without a time, dt = 1/fps).
        unit : str, optional
            The velocity unit (``"cm/s"``; for positions the length unit, ``"px"``, ``"mm"``)
            of arrays or a DataFrame whose names do not say it.

        Warns
        -----
        UserWarning
            A non-stationary series; a flipped sign; a resampled series (as ``symfall fit``).
        """
        from ..learning.estimator import estimate

        series = series_from_data(
            data, t, v=v, dt=dt, groups=groups, position=position, scale=scale, fps=fps,
            unit=unit, trim=self.trim, drop_nonfinite=self.drop_nonfinite,
            resample=self.resample, sign=self.sign, max_gap=self.max_gap)
        smooth = parse_smooth(self.smooth) if isinstance(self.smooth, str) else self.smooth
        result = estimate(series, alpha=self.alpha, terms=self.terms,
                          standardize=self.standardize, debias=self.debias, smooth=smooth,
                          split=self.split, discretisation=self.discretisation,
                          solver=self.solver, constraint=self.constraint)
        model = result.model
        for name in FITTED_ATTRIBUTES:
            self.__dict__.pop(name, None)
        self._fit_result, self._mixtures = result, {}
        self.series_, self.model_ = series, model
        self.coef_ = {term: float(model.fit["coefficients"][term]) for term in model.fit["terms"]}
        self.params_ = {k: model.params.get(k) for k in ("vbar", "sigma2", "lam", "omega2", "c",
                                                         "d", "k2")}
        self.parts_ = dict(model.parts)
        self.diagnostics_ = dict(model.diagnostics)
        self.admissible_ = bool(model.admissible)
        self.n_samples_ = series.n
        self.velocity_unit_ = series.velocity_unit
        return self

    # ---- results --------------------------------------------------------------------------
    def summary(self, ci: bool = False, *, replicates: int = 200, seed: int = 0) -> str:
        """A text table of the fit in the manner of statsmodels: the data, the coefficients
        (and the paper's β), the parameters with their units, the diagnostics.

        ``ci=True`` adds 95 % moving-block bootstrap intervals of β and of ω², c, d
        (:func:`symfall.learning.bootstrap.coefficient_intervals`; ``replicates`` resamples drawn
        from PCG64(``seed``), so the same seed gives the same intervals).
        """
        from .tables import summary_table

        self._check_fitted("summary()")
        intervals = None
        if ci:
            intervals = self.intervals(replicates=replicates, seed=seed)
        return summary_table(self.model_, self.series_, intervals)

    def intervals(self, *, replicates: int = 200, seed: int = 0) -> dict:
        """The bootstrap intervals of :meth:`summary` (``rows``: β and ω², c, d with
        ``estimate``, ``lo``, ``hi``, ``se``; ``block_length`` in samples; ``method``)."""
        from ..learning.bootstrap import coefficient_intervals

        self._check_fitted("intervals()")
        if not (isinstance(replicates, (int, np.integer)) and replicates >= 10):
            raise SymfallError(f"replicates must be an integer >= 10, got {replicates!r}")
        if not self.admissible_:
            raise SymfallError(f"the fit is not admissible ({self.model_.reason}): no intervals "
                               "of omega2, c, d")
        rng = np.random.Generator(np.random.PCG64(int(seed)))
        return coefficient_intervals(self.series_, self.model_, int(replicates), rng,
                                     self._fit_result)

    def matched(self, family: str = "uniform", superposition: str = "moment-matched",
                supports=None, noise: str = "iid", kappa: float | None = None) -> Model:
        """The model with its ``mixture`` (what ``symfall match`` writes): the two-part
        superposition of ``family`` matched to the data's parts (``"moment-matched"``,
        Example 2) or on fixed supports (``"rule-of-thumb"``, Example 1; ``supports`` default
        the parts' observed ranges ``range1``, ``range2``), and its ε (epsilonequation).

        ``noise="markov"`` (beyond the paper, docs/paper.md §7): the part of each draw follows
        the two-state chain of persistence κ (dimensionless; default the fit's
        ``parts_["chain"]["kappa"]``, estimated from the data), ε from the generalised ε
        equation; ``"iid"`` (default) is the paper's model (``kappa`` must then be None)."""
        from ..mixtures.matching import mixture_for_model

        self._check_fitted("matched()")
        if superposition not in SUPERPOSITIONS:
            raise SymfallError(f"unknown superposition {superposition!r}; choose one of "
                               f"{', '.join(SUPERPOSITIONS)}")
        if superposition == "rule-of-thumb" and supports is None:
            supports = (tuple(self.parts_["range1"]), tuple(self.parts_["range2"]))
        if noise not in ("iid", "markov"):
            raise SymfallError(f"unknown noise {noise!r}; choose iid or markov")
        if noise == "iid" and kappa is not None:
            raise SymfallError("kappa is the regime-switching noise's: give noise=\"markov\"")
        key = (family, superposition, None if supports is None else
               tuple(tuple(float(x) for x in s) for s in supports), noise,
               None if kappa is None else float(kappa))
        if key not in self._mixtures:
            self._mixtures[key] = mixture_for_model(self.model_, family, supports=supports,
                                                    where="the fit", noise=noise, kappa=kappa)
        return self._mixtures[key]

    def simulate(self, steps: int, *, seed, family: str = "uniform",
                 superposition: str = "moment-matched", trajectories: int = 1, supports=None,
                 burn_in: int = 0, backend: str = "c", noise: str = "iid",
                 kappa: float | None = None) -> np.ndarray:
        """Simulate the recursion (newmain) of the fitted model under a matched mixture.

        The mixture is :meth:`matched` (``family``, ``superposition``, ``supports``, ``noise``:
        ``"iid"``, the paper's, or ``"markov"``, the regime-switching noise whose chain is the
        fit's ``parts_["chain"]`` unless ``kappa`` is given); then :func:`symfall.simulate`.
        Time is in steps (one step = one sample of the data, dt seconds), velocities in the
        data's unit.  Returns shape (``steps``,) for one trajectory,
        (``trajectories``, ``steps``) for several; the same ``seed`` gives the same numbers.
        """
        from ..patterns.fused import simulate

        self._check_fitted("simulate()")
        if not (isinstance(trajectories, (int, np.integer)) and trajectories >= 1):
            raise SymfallError(f"trajectories must be an integer >= 1, got {trajectories!r}")
        model = self.matched(family, superposition, supports, noise=noise, kappa=kappa)
        out = simulate(model, steps=steps, seed=seed, backend=backend, burn_in=burn_in,
                       trajectories=None if trajectories == 1 else int(trajectories))
        return np.asarray(out)

    def plot(self, *, steps: int | None = None, seed: int = 0, family: str = "uniform",
             superposition: str = "moment-matched"):
        """A matplotlib Figure: the data beside a simulation of the same length (and their
        histograms) when the fit is simulable, else the data and the fitted (v, v'') curve.
        Nothing touches pyplot's state (safe under Agg, no ``plt.show``)."""
        from .plots import fit_figure

        self._check_fitted("plot()")
        simulation, why = None, None
        if self.admissible_:
            try:
                n = int(steps) if steps is not None else min(self.n_samples_, 20000)
                simulation = self.simulate(n, seed=seed, family=family,
                                           superposition=superposition)
            except SymfallError as exc:
                why = str(exc)
        else:
            why = self.model_.reason
        return fit_figure(self.series_, self.model_, self._fit_result.derivatives, simulation,
                          why)

    def save(self, path: str | os.PathLike, *, family: str | None = None,
             superposition: str = "moment-matched", overwrite: bool = False,
             noise: str = "iid", kappa: float | None = None) -> Path:
        """Write the model file (symfall.model/1) through :func:`symfall.model.save_model`.

        With ``family`` the model is saved with its mixture (:meth:`matched`, with ``noise`` and
        ``kappa`` as there), ready for ``symfall simulate``.  As the command line does, the fitted data file is never
        replaced, nor a directory or special file; and an existing file that is not a symfall
        model file is refused unless ``overwrite=True``.  Returns the path written.
        """
        self._check_fitted("save()")
        if family is None and (noise != "iid" or kappa is not None):
            raise SymfallError("noise and kappa choose the mixture's noise: give family= too")
        model = self.model_ if family is None else self.matched(family, superposition,
                                                                noise=noise, kappa=kappa)
        _check_replaceable(Path(path), overwrite)
        with command_inputs():
            if self.series_.path:
                note_input(self.series_.path)
            return save_model(model, path)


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
