"""Stage 8, the report: the whole method on one series as figures, tables and model files.
Re-exports :mod:`symfall.report.pipeline` (the old ``symfall.report`` module).
"""

from __future__ import annotations

from .pipeline import *  # noqa: F401,F403
from .pipeline import __all__  # noqa: F401
