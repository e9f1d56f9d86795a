"""Stage 7, sweeps and ensembles of simulations on Dask.  Re-exports
:mod:`symfall.sweep.driver` (the old ``symfall.sweep`` module).
"""

from __future__ import annotations

from .driver import *  # noqa: F401,F403
from .driver import __all__  # noqa: F401
