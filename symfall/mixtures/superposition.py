r"""The two-part superposition F = w F_1 + (1 − w) F_2 of one family (docs/paper.md §4).

In the paper's notation F_{u2}(v, w, (a1, b1), (a2, b2)), F_{W2}(v, w, (a1, b1), (a2, b2)) and
F_{t2}(v, w, (a1, c1, b1), (a2, c2, b2)), with weight w on the first (low-velocity) part.  Its
cdf, pdf and moments come from :func:`symfall.mixtures.family_expressions.superposition_expressions`;
sampling follows the stream contract of :mod:`symfall.mixtures.sampling`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from .family_expressions import ExpressionNumerics, check_family
from .families import Distribution, bisect_quantile, distribution_from_dict
from .sampling import sample_count, transform_uniforms
from ..checks import generator, is_finite_number
from ..errors import SymfallError

__all__ = ["Superposition", "superposition_from_dict", "triangular_midpoints"]


@dataclass(frozen=True)
class Superposition(ExpressionNumerics):
    """F = w F_1 + (1 − w) F_2: the paper's F_{u2}, F_{W2}, F_{t2} (Section 3).

    Parameters
    ----------
    weight : float
        w in (0, 1), the weight of the first (low-velocity) part.
    first, second : Uniform | Wigner | Triangular
        The two parts, of the same family.
    """

    weight: float
    first: Any
    second: Any
    _kind: ClassVar[str] = "superposition"

    def __post_init__(self):
        w = self.weight
        if not is_finite_number(w) or not 0 < w < 1:
            raise SymfallError(f"superposition weight must be a number in (0, 1), got {w!r}")
        object.__setattr__(self, "weight", float(w))
        for part in (self.first, self.second):
            if not isinstance(part, Distribution):
                raise SymfallError(f"superposition parts must be distributions, got {part!r}")
        if self.first.family != self.second.family:
            raise SymfallError(
                f"superposition parts must be of one family, got {self.first.family} and {self.second.family}"
            )

    @property
    def family(self) -> str:
        """The family of both parts: "uniform", "wigner" or "triangular"."""
        return self.first.family

    @property
    def components(self) -> tuple:
        """(first, second)."""
        return (self.first, self.second)

    @property
    def params(self) -> tuple[float, ...]:
        """(w, first part's parameters…, second part's parameters…), the CasADi input order."""
        return (self.weight, *self.first.params, *self.second.params)

    def quantile(self, u):
        """F⁻¹(u), numerically (bisection on the cdf over the union of the supports)."""
        lo = min(self.first.a, self.second.a)
        hi = max(self.first.b, self.second.b)
        return bisect_quantile(self.cdf, lo, hi, u)

    def sample(self, n: int, rng) -> np.ndarray:
        """n draws: ``u = rng.random((n, 3))`` then :func:`transform_uniforms` (stream contract)."""
        n = sample_count(n)
        u = generator(rng).random((n, 3))
        return transform_uniforms(u, self.weight, self.family, self.components)

    def to_dict(self) -> dict[str, Any]:
        """``{"family", "weight", "components": [first, second]}`` (the model file's mixture core)."""
        return {
            "family": self.family,
            "weight": self.weight,
            "components": [self.first.to_dict(), self.second.to_dict()],
        }


def superposition_from_dict(d: Mapping[str, Any]) -> Superposition:
    """A :class:`Superposition` from a model file's ``mixture`` object, validated.

    Needs ``family`` (one of :data:`~symfall.vocabulary.FAMILIES`), ``weight`` (0 < w < 1) and
    ``components`` (two objects with finite ``a`` < ``b`` and, for triangular, a ≤ ``mode`` ≤ b).
    Other keys (``mean``, ``variance``, ``k2``, ``epsilon``, …) are ignored.  Raises
    :class:`SymfallError` otherwise.
    """
    if not isinstance(d, Mapping):
        raise SymfallError(f"mixture must be an object, got {type(d).__name__}")
    for key in ("family", "weight", "components"):
        if key not in d:
            raise SymfallError(f"mixture is missing {key!r}")
    family = d["family"]
    if not isinstance(family, str):
        raise SymfallError(f"mixture family must be a string, got {family!r}")
    check_family(family)
    comps = d["components"]
    if not isinstance(comps, Sequence) or isinstance(comps, str) or len(comps) != 2:
        raise SymfallError("mixture components must be a list of two objects")
    first, second = (distribution_from_dict(family, c) for c in comps)
    return Superposition(d["weight"], first, second)

def triangular_midpoints(model) -> tuple[float, float]:
    """The supports' midpoints (a + b)/2 [velocity unit] of ``model``'s triangular mixture (``model.mixture``): the
    ``midpoints`` that match another triangular superposition to the same supports' centres."""
    return tuple((c["a"] + c["b"]) / 2 for c in model.mixture["components"])
