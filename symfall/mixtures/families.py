r"""The three velocity distributions of Section 3.1: uniform, Wigner semicircle, triangular.

The paper ("CDFs of the three distributions") puts each on a support (a, b), velocities in the
data's unit:

* uniform:  F_u(v, (a, b)) = (v − a)/(b − a), mean (a + b)/2, variance (b − a)²/12;
* Wigner semicircle, with x = (2v − a − b)/(b − a):
  F_W(v, (a, b)) = 1/2 + arcsin(x)/π + x √(1 − x²)/π, mean (a + b)/2, variance (b − a)²/16;
* triangular with mode c (a ≤ c ≤ b): F_t = (v − a)²/((b − a)(c − a)) for a < v ≤ c and
  1 − (b − v)²/((b − a)(b − c)) for c < v ≤ b, mean (a + b + c)/3, variance
  (a² + b² + c² − ab − ac − bc)/18 (evaluated as the equal ((a − b)² + (a − c)² + (b − c)²)/36,
  free of cancellation far from the origin).

Each is a frozen dataclass of its support (a, b) (and mode) in velocity units; cdf, pdf (the
CasADi derivative of the cdf), mean and variance come from the CasADi expressions of
:mod:`symfall.mixtures.family_expressions`, sampling follows the stream contract of
:mod:`symfall.mixtures.sampling`, and the quantile is a closed form where there is one
(bisection on the cdf for the Wigner family).  Their superpositions:
:mod:`symfall.mixtures.superposition`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import numpy as np

from .family_expressions import PARAM_NAMES, ExpressionNumerics, check_family
from .sampling import part_transform, sample_count
from ..checks import generator, is_finite_number, is_number
from ..errors import SymfallError

__all__ = ["Distribution", "Uniform", "Wigner", "Triangular", "FAMILY_CLASSES",
           "distribution_from_dict", "check_probabilities", "bisect_quantile"]


def check_probabilities(u) -> np.ndarray:
    """``u`` as a float array of probabilities, each finite and in [0, 1]."""
    arr = np.asarray(u, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any((arr < 0) | (arr > 1)):
        raise SymfallError("quantile needs probabilities u in [0, 1]")
    return arr


def _as_output(x):
    """A float for a 0-d result, else the float array."""
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def bisect_quantile(cdf, lo: float, hi: float, u) -> np.ndarray | float:
    """Vectorised bisection for F(v) = u on [lo, hi] (F continuous, non-decreasing), velocity."""
    arr = check_probabilities(u)
    flat = arr.ravel()
    low = np.full(flat.shape, lo)
    high = np.full(flat.shape, hi)
    for _ in range(80):  # (hi − lo) 2^-80: below one ulp of any v in the support
        mid = 0.5 * (low + high)
        below = np.asarray(cdf(mid)) < flat
        low = np.where(below, mid, low)
        high = np.where(below, high, mid)
    res = 0.5 * (low + high)
    res = np.where(flat <= 0, lo, np.where(flat >= 1, hi, res)).reshape(arr.shape)
    return float(res) if arr.ndim == 0 else res


class Distribution(ExpressionNumerics):
    """Shared numerics of the single-family distributions (built from the CasADi expressions)."""

    _kind: ClassVar[str] = "single"
    family: ClassVar[str]

    @property
    def params(self) -> tuple[float, ...]:
        """The parameters in the order the CasADi expressions take them."""
        return tuple(getattr(self, n) for n in PARAM_NAMES[self.family])

    def _validate(self) -> None:
        """Refuse non-numeric or non-finite parameters and an empty support; store floats."""
        values = self.params
        names = PARAM_NAMES[self.family]
        for name, value in zip(names, values):
            if not is_number(value):
                raise SymfallError(f"{self.family} parameter {name} must be a number, got {value!r}")
            if not is_finite_number(value):
                raise SymfallError(f"{self.family} parameter {name} must be finite, got {value!r}")
        for name, value in zip(names, values):
            object.__setattr__(self, name, float(value))
        if not self.a < self.b:
            raise SymfallError(f"{self.family} support needs a < b, got a = {self.a!r}, b = {self.b!r}")

    def to_dict(self) -> dict[str, float]:
        """``{"a": …, "b": …}`` (plus ``"mode"`` for triangular): a model file's component."""
        return {n: getattr(self, n) for n in ("a", "mode", "b") if n in PARAM_NAMES[self.family]}

    def sample(self, n: int, rng) -> np.ndarray:
        """n draws: ``u = rng.random((n, 2))``, (u1, u2) = (u[i,0], u[i,1]) (stream contract)."""
        n = sample_count(n)
        u = generator(rng).random((n, 2))
        return part_transform(self.family, self.params, u[:, 0], u[:, 1])


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform distribution on (a, b) [velocity]: F_u(v, (a, b)) = (v − a)/(b − a)."""

    a: float
    b: float
    family: ClassVar[str] = "uniform"

    def __post_init__(self):
        self._validate()

    def quantile(self, u):
        """F⁻¹(u) = a + (b − a) u (closed form)."""
        u = check_probabilities(u)
        return _as_output(self.a + (self.b - self.a) * u)


@dataclass(frozen=True)
class Wigner(Distribution):
    """Wigner semicircle distribution on (a, b) [velocity], centred at (a + b)/2 (Section 3.1)."""

    a: float
    b: float
    family: ClassVar[str] = "wigner"

    def __post_init__(self):
        self._validate()

    def quantile(self, u):
        """F_W⁻¹(u), numerically: bisection on the cdf (no closed form)."""
        return bisect_quantile(self.cdf, self.a, self.b, u)


@dataclass(frozen=True)
class Triangular(Distribution):
    """Triangular distribution on (a, b) with mode c = ``mode``, a ≤ c ≤ b [velocity]."""

    a: float
    mode: float
    b: float
    family: ClassVar[str] = "triangular"

    def __post_init__(self):
        self._validate()
        if not self.a <= self.mode <= self.b:
            raise SymfallError(
                f"triangular mode must lie in [a, b], got a = {self.a!r}, mode = {self.mode!r}, b = {self.b!r}"
            )

    def quantile(self, u):
        """F_t⁻¹(u): a + √(u(b−a)(c−a)) for u < (c−a)/(b−a), else b − √((1−u)(b−a)(b−c))."""
        u = check_probabilities(u)
        a, c, b = self.a, self.mode, self.b
        left = u < (c - a) / (b - a)
        with np.errstate(invalid="ignore"):
            res = np.where(left, a + np.sqrt(u * (b - a) * (c - a)),
                           b - np.sqrt((1 - u) * (b - a) * (b - c)))
        return _as_output(res)


#: The class of each family.
FAMILY_CLASSES: dict[str, type] = {"uniform": Uniform, "wigner": Wigner, "triangular": Triangular}


def distribution_from_dict(family: str, d: Mapping[str, Any]):
    """A single distribution of ``family`` from ``{"a", "b"[, "mode"]}``, validated."""
    check_family(family)
    if not isinstance(d, Mapping):
        raise SymfallError(f"a {family} component must be an object with keys "
                           f"{', '.join(PARAM_NAMES[family])}, got {d!r}")
    missing = [n for n in PARAM_NAMES[family] if n not in d]
    if missing:
        raise SymfallError(f"{family} component is missing {', '.join(missing)}")
    return FAMILY_CLASSES[family](**{n: d[n] for n in PARAM_NAMES[family]})
