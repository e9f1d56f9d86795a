"""Stage 5, the distribution of v: the uniform, Wigner and triangular families and their
two-part superpositions (:mod:`~symfall.mixtures.distributions`, which gathers
:mod:`~symfall.mixtures.expressions`, :mod:`~symfall.mixtures.families`,
:mod:`~symfall.mixtures.superposition` and the sampling stream contract of
:mod:`~symfall.mixtures.sampling`), moment matching and the model's mixture with its ε
(:mod:`~symfall.mixtures.matching`).
"""

from __future__ import annotations
