"""Every default and every paper number is written once (symfall/vocabulary.py and the option
tables), and what the help, the docs and the docstrings print of it is the code's value.

- the paper's numbers (Examples 1 and 2, the weight w) and the default seed appear as literals
  in symfall/vocabulary.py only; the families' order is written there only;
- every ``(default X)`` of a command's ``--help`` that states a number or a word is the option's
  actual default;
- the defaults the docs state in tables (the campaign's settings, the reader's gap, the sweep's
  chunk) are the code's.
"""

from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

import pytest

import symfall.vocabulary as V

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "symfall"
DOCS = ROOT / "docs"


def _numbers(value) -> set[float]:
    if isinstance(value, bool):
        return set()
    if isinstance(value, (int, float)):
        return {float(value)}
    if isinstance(value, dict):
        value = list(value.values())
    if isinstance(value, (tuple, list)):
        return set().union(*(_numbers(v) for v in value))
    return set()


def _significant(x: float) -> int:
    return len(f"{x:.10g}".replace("-", "").replace(".", "").lstrip("0"))


#: The paper's numbers symfall uses (four or more significant digits, so that a 2.5 mm ball or a
#: factor 7 is not one of them).
PAPER_NUMBERS = {x for name in ("PAPER_WEIGHT", "EXAMPLE1_SUPPORTS", "EXAMPLE1_MODES",
                                "EXAMPLE2_PARTS", "EXAMPLE2_TABLE", "EXAMPLE2_MIDPOINTS")
                 for x in _numbers(getattr(V, name)) if _significant(x) >= 4}


def _literals():
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "vocabulary.py" and path.parent == PACKAGE:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            yield path.relative_to(ROOT), node


def test_the_paper_numbers_the_seed_and_the_families_order_are_literals_in_vocabulary_only():
    assert len(PAPER_NUMBERS) >= 15  # the tables are there (a broken import would pass vacuously)
    found = []
    for where, node in _literals():
        if isinstance(node, ast.Constant) and type(node.value) is float \
                and node.value in PAPER_NUMBERS:
            found.append(f"{where}:{node.lineno}: {node.value}")
        if isinstance(node, ast.Constant) and type(node.value) is int \
                and node.value == V.DEFAULT_SEED:
            found.append(f"{where}:{node.lineno}: the default seed {node.value}")
        if isinstance(node, (ast.Tuple, ast.List)) and \
                [getattr(e, "value", None) for e in node.elts] == list(V.FAMILIES):
            found.append(f"{where}:{node.lineno}: the families' order")
    assert not found, "written again outside symfall/vocabulary.py:\n" + "\n".join(found)


def _subcommands():
    from symfall.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices.items()


#: "(default X" or "(default: X" in a help text, X up to the next ")", ";" or ",".
_DEFAULT = re.compile(r"\(default:? ([^);,]+)")


def test_every_default_a_help_text_states_is_the_options_default():
    checked, wrong = 0, []
    for command, sub in _subcommands():
        for action in sub._actions:
            match = _DEFAULT.search(action.help or "")
            if match is None or action.default in (None, argparse.SUPPRESS) \
                    or isinstance(action.default, bool):
                continue
            stated = match.group(1).strip()
            first = stated.split()[0].rstrip(":")
            if isinstance(action.default, (int, float)):
                try:
                    same = float(first) == float(action.default)
                except ValueError:  # prose ("0: the paper's iid noise" parses; "the …" does not)
                    continue
            elif isinstance(action.default, str) and re.fullmatch(r"[\w./-]+", stated):
                same = stated.removeprefix("./") == action.default
            else:
                continue
            checked += 1
            if not same:
                wrong.append(f"symfall {command} {action.option_strings[0]}: the help says "
                             f"{stated!r}, the default is {action.default!r}")
    assert checked >= 15, checked
    assert not wrong, "\n".join(wrong)


def _markdown(name: str) -> str:
    return (DOCS / name).read_text(encoding="utf-8")


def test_the_campaign_settings_the_docs_table_states_are_the_specs():
    from symfall.campaign.spec import SETTINGS

    row = next(line for line in _markdown("campaigns.md").splitlines()
               if line.startswith("| settings |"))
    stated = dict(re.findall(r"`(\w+)` \(`?([^`)]+)`?\)", row))
    assert set(stated) == set(SETTINGS), (stated, SETTINGS)
    for name, text in stated.items():
        value = SETTINGS[name]
        assert (text == value if isinstance(value, str) else float(text) == value), \
            (name, text, value)


@pytest.mark.parametrize("page, pattern, value", [
    ("input-format.md", r"`--max-gap` median steps \(default (\d+)\)", V.MAX_GAP_STEPS),
])
def test_a_default_a_docs_page_states_is_the_codes(page, pattern, value):
    match = re.search(pattern, _markdown(page), flags=re.S)
    assert match is not None, f"{page} no longer states it: update the pattern"
    assert float(match.group(1)) == value


def test_the_sweeps_chunk_the_docs_state_is_the_codes():
    from symfall.sweep.task import DEFAULT_CHUNK

    match = re.search(r"\(default 2([⁰¹²³⁴⁵⁶⁷⁸⁹]+)\)", _markdown("sweeps.md"))
    assert match is not None
    exponent = int(match.group(1).translate(str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹", "0123456789")))
    assert 2 ** exponent == DEFAULT_CHUNK


def test_the_fits_alpha_help_prints_the_codes_ratio_and_path():
    text = " ".join(dict(_subcommands())["fit"].format_help().split())
    assert f"the default {V.DEFAULT_ALPHA_RATIO:g} alpha_max" in text
    assert f"'path' ({V.PATH_POINTS} values from alpha_max down to {V.PATH_RATIO:g}" in text
