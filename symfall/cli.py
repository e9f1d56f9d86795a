"""The ``symfall`` command line.

Each sub-command lives in its own module ``symfall.commands.<name>`` exposing
``register(subparsers)``, which adds its parser and sets ``func`` (a callable taking the parsed
arguments and returning the exit status).  This module only composes them and turns every
:class:`~symfall.errors.SymfallError` into one line ``symfall: error: …`` on stderr with its exit
status (2 for bad input, 3 for an inadmissible result).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from typing import Sequence

from . import __version__
from .errors import SymfallError

#: Sub-command modules, in the order ``symfall --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "report", "check", "epsilon", "fit", "show", "match", "simulate", "codegen", "patterns",
    "data", "bench", "sweep",
)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line ``symfall: error: …``, exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        raise SymfallError(message)


def _warning_line(message, category, filename, lineno, file=None, line=None):
    print(f"symfall: warning: {message}", file=sys.stderr if file is None else file)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, with every available sub-command registered."""
    parser = _Parser(
        prog="symfall",
        description="Data-driven symbolic stochastic models of a ball falling in a "
        "non-Newtonian fluid (the soft-Lasso model of Wu & Yang).",
    )
    parser.add_argument("--version", action="version", version=f"symfall {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"symfall.commands.{name}")
        except ModuleNotFoundError as exc:  # a command not (yet) shipped
            if exc.name == f"symfall.commands.{name}":
                continue
            raise
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    warnings.showwarning = _warning_line
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return 2
        return int(args.func(args) or 0)
    except SymfallError as exc:
        message = " ".join(str(exc).split())  # always one line
        print(f"symfall: error: {message}", file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print("symfall: error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `symfall simulate ... | head`
        return 0
    except MemoryError:
        print("symfall: error: not enough memory for this request (fewer steps, trajectories or "
              "samples)", file=sys.stderr)
        return 2
    except OSError as exc:  # the environment, not the input: a full disk, /dev/full, …
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"symfall: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
