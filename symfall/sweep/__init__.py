"""Stage 8 (beside the report), sweeps and ensembles of simulations on Dask: the spec
(:mod:`.spec`, its values :mod:`.values` and models :mod:`.models`), one task (:mod:`.task`), the results (:mod:`.rows`,
:mod:`.store`), what is shown (:mod:`.summary`) and the Dask driver (:mod:`.driver`).

Re-exports every public name of the old ``symfall.sweep`` module (its ``__all__``).
"""

from __future__ import annotations

from .driver import *  # noqa: F401,F403 - the driver re-exports every old name
from .driver import __all__  # noqa: F401
