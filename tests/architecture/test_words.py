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
