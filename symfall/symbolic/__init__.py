"""Stage 1, the symbolic engine (CasADi): the paper's expressions (:mod:`.expressions`), the exact
algebra that checks identities (:mod:`.algebra`), the derivations from the recursion
(:mod:`.derivations`), the identities themselves (:mod:`.identities`) and the ε solver
(:mod:`.epsilon`); beyond the paper, the regime-switching (Markov-chain) drive's derivation
(:mod:`.regimes`) and its identities (:mod:`.regime_identities`).

The package's own names are those of :mod:`symfall.symbolic.expressions`
(``from symfall import symbolic as sym; sym.TERM_NAMES``).
"""

from __future__ import annotations

from .expressions import *  # noqa: F401,F403
from .expressions import __all__  # noqa: F401
