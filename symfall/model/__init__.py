"""Stage 3, the model file ``symfall.model/1``: the frozen :class:`Model` with its validation,
:func:`load_model` and :func:`save_model` (:mod:`~symfall.model.file`), and its readable
summary (:mod:`~symfall.model.summary`).  Re-exports the old ``symfall.model`` module's names.
"""

from __future__ import annotations

from .file import *  # noqa: F401,F403
from .file import __all__  # noqa: F401
