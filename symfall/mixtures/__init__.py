"""Stage 5, the distribution of v: the uniform, Wigner and triangular families
(:mod:`~symfall.mixtures.families`, their CasADi expressions :mod:`~symfall.mixtures.family_expressions`)
and their two-part superpositions (:mod:`~symfall.mixtures.superposition`), the sampling stream
contract (:mod:`~symfall.mixtures.sampling`), the regime-switching chain over the parts
(:mod:`~symfall.mixtures.chain`), moment matching and the model's mixture with its ε
(:mod:`~symfall.mixtures.matching`).
"""

from __future__ import annotations
