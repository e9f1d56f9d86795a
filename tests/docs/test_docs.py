"""The documentation inside the repository: the tutorial runs, the interpretation guide and the
citation are there and cite nothing outside the repository (the site and its API reference:
test_site.py)."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"_docs_{name}", DOCS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_tutorial_runs_from_the_tracker_file_to_a_report(tmp_path, capsys):
    tutorial = _load("tutorial")
    assert tutorial.TRACKER_FILE.is_file()
    assert tutorial.main(["--quick", "--workdir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "SoftLasso" in out and "simulated: mean" in out
    result = json.loads((tmp_path / "report" / "report.json").read_text())
    assert result["data"]["units"]["velocity"] == "cm/s"  # pixels scaled, never "unknown"
    assert result["rule_of_thumb"]["source"] == "data" and result["parts_vs_paper"] is None
    assert (tmp_path / "model.json").is_file() and (tmp_path / "report" / "report.md").is_file()


def test_interpretation_guide_explains_every_parameter_and_check():
    text = (DOCS / "interpretation.md").read_text(encoding="utf-8")
    for symbol in ("ω²", "| c |", "| d |", "k²", "ε", "λ", "v̄"):
        assert symbol in text, symbol
    for topic in ("NOT stationary", "not admissible", "--trim", "(cm/s)²", "Figure 10"):
        assert topic in text, topic


def test_citation_names_the_paper_and_the_wu_zhang_baseline():
    import yaml  # PyYAML, in the test extra

    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    ref = cff["preferred-citation"]
    assert ref["title"] == ("A soft Lasso model for the motion of a ball falling in the "
                            "non-Newtonian fluid")
    assert [a["family-names"] for a in ref["authors"]] == ["Wu", "Yang"]
    assert ref["journal"] == "Communications in Nonlinear Science and Numerical Simulation"
    assert ref["year"] == 2023
    assert [i["value"] for i in ref["identifiers"]] == ["arXiv:2311.06254"]
    baseline, = cff["references"]
    assert [a["family-names"] for a in baseline["authors"]] == ["Wu", "Zhang"]
    assert (baseline["journal"], baseline["volume"], baseline["issue"], baseline["year"]) == (
        "Communications in Mathematical Sciences", 16, "2", 2018)
    assert baseline["doi"] == "10.4310/cms.2018.v16.n2.a6"
    assert cff["cff-version"] == "1.2.0" and cff["license"] == "MIT"
    for path in (ROOT / "README.md", DOCS / "paper.md"):
        text = path.read_text(encoding="utf-8")
        assert "arXiv:2311.06254" in text and "doi:10.4310/cms.2018.v16.n2.a6" in text, path


def test_docs_cite_nothing_outside_the_repository():
    for path in [*DOCS.rglob("*.md"), *DOCS.rglob("*.py"), ROOT / "CITATION.cff"]:
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"NOTES\.md|\.\./shared|/work/shared", text), path
