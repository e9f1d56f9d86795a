"""Stage 3, the model file ``symfall.model/1``: the frozen :class:`Model` with its validation,
:func:`load_model` and :func:`save_model` (:mod:`~symfall.model.file`), the checks of its
regime-chain keys (:mod:`~symfall.model.chain_keys`) and its readable summary
(:mod:`~symfall.model.summary`).
"""

from __future__ import annotations

from .file import CONSTRAINTS, SCHEMA, Model, load_model, save_model
from .summary import paper_refit_line

__all__ = ["SCHEMA", "CONSTRAINTS", "Model", "load_model", "paper_refit_line", "save_model"]
