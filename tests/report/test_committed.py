"""The committed default report (reports/default) and model files (models/) are what the README's
command, ``symfall report -o reports/default --models models``, writes today: the same files and
the same numbers (to 1e-9 relative: the last bits of a least-squares solve may differ between
BLAS builds), and no generated C in models/."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from symfall.cli import main

ROOT = Path(__file__).resolve().parents[2]
#: report.json keys that say where and how long, not what.
WHERE = {"seconds", "read", "models_dir", "path"}
#: A number that is zero but for rounding (E ζ / sd ζ of the constrained fit, ~1e-17).
_ROUNDING = re.compile(r"-?\d(?:\.\d+)?e-(?:1[3-9]|[2-9]\d)")


def _same(a, b, where: str = "") -> list[str]:
    """Where ``a`` and ``b`` (JSON values) differ, numbers to 1e-9 relative (1e-12 absolute)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{where}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a if k not in WHERE for d in _same(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} != {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _same(x, y, f"{where}[{i}]")]
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        return [] if math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12) else [f"{where}: {a} != {b}"]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def _markdown(path: Path, models: str = "models") -> list[str]:
    text = path.read_text(encoding="utf-8").replace(f"`{models}/", "`models/")
    return [_ROUNDING.sub("0", line) for line in text.splitlines()
            if not line.startswith("symfall 0.1.0, seed")]  # its "Made in … s"


def _json(path: Path):
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.mark.slow
def test_the_committed_report_and_models_are_what_the_code_writes(tmp_path):
    out, models = tmp_path / "default", tmp_path / "models"
    assert main(["report", "-o", str(out), "--models", str(models), "--quiet"]) == 0
    committed_out, committed_models = ROOT / "reports" / "default", ROOT / "models"
    assert sorted(p.name for p in committed_models.iterdir()) == sorted(
        p.name for p in models.iterdir())  # the model files and the manifest: no c/
    assert sorted(p.name for p in (committed_out / "figures").iterdir()) == sorted(
        p.name for p in (out / "figures").iterdir())
    bad = _same(_json(committed_out / "report.json"), _json(out / "report.json"), "report.json")
    for model in sorted(models.glob("*.json")):
        bad += _same(_json(committed_models / model.name), _json(model), model.name)
    assert not bad, "regenerate: symfall report -o reports/default --models models\n" + \
        "\n".join(bad[:20])
    assert _markdown(committed_out / "report.md") == _markdown(out / "report.md", str(models))
