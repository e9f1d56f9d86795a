"""The ``--help`` texts in plain text, with an example each (applied by :mod:`symfall.cli`).

The command modules write their descriptions as reStructuredText docstrings (double-backquoted
literals, roles such as ``:mod:`x```, ``::`` before a literal block, emphasis).  :func:`plain`
turns such a text into what a terminal shows well; :func:`polish_parser` applies it to a parser
and its sub-parsers, drops a description's opening synopsis (argparse prints the usage line
already) and adds the command's example from :data:`EXAMPLES` as the epilog.
"""

from __future__ import annotations

import argparse
import re
import textwrap

__all__ = ["EXAMPLES", "plain", "drop_synopsis", "polish_parser"]

#: One example per command (``"data benchmark"`` for a sub-command's sub-command): the lines
#: shown under "Example:" at the end of its ``--help``.
EXAMPLES: dict[str, tuple[str, ...]] = {
    "symfall": ("symfall report -o my-report      # the whole method on the shipped benchmark",),
    "report": ("symfall report --data drops.csv --group drop --supports 5,35,50,85 -o my-report",
               "symfall report --data tracker.csv --position-col y --scale 0.0125cm --trim auto"
               " -o my-report"),
    "check": ("symfall check",),
    "epsilon": ("symfall epsilon --omega2 0.0384 --lam 0.1045 --k2 1.876",),
    "inspect": ("symfall inspect tracks.csv --position-col y --fps 50 --scale 0.0125cm"
                " --plot tracks.png",),
    "fit": ("symfall fit drops.csv --group drop -o model.json",),
    "show": ("symfall show model.json",),
    "predict": ("symfall predict model.json drops.csv --group drop --steps 10 -o forecast.csv",),
    "match": ("symfall match triangular --mean 2.0431 --var 0.7461 --midpoint 2.577",
              "symfall match --model model.json --family uniform",
              "symfall match --model model.json --family uniform --drive markov"),
    "simulate": ("symfall simulate model.json --steps 2000 --seed 1 -o run.npy",),
    "codegen": ("symfall codegen model.json -o c-model && make -C c-model",),
    "patterns": ("symfall patterns run.npy --model model.json",),
    "data": ("symfall data benchmark -o benchmark.csv",),
    "data benchmark": ("symfall data benchmark -o benchmark.csv --seed 1 --samples 20000",),
    "data path": ("symfall data path",),
    "data campaign": ("symfall data campaign -o example && symfall campaign example/campaign.toml"
                      " -o results",),
    "bench": ("symfall bench simulate --steps 100000",),
    "sweep": ("symfall sweep docs/sweep-example.toml -o results.csv --workers 2",),
    "campaign": ("symfall campaign campaign.toml -o results --workers 2",),
}

_WIDTH = 96  # the docstrings' line length
_ROLE = re.compile(r":(?:mod|func|class|meth|data|attr|obj|exc|ref|doc|term|py:\w+):`~?([^`]+)`")
_LITERAL = re.compile(r"``(.+?)``", re.DOTALL)
_STRONG = re.compile(r"\*\*(\S(?:.*?\S)?)\*\*")
_EMPHASIS = re.compile(r"(?<![\w*])\*(\S(?:[^*\n]*?\S)?)\*(?![\w*])")
_INTERPRETED = re.compile(r"(?<![\w`])`([^`\n]+)`(?![\w`])")


def _role_target(match: re.Match) -> str:
    """A role's text: ``~a.b.c`` shows ``c``, ``a <b>`` shows ``a``."""
    text = match.group(1)
    text = re.sub(r"\s*<[^>]*>$", "", text)
    return text.rsplit(".", 1)[-1] if match.group(0).split("`", 1)[1].startswith("~") else text


def plain(text: str | None) -> str | None:
    """``text`` without reStructuredText markup: roles (``:mod:`x``` → x), literals
    (````x```` → x), emphasis (``*x*``, ``**x**`` → x), interpreted text (```x``` → x) and the
    ``::`` that opens a literal block (→ ``:``); line breaks and indentation are kept."""
    if not text:
        return text
    out = _ROLE.sub(_role_target, text)
    out = _LITERAL.sub(lambda m: m.group(1), out)
    out = _STRONG.sub(lambda m: m.group(1), out)
    out = _EMPHASIS.sub(lambda m: m.group(1), out)
    out = _INTERPRETED.sub(lambda m: m.group(1), out)
    out = re.sub(r"(\S)\s*::(\s*)$", r"\1:\2", out, flags=re.MULTILINE)
    return out


def drop_synopsis(text: str, prog_words: str) -> str:
    """``text`` without the usage synopsis it repeats: a paragraph opening with
    ``symfall CMD [OPTIONS…]`` keeps ``symfall CMD`` and what follows the synopsis (a paragraph
    that is only the synopsis is dropped); bullets (several forms of a command) are kept."""
    paragraphs = re.split(r"\n\s*\n", text.strip("\n"))
    literal = re.compile(r"``(" + re.escape(prog_words) + r")(\s[^`]*)?``", re.DOTALL)
    out = []
    for para in paragraphs:
        m = literal.match(para.lstrip())
        options = m.group(2) if m else None
        if options and re.search(r"[\[\-]", options) and not re.match(r"\s+[a-z]+\s", options):
            rest = para.lstrip()[m.end():].strip()
            if not rest:
                continue
            glue = "" if rest[0] in ":;,." else " "
            para = textwrap.fill(f"{m.group(1)}{glue}{' '.join(rest.split())}", width=_WIDTH)
        out.append(para)
    return "\n\n".join(out) + "\n"


def _example_epilog(key: str, epilog: str | None) -> str:
    """The epilog with the command's example appended (its own text, plain, kept first)."""
    lines = EXAMPLES.get(key)
    text = plain(epilog).rstrip() + "\n\n" if epilog else ""
    if not lines or "Example" in text:
        return text
    word = "Example" if len(lines) == 1 else "Examples"
    return text + f"{word}:\n" + "".join(f"  {line}\n" for line in lines)


def polish_parser(parser: argparse.ArgumentParser, key: str = "symfall") -> None:
    """Plain descriptions, options' help and epilogs with an example, for ``parser`` and every
    sub-parser below it (raw description formatting, so that the example's lines stay lines)."""
    prog_words = "symfall" if key == "symfall" else f"symfall {key}"
    if parser.description:
        parser.description = plain(drop_synopsis(parser.description, prog_words))
    parser.epilog = _example_epilog(key, parser.epilog)
    if parser.formatter_class is argparse.HelpFormatter:
        parser.formatter_class = argparse.RawDescriptionHelpFormatter
    for action in parser._actions:  # argparse keeps them here; there is no public accessor
        if isinstance(action.help, str):
            action.help = plain(action.help)
        choices = getattr(action, "choices", None)
        if isinstance(choices, dict):  # a sub-parsers action: its parsers and their one-liners
            for sub_action in getattr(action, "_choices_actions", ()):
                sub_action.help = plain(sub_action.help)
            for name, sub in choices.items():
                polish_parser(sub, name if key == "symfall" else f"{key} {name}")
