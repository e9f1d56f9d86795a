"""``symfall CMD --help``: plain text (no reStructuredText), no repeated usage line, an example."""

from __future__ import annotations

import re

import pytest

from symfall.cli import COMMANDS, build_parser, main
from symfall.commands.helptext import EXAMPLES, drop_synopsis, plain

#: Every command and sub-command that registers (``data benchmark``, ``data path``).
_ALL = [*COMMANDS, "data benchmark", "data path"]

_RST = re.compile(r"``|:(?:mod|func|class|meth|data|attr|obj|exc):|(?<![\w*])\*\*?\w[^*\n]*\*\*?(?![\w*])")


def _help(capsys, words: list[str]) -> str:
    with pytest.raises(SystemExit) as exc:
        main([*words, "--help"])
    assert exc.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", ["", *_ALL])
def test_help_is_plain_text_with_an_example(capsys, command):
    words = command.split()
    text = _help(capsys, words)
    assert "Example" in text
    assert not _RST.search(text), _RST.search(text).group(0)
    assert text.count("usage:") == 1
    body = text.split("\n\n", 1)[1]  # after the usage block
    prog = " ".join(["symfall", *words])
    synopsis = re.compile(re.escape(prog) + r" \[-")  # a second usage line, argparse's way
    assert not synopsis.search(body)


def test_every_command_has_an_example_and_it_parses():
    parser = build_parser()
    for command in _ALL:
        assert command in EXAMPLES, command
    for key, lines in EXAMPLES.items():
        for line in lines:
            words = line.split("#")[0].split("&&")[0].split()
            assert words[0] == "symfall"
            if key != "symfall":
                assert " ".join(words[1:]).startswith(key)
            args = parser.parse_args(words[1:])  # a usage error would raise SymfallError
            assert getattr(args, "func", None) is not None


def test_plain_removes_roles_literals_emphasis_and_literal_block_markers():
    text = ("See :mod:`symfall.report` and :func:`~symfall.series.read_series`; run "
            "``symfall fit``, *really* **now**, `x`. Example::\n\n    symfall check\n")
    out = plain(text)
    assert out == ("See symfall.report and read_series; run symfall fit, really now, x. "
                   "Example:\n\n    symfall check\n")
    assert plain("a * b and 2*x") == "a * b and 2*x"  # arithmetic is not emphasis


def test_drop_synopsis_keeps_the_sentence_and_the_forms():
    text = ("``symfall fit DATA -o M``: learn.\n\n``symfall fit DATA [--x]`` fits the data.\n\n"
            "``symfall fit [--y]``\n\n* ``symfall fit --z`` one form\n")
    out = drop_synopsis(text, "symfall fit")
    assert out.startswith("symfall fit: learn.\n\nsymfall fit fits the data.\n\n* ``symfall fit --z``")
    assert "[--y]" not in out
