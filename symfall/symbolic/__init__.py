"""Stage 1, the symbolic engine (CasADi): the paper's expressions, the exact algebra that checks
identities, the derivations from the recursion, the identities themselves and the ε solver;
beyond the paper, the regime-switching (Markov-chain) drive's derivation (:mod:`.regimes`) and its
identities (:mod:`.regime_identities`).

``symfall.symbolic`` re-exports :mod:`symfall.symbolic.expressions` (the old ``symfall.symbolic``
module), so ``from symfall import symbolic as sym; sym.TERM_NAMES`` keeps working.
"""

from __future__ import annotations

from .expressions import *  # noqa: F401,F403
from .expressions import __all__  # noqa: F401
