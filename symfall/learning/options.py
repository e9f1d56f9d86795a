r"""The fit's options, written once: :class:`FitOptions` and the reading options' names.

Every way in (``symfall fit``, ``symfall report``, :func:`symfall.fit`, :class:`symfall.SoftLasso`)
takes these names with these defaults; the defaults are the paper's method (docs/paper.md §2):
the four terms v, v'', v v'', v''² by least squares (α = 0) with β9 = 1 and the soft Lasso's
E ζ = 0, on plain differences, with the moments corrected for white tracking noise whose level
is estimated from the series (``tracking_noise="auto"``, :mod:`symfall.series.noise`).  The
nine-term Lasso is ``terms="all"`` (with its default penalty, or ``alpha=`` a number or
``"path"``); ``tracking_noise="none"``, ``constraint="none"`` is the plain estimator.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ..errors import SymfallError
from ..vocabulary import DEFAULT_REPLICATES, DEFAULT_SEED, DISCRETISATIONS

__all__ = ["FitOptions", "READING_OPTIONS", "TERM_SET_NAMES", "CHAINS", "NOT_ESTIMATED",
           "ESTIMATORS", "VELOCITY_FROM", "split_options"]

#: The estimators of the model (:attr:`FitOptions.estimator`; symfall.learning.estimators).
ESTIMATORS: tuple[str, ...] = ("likelihood", "paper")
#: How a velocity column was made (:attr:`FitOptions.velocity_from`).
VELOCITY_FROM: tuple[str, ...] = ("auto", "measured", "positions")

#: The regimes' chains the fit can record (:attr:`FitOptions.chain`).
CHAINS: tuple[str, ...] = ("markov", "semi-markov", "none")
#: Why a fit with ``chain="none"`` has no regimes' chain (``parts.chain_error``).
NOT_ESTIMATED = "not estimated: the fit was made with --chain none (chain='none')"
#: The term sets (:data:`symfall.learning.library.TERM_SETS`).
TERM_SET_NAMES: tuple[str, ...] = ("paper", "all")

#: The series reader's options (:func:`symfall.series.read_series`, the command line's input
#: options): one vocabulary for files, DataFrames and arrays.
READING_OPTIONS: tuple[str, ...] = (
    "time_col", "velocity_col", "position_col", "group_col", "fps", "scale", "trim",
    "delimiter", "drop_nonfinite", "resample", "sign", "max_gap", "split_gaps", "unit")


@dataclass(frozen=True)
class FitOptions:
    """How the ADE is fitted (the defaults are the paper's method).

    Attributes
    ----------
    terms : {"paper", "all"}
        The paper's four terms, or the nine-term quadric library (model-equation).
    alpha : float, "path" or None
        The L1 weight α ≥ 0; None: 0 (least squares) for the four terms, the default penalty
        for the nine (:mod:`symfall.learning.lasso`); ``"path"``: selected by BIC.
    constraint : {"soft-lasso", "none"}
        ``"soft-lasso"``: E ζ = 0 as m·b = 0 (docs/paper.md §2).
    tracking_noise : "auto", "none" or a level with its unit
        The white tracking noise whose effect on the moments is removed: estimated from the
        series (``"auto"``), given (``"0.3px"``, ``"0.004cm"``; ``"0.08cm/s"`` for velocities),
        or none (:mod:`symfall.series.noise`).
    smooth : (window, order) or None
        Savitzky–Golay smoothing before differencing (with ``tracking_noise="none"`` only).
    standardize : bool
        Penalize the coefficients of unit-RMS columns instead of the adaptive weights.
    debias : bool or None
        Refit least squares on the selected support (the selected model's coefficients
        unbiased, as the adaptive Lasso's users expect; on the implicit ADE of
        tests/learning/test_lasso_debias.py the penalised ones are 39–64 % of the true values,
        the refitted ones within 0.11 % at dt 0.01 s, the central differences' error).  None
        (the default): True for a penalised fit (the nine-term Lasso, ``alpha`` the default, a
        number > 0 or ``"path"``), False at α = 0 (least squares already: the paper's four
        terms are unaffected); False keeps the penalised (shrunken) coefficients.  The refit's
        coefficients get 95 % intervals (``intervals.coefficients``).
    split : float, "mixture", "otsu" or None
        The two-part split: a threshold [velocity], or how it is found: ``"mixture"`` (None, the
        default: a two-component Gaussian mixture started from Otsu's threshold) or ``"otsu"``
        (Otsu's threshold alone; :mod:`symfall.series.parts`).
    discretisation : {"paper", "consistent"}
        The soft-Lasso discretisation (docs/paper.md §3), recorded for ε.
    solver : str
        cvxpy's solver of the L1 fit.
    replicates : int
        Bootstrap replicates of the 95 % intervals (0: none).
    seed : int
        Seed of the intervals' bootstrap (PCG64): the same seed, the same intervals.
    chain : {"markov", "semi-markov", "none"}
        The regimes' chains the fit records: ``"markov"`` the two-state chain (``parts.chain``);
        ``"semi-markov"`` that and each part's dwell law from the split's labels, with the test
        of the geometric law against it (``parts.dwell``, :mod:`symfall.learning.dwell_laws`),
        for ``symfall match --drive semi-markov``; ``"none"`` neither (the paper's method alone,
        for fits that need no regimes: the joint chain is most of a fit's time, about 5 s of
        7.5 on 40 000 samples; the report's §8 is then left out, with the reason).
        The default is ``"semi-markov"``: out of sample (the report's §8) the semi-Markov model
        is closer to the shipped benchmark's held-out part than the two-state chain's on every
        row but one, a tie (docs/paper.md §7).
    estimator : {"likelihood", "paper"}
        Whose parameters the model carries (both are fitted and recorded): ``"likelihood"``, the
        recursion fitted by its likelihood with the tracking noise in it, within the paper's
        admissible region (:mod:`symfall.learning.estimators`); ``"paper"``, the paper's ADE,
        completed square and ε equation.
    velocity_from : {"auto", "measured", "positions"}
        How a velocity column was made: measured (white noise on the velocity), or the central
        difference of tracked positions (the positions' noise, correlated −½ at lag 2); ``"auto"``
        reads it the way of higher likelihood and says so.  Positions read as positions need
        ``"auto"`` or ``"positions"``.
    """

    terms: str = "paper"
    alpha: float | str | None = None
    constraint: str = "soft-lasso"
    tracking_noise: object = "auto"
    smooth: tuple | None = None
    standardize: bool = False
    debias: bool | None = None
    split: float | str | None = None
    discretisation: str = "paper"
    solver: str = "CLARABEL"
    replicates: int = DEFAULT_REPLICATES
    seed: int = DEFAULT_SEED
    chain: str = "semi-markov"
    estimator: str = "likelihood"
    velocity_from: str = "auto"
    _checked: bool = field(default=False, repr=False, compare=False)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The options' names, in order (the public fields)."""
        return tuple(f.name for f in dataclasses.fields(cls) if not f.name.startswith("_"))

    def checked(self) -> "FitOptions":
        """The options validated and normalised (one ``SymfallError`` line for a bad one)."""
        if self._checked:
            return self
        from ..series.differences import parse_smooth
        from ..series.noise import parse_tracking_noise
        from .lasso import alpha_mode, constraint_mode

        if self.terms not in TERM_SET_NAMES:
            raise SymfallError(f"unknown term set {self.terms!r}; choose one of "
                               f"{', '.join(TERM_SET_NAMES)}")
        if self.discretisation not in DISCRETISATIONS:
            raise SymfallError(f"unknown discretisation {self.discretisation!r}; choose one of "
                               f"{', '.join(DISCRETISATIONS)}")
        alpha = alpha_mode(self.alpha)
        if alpha == "default" and self.terms == "paper":
            alpha = 0.0
        smooth = self.smooth
        if isinstance(smooth, (tuple, list)) and len(smooth) == 2:
            smooth = f"{smooth[0]},{smooth[1]}"
        smooth = parse_smooth(smooth)
        if smooth == "auto":
            raise SymfallError("smooth auto is gone: the tracking-noise model replaces it "
                               "(tracking noise auto, the default); give WINDOW,ORDER or none")
        noise = parse_tracking_noise(self.tracking_noise)
        if smooth is not None and noise.mode != "none":
            raise SymfallError("smoothing and the tracking-noise correction do not combine (the "
                               "correction is for plain differences): give tracking_noise='none' "
                               "with smooth, or no smooth")
        _check_int(self.replicates, "replicates", 0, allowed=lambda r: r == 0 or r >= 20)
        _check_int(self.seed, "seed", 0)
        split = _split(self.split)
        debias = alpha != 0 if self.debias is None else self.debias
        if not isinstance(debias, bool):
            raise SymfallError(f"debias must be True, False or None, got {self.debias!r}")
        if self.chain not in CHAINS:
            raise SymfallError(f"unknown chain {self.chain!r}; choose one of {', '.join(CHAINS)}")
        if self.estimator not in ESTIMATORS:
            raise SymfallError(f"unknown estimator {self.estimator!r}; choose one of "
                               f"{', '.join(ESTIMATORS)}")
        if self.velocity_from not in VELOCITY_FROM:
            raise SymfallError(f"unknown velocity_from {self.velocity_from!r}; choose one of "
                               f"{', '.join(VELOCITY_FROM)}")
        return dataclasses.replace(self, alpha=alpha, constraint=constraint_mode(self.constraint),
                                   tracking_noise=noise, smooth=smooth, split=split,
                                   debias=debias, _checked=True)

    def to_dict(self) -> dict:
        """The options as the model file records them (``fit.options``)."""
        o = self.checked()
        return {"terms": o.terms, "alpha": o.alpha, "constraint": o.constraint,
                "tracking_noise": o.tracking_noise.text(),
                "smooth": list(o.smooth) if o.smooth else None, "standardize": o.standardize,
                "debias": o.debias, "split": o.split, "discretisation": o.discretisation,
                "replicates": o.replicates, "seed": o.seed, "chain": o.chain,
                "estimator": o.estimator, "velocity_from": o.velocity_from}


def _split(value):
    """The split option: None (the mixture), ``"mixture"``, ``"otsu"`` or a finite velocity."""
    from ..series.parts import SPLIT_METHODS

    if value is None or value == "mixture":
        return None
    if isinstance(value, str):
        if value in SPLIT_METHODS:
            return value
        try:
            value = float(value)
        except ValueError:
            raise SymfallError(f"split must be {', '.join(SPLIT_METHODS)} or a finite velocity, "
                               f"got {value!r}") from None
    if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise SymfallError(f"split must be {', '.join(SPLIT_METHODS)} or a finite velocity, "
                           f"got {value!r}")
    return float(value)


def _check_int(value, name: str, low: int, allowed=None) -> None:
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= low
    if not ok or (allowed is not None and not allowed(value)):
        extra = " (0, or at least 20)" if name == "replicates" else ""
        raise SymfallError(f"{name} must be an integer >= {low}{extra}, got {value!r}")


def split_options(options: dict, where: str = "fit") -> tuple[dict, dict]:
    """(reading options, fit options) of one keyword dictionary; an unknown name is refused."""
    fit_names = set(FitOptions.names())
    unknown = sorted(set(options) - fit_names - set(READING_OPTIONS))
    if unknown:
        raise SymfallError(f"{where}: unknown option {unknown[0]!r}; the options are "
                           f"{', '.join(FitOptions.names() + READING_OPTIONS)}")
    return ({k: v for k, v in options.items() if k in READING_OPTIONS},
            {k: v for k, v in options.items() if k in fit_names})
