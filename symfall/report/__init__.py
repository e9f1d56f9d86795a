"""Stage 8, the report: the whole method on one series as figures, tables and model files.

:func:`run_report` (``symfall report``) and its stages are in :mod:`symfall.report.pipeline`, its
fixed settings in :mod:`symfall.report.settings`.  The names below are imported on first use
(PEP 562): the pipeline loads matplotlib, which ``symfall --help`` must not pay for.
"""

from __future__ import annotations

import importlib

#: The package's names and the module each lives in.
_HOMES = {
    "run_report": "pipeline",
    "draw_figures": "pipeline",
    "pattern_comparison": "pipeline",
    "DEFAULT_SEED": "settings",
    "BOOTSTRAP_REPLICATES": "settings",
    "SUPERPOSITIONS": "settings",
}

__all__ = list(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
