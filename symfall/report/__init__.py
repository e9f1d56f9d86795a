"""Stage 8, the report: the whole method on one series as figures, tables and model files.

Re-exports :mod:`symfall.report.pipeline` (the old ``symfall.report`` module), imported on first
use (PEP 562): the pipeline loads matplotlib, which ``symfall --help`` must not pay for (the
``report`` command's defaults come from :mod:`symfall.report.settings`, which is light).
"""

from __future__ import annotations

import importlib


def __getattr__(name: str):
    pipeline = importlib.import_module(f"{__name__}.pipeline")
    if name == "__all__" or name in pipeline.__all__:
        return getattr(pipeline, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
