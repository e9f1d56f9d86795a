"""A claimed identity lhs ≡ rhs (:class:`Identity`) with its negative control, and the
random-point witness of the stationarity region (:class:`RegionWitness`): the records the
catalogues of :mod:`symfall.symbolic.identities` and :mod:`symfall.symbolic.regime_identities`
are made of, checked by :func:`symfall.symbolic.identities.check`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from .algebra import Frac
from .derivations import effective_omega2
from .epsilon import spectral_radius

__all__ = ["Identity", "RegionWitness"]


@dataclass(frozen=True)
class Identity:
    """A claimed identity lhs ≡ rhs in the symbols ``variables``.

    ``domain`` maps a symbol name to the interval random witnesses are drawn from (default
    [−2, 2]); ``wrong`` is the negative control's right-hand side.  ``region`` marks the
    stationarity identity, whose witness is a predicate test (see module docstring).
    """

    name: str
    label: str
    discretisation: str | None
    lhs: Frac | ca.SX | list
    rhs: Frac | ca.SX | list
    wrong: Frac | ca.SX | list
    domain: dict = field(default_factory=dict)
    description: str = ""
    region: "RegionWitness | None" = None

    def negative(self) -> "Identity":
        """The negative control: the same check against the deliberately wrong form."""
        region = self.region.negative() if self.region is not None else None
        return replace(self, name=self.name + " [negative control]", rhs=self.wrong,
                       wrong=self.rhs, region=region)


@dataclass(frozen=True)
class RegionWitness:
    """Random-point witness that a region predicate equals {spectral radius < 1}."""

    discretisation: str
    upper: float = 2.0  # the printed region is 0 < ω̃² + ελ < upper

    def negative(self) -> "RegionWitness":
        return replace(self, upper=self.upper / 2)  # factor 2 dropped: 0 < ω̃² + ελ < 1

    def holds(self, seed: int = 0) -> tuple[bool, str]:
        rng = np.random.default_rng(seed)
        n_checked = 0
        for _ in range(400):
            eps = rng.uniform(-0.9, 3.0)
            omega2 = rng.uniform(-1.0, 5.0)
            lam = rng.uniform(0.0, 2.0)
            w = float(effective_omega2(omega2, self.discretisation))
            s = w + eps * lam
            margin = min(abs(eps), abs(s), abs(s - 2), abs(s - self.upper))
            if margin < 1e-3:
                continue  # too close to a boundary to judge in floating point
            rho = spectral_radius(eps, omega2, lam, self.discretisation)
            predicted = eps > 0 and 0 < s < self.upper
            n_checked += 1
            if predicted != (rho < 1):
                return False, f"region and ρ<1 disagree at ε={eps:.4g}, ω²={omega2:.4g}, λ={lam:.4g}"
        return True, f"region = {{ρ<1}} at {n_checked} random points"
