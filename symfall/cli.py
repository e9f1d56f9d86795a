"""The ``symfall`` command line.

Each sub-command lives in its own module ``symfall.commands.<name>`` exposing
``register(subparsers)``, which adds its parser and sets ``func`` (a callable taking the parsed
arguments and returning the exit status).  This module only composes them and turns every
:class:`~symfall.errors.SymfallError` into one line ``symfall: error: …`` on stderr with its exit
status (2 for bad input, 3 for an inadmissible result).
"""

from __future__ import annotations

import _thread
import argparse
import contextlib
import importlib
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Sequence

from . import __version__
from .errors import SymfallError
from .commands.arguments import Parser
from .commands.helptext import polish_parser
from .inputs import command_inputs
from .temporaries import remove_live  # (imported now: a Ctrl-C path must not wait on an import)

#: Sub-command modules, in the order ``symfall --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "report", "check", "epsilon", "inspect", "fit", "show", "predict", "match", "simulate",
    "codegen",
    "patterns", "data", "bench", "sweep", "campaign",
)


class _Warnings:
    """Warnings of one command, held back and printed as ``symfall: warning: …`` lines.

    They are printed when the command ends normally, each once, unless ``--quiet``; when it
    fails, its ``symfall: error:`` line is the first line on stderr and they are dropped (they
    were about work that did not come to anything).  Warnings from numpy and CasADi are reworded
    with where symfall met them.
    """

    def __init__(self):
        self.lines: list[str] = []

    def show(self, message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if " encountered in " in text:  # numpy's floating-point warnings
            text = (f"numerical warning at {Path(filename).name}:{lineno}: {text} (a result may "
                    "be inf or NaN)")
        line_ = f"symfall: warning: {text}"
        if line_ not in self.lines:
            self.lines.append(line_)

    def flush(self, quiet: bool) -> None:
        if not quiet:
            for line_ in self.lines:
                print(line_, file=sys.stderr)
        self.lines.clear()


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, with every available sub-command registered."""
    parser = Parser(
        prog="symfall", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Data-driven symbolic stochastic models of a ball falling in a "
        "non-Newtonian fluid (the soft-Lasso model of Wu & Yang).",
    )
    parser.add_argument("--version", action="version", version=f"symfall {__version__}")
    parser.add_argument("-q", "--quiet", dest="global_quiet", action="store_true",
                        help="print no warnings (errors are always printed)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"symfall.commands.{name}")
        except ModuleNotFoundError as exc:  # a command not (yet) shipped
            if exc.name == f"symfall.commands.{name}":
                continue
            raise
        module.register(sub)
    polish_parser(parser)  # plain-text --help with an example each (symfall.commands.helptext)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    held = _Warnings()
    _ERROR_PRINTED.clear()
    _PRINTED_STATUS.clear()
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = held.show
        status, args = _run(argv)
    if status == 0 or status is None:
        quiet = bool(getattr(args, "quiet", False) or getattr(args, "global_quiet", False))
        held.flush(quiet)
    return int(status or 0)


def _run(argv: Sequence[str] | None) -> tuple[int, argparse.Namespace | None]:
    """Parse and run one command; every failure becomes one ``symfall: error:`` line."""
    args = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return 2, args
        with command_inputs(args.command):  # no output may replace one of its inputs
            return int(args.func(args) or 0), args
    except SymfallError as exc:
        return _error(" ".join(str(exc).split()), exc.exit_status), args  # always one line
    except KeyboardInterrupt:
        return _error("interrupted", 130), args
    except BrokenPipeError:  # e.g. `symfall simulate ... | head`
        return 0, args
    except MemoryError:
        return _error("not enough memory for this request (fewer steps, trajectories or "
                      "samples)", 2), args
    except RecursionError:
        return _error("the input is nested too deeply to be read", 2), args
    except OSError as exc:  # the environment, not the input: a full disk, /dev/full, …
        if _INTERRUPTED.is_set():
            return _error("interrupted", 130), args
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        return _error(f"{exc.strerror or exc}{where}", 2), args
    except Exception:
        if _INTERRUPTED.is_set():  # a library turned the KeyboardInterrupt into its own error
            return _error("interrupted", 130), args
        raise


def _error(message: str, status: int) -> int:
    """Print the one error line (the first only) and return the status it goes with: once a
    line is printed, its status stands (a Ctrl-C after it does not turn it into 130)."""
    with _EXIT_LOCK:
        if not _ERROR_PRINTED.is_set():
            _ERROR_PRINTED.set()
            _PRINTED_STATUS[:] = [status]
            print(f"symfall: error: {message}", file=sys.stderr, flush=True)
    return _PRINTED_STATUS[0] if _PRINTED_STATUS else status


# --------------------------------------------------------------------------------------------
# Ctrl-C: the console entry point
# --------------------------------------------------------------------------------------------
#: Seconds from SIGINT after which the watchdog ends the process itself (the bound is 1 s).
INTERRUPT_GRACE_S = 0.8
_EXIT_LOCK = threading.Lock()
_INTERRUPTED = threading.Event()
_ERROR_PRINTED = threading.Event()
#: The status of the error line printed (empty until one is): the status the process ends with.
_PRINTED_STATUS: list[int] = []


def _watchdog() -> None:
    """After Ctrl-C: if the command has not ended by itself within the grace time (a library
    that swallowed the KeyboardInterrupt, a long call without a check), remove this process's
    temporaries and staging folders and exit with status 130, the error line printed once."""
    time.sleep(INTERRUPT_GRACE_S)
    with _EXIT_LOCK:
        remove_live()
        if not _ERROR_PRINTED.is_set():
            print("symfall: error: interrupted", file=sys.stderr, flush=True)
        os._exit(_PRINTED_STATUS[0] if _PRINTED_STATUS else 130)


def _on_sigint(signum, frame) -> None:
    if not _INTERRUPTED.is_set():
        _INTERRUPTED.set()
        threading.Thread(target=_watchdog, name="symfall-interrupt", daemon=True).start()
    raise KeyboardInterrupt


def _unraisable(args) -> None:
    """A KeyboardInterrupt raised where Python cannot propagate it (a weakref callback, a
    finaliser) is not printed and lost: it is delivered again, from another thread, a moment
    later, where it can unwind the command (the watchdog still bounds the time).  A SIGINT
    that Python could not hand to a handler because :func:`_leave` had just set it aside
    ("Signal 2 ignored due to race condition") counts as the Ctrl-C it was."""
    if isinstance(args.exc_value, KeyboardInterrupt):
        threading.Timer(0.01, _thread.interrupt_main).start()
        return
    if isinstance(args.exc_value, OSError) and "race condition" in str(args.exc_value):
        _INTERRUPTED.set()
        return
    sys.__unraisablehook__(args)


def _note_sigint(signum, frame) -> None:
    """SIGINT once the command has ended: recorded, not raised (see :func:`_leave`)."""
    _INTERRUPTED.set()


def _leave(status: int) -> None:
    """End the process with ``status``, or with 130 and the error line after a Ctrl-C.

    Once the command has returned, a SIGINT is first recorded (not raised), then ignored: Python
    resets a handler of its own to the default while it shuts down, so a Ctrl-C in that last
    moment would otherwise kill the process by the signal (status −2) without a word.  A Ctrl-C
    that came before the command's status was settled gives 130 and the error line.
    """
    signal.signal(signal.SIGINT, _note_sigint)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if _PRINTED_STATUS and _PRINTED_STATUS[0] != 130:
        sys.exit(_PRINTED_STATUS[0])  # the command failed, said so, and a Ctrl-C came after
    if status == 130 or _INTERRUPTED.is_set():
        exit_interrupted()
    sys.exit(status)


def exit_interrupted() -> None:
    """End the process at once with status 130, the error line printed once, after removing
    this process's temporaries (a later Ctrl-C is ignored meanwhile)."""
    with contextlib.suppress(ValueError):  # (not in the main thread: it is ending anyway)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    with _EXIT_LOCK:
        remove_live()
        if not _ERROR_PRINTED.is_set():
            _ERROR_PRINTED.set()
            print("symfall: error: interrupted", file=sys.stderr)
        with contextlib.suppress(OSError, ValueError):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(_PRINTED_STATUS[0] if _PRINTED_STATUS else 130)


def console_main() -> None:
    """The ``symfall`` console script and ``python -m symfall``: :func:`main`, with Ctrl-C bounded.

    SIGINT raises KeyboardInterrupt as usual (every output's staging is removed on the way out)
    and starts a watchdog that ends the process within a second in any case.  An interrupted
    command exits at once after its error line, without the interpreter's slow teardown.
    """
    signal.signal(signal.SIGINT, _on_sigint)
    sys.unraisablehook = _unraisable
    # multiprocessing's resource tracker (started by a sweep's local cluster) takes its warning
    # options from here: after a Ctrl-C it still unlinks what the workers left, without a
    # "leaked semaphore objects" line after the error line
    sys.warnoptions.append("ignore::UserWarning:multiprocessing.resource_tracker")
    status = 130
    try:
        status = main()
    except KeyboardInterrupt:  # after the command, while its warnings were printed
        pass
    finally:  # first (a C call, where no pending Ctrl-C is raised): record, do not raise, one
        signal.signal(signal.SIGINT, _note_sigint)  # that comes from here on (see _leave)
    _leave(status)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
