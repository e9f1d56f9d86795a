"""Fixtures shared by the test folders (pytest puts this folder on sys.path, so the helper
modules beside it, such as ``_sim_models``, import from every test folder)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import _sim_models


@pytest.fixture
def sim_model() -> dict:
    """A complete model dict with a moment-matched uniform mixture and its ε (_sim_models)."""
    return _sim_models.make_model("uniform")


@pytest.fixture
def model_file(tmp_path: Path, sim_model: dict) -> Path:
    """``sim_model`` written to ``tmp_path/model.json``."""
    path = tmp_path / "model.json"
    path.write_text(json.dumps(sim_model, indent=2) + "\n")
    return path
