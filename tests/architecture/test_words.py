"""What the code and the docs say: no issue tracker's numbers (a reader has no tracker to look them
up in; a comment says what it means instead)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The folders and files read, and the kinds of file in the folders.
TREES = ("symfall", "tests", "docs", "benchmarks", "reports", ".ci")
FILES = ("README.md", "CITATION.cff", "pyproject.toml")
SUFFIXES = {".py", ".md", ".c", ".h", ".toml", ".cff", ".txt", ".rst", ""}

#: "issue 13", "Issue #13", "issues 2, 11", "issue no. 4", or a bare tracker reference "#13".
ISSUE_NUMBER = re.compile(r"\bissues?\s*(?:no\.?\s*|number\s*)?#?\s*\d|(?<![&\w#])#\d+\b",
                          re.IGNORECASE)


def _texts():
    paths = [ROOT / f for f in FILES]
    for tree in TREES:
        paths += [p for p in (ROOT / tree).rglob("*")
                  if p.is_file() and p.suffix in SUFFIXES and ".ci-venv" not in p.parts
                  and "__pycache__" not in p.parts]
    for path in sorted(paths):
        if path == Path(__file__).resolve():
            continue  # this rule's own examples
        try:
            yield path, path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError):
            continue


def issue_numbers(text: str) -> list[tuple[int, str]]:
    """(line number, line) of each line of ``text`` that cites an issue by its number."""
    return [(n, line.strip()) for n, line in enumerate(text.splitlines(), 1)
            if ISSUE_NUMBER.search(line)]


def test_the_rule_finds_issue_numbers_and_nothing_else():
    cited = ["# κ of the regimes (issue 13)", "Issue #7's targets", "see issues 2 and 11",
             "fixed in #42", "(issue no. 4)"]
    plain = ["#include <stdio.h>", "the issue's bound", "&#8212;", "x = y  # 2 steps",
             "colour #ff0000", "β9 = 1 (docs/paper.md §2)"]
    assert [bool(issue_numbers(t)) for t in cited] == [True] * len(cited)
    assert [bool(issue_numbers(t)) for t in plain] == [False] * len(plain)


def test_no_code_or_doc_cites_an_issue_number():
    bad = [f"{path.relative_to(ROOT)}:{n}: {line}" for path, text in _texts()
           for n, line in issue_numbers(text)]
    assert not bad, "\n".join(bad)


# --------------------------------------------------------------------------------------------
# Docstrings and docs name today's modules
# --------------------------------------------------------------------------------------------
#: A dotted name: ``symfall.x.y`` (not a schema tag such as symfall.model/1, nor a file such as
#: symfall.h, nor the placeholder symfall.NAME).
DOTTED = re.compile(r"(?<![\w./-])symfall(?:\.[a-z_][A-Za-z0-9_]*)+(?![\w/-])")
NOT_NAMES = {"symfall.h", "symfall.c"}
#: Names that stay for a reason, name → where and why.
KEPT = {"symfall.benchmark_data": "symfall/series/synthetic.py writes it into the shipped CSV's "
                                  "header: changing it changes symfall/data/benchmark.csv"}


def _resolves(dotted: str) -> bool:
    import importlib

    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_every_symfall_name_in_the_code_and_docs_is_a_module_or_name_of_today():
    """No docstring, comment or doc names a module of an earlier layout (``symfall.ckernel``):
    every ``symfall.x.y`` in the package, the docs and the README imports."""
    paths = [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "symfall").rglob("*.py"),
             *(ROOT / "symfall").rglob("*.[ch]"), *(ROOT / "benchmarks").rglob("*.py"),
             *(ROOT / "reports").glob("*.py")]
    bad = []
    for path in sorted(paths):
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for name in DOTTED.findall(line):
                name = name.rstrip(".")
                if name not in NOT_NAMES and name not in KEPT and not _resolves(name):
                    bad.append(f"{path.relative_to(ROOT)}:{n}: {name}")
    assert not bad, "\n".join(bad)


def test_the_kept_names_are_still_there():
    for name, why in KEPT.items():
        where = ROOT / why.split()[0]
        assert name in where.read_text(encoding="utf-8"), f"{name} is gone: remove it from KEPT"
