r"""The velocity distributions of Section 3.1 and their two-part superpositions.

The simulator draws its noise η_n = V_n − E V from an empirical distribution of the velocity v
(docs/paper.md §3).  The paper (Section 3.1, "CDFs of the three distributions") uses three families on a
support (a, b), velocities in the data's unit:

* uniform on (a, b):  F_u(v, (a, b)) = 1/2 + 1/2 (2v − a − b)/(b − a) = (v − a)/(b − a),
  mean (a + b)/2 ("centered at (a+b)/2"), variance (b − a)²/12;
* Wigner semicircle on (a, b), with x = (2v − a − b)/(b − a):
  F_W(v, (a, b)) = 1/2 + arcsin(x)/π + x √(1 − x²)/π, mean (a + b)/2, variance (b − a)²/16;
* triangular on (a, b) with mode c (a ≤ c ≤ b):
  F_t = (v − a)²/((b − a)(c − a)) for a < v ≤ c and 1 − (b − v)²/((b − a)(b − c)) for c < v ≤ b,
  mean (a + b + c)/3, variance (a² + b² + c² − ab − ac − bc)/18 (evaluated as the equal
  ((a − b)² + (a − c)² + (b − c)²)/36, free of cancellation far from the origin);

and the superposition of two of one family with weight w on the first (low-velocity) part, in the
paper's notation F_{u2}(v, w, (a1, b1), (a2, b2)), F_{W2}(v, w, (a1, b1), (a2, b2)) and
F_{t2}(v, w, (a1, c1, b1), (a2, c2, b2)) (docs/paper.md §4):  F = w F_1 + (1 − w) F_2.

The cdf and the moments are written once, as CasADi SX expressions (:func:`family_expressions`,
:func:`superposition_expressions`); the pdf is the CasADi derivative ∂F/∂v of the cdf (the paper
prints only the cdfs), and every numeric function here is a CasADi Function built from those
expressions and mapped over numpy arrays.

This module gathers the stage's distributions under their old name (``symfall.distributions``);
the code lives in

* :mod:`symfall.mixtures.expressions`: the CasADi expressions and the numerics built from them;
* :mod:`symfall.mixtures.families`: :class:`Uniform`, :class:`Wigner`, :class:`Triangular`;
* :mod:`symfall.mixtures.superposition`: :class:`Superposition`;
* :mod:`symfall.mixtures.sampling`: the sampling stream contract (uniforms → velocities) that the
  simulator's C loop copies bit for bit, :func:`transform_uniforms`.
"""

from __future__ import annotations

from .expressions import (  # noqa: F401 - the expression classes stay importable here
    FamilyExpressions,
    SuperpositionExpressions,
    family_expressions,
    superposition_expressions,
)
from .families import Triangular, Uniform, Wigner, distribution_from_dict
from .sampling import transform_uniforms
from .superposition import Superposition, superposition_from_dict
from ..vocabulary import FAMILIES, PAPER_WEIGHT  # re-exported (docs/paper.md §4, §5)

__all__ = [
    "FAMILIES",
    "PAPER_WEIGHT",
    "Uniform",
    "Wigner",
    "Triangular",
    "Superposition",
    "family_expressions",
    "superposition_expressions",
    "distribution_from_dict",
    "superposition_from_dict",
    "transform_uniforms",
]
