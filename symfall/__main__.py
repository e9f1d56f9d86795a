"""``python -m symfall`` and the ``symfall`` console script (:func:`run`): the command line."""

import os
import sys


def run() -> None:
    """Run the command line (:func:`symfall.cli.console_main`).

    A Ctrl-C while the command line is still being imported, before its own handler is in
    place, ends the process as every other Ctrl-C does: status 130 and the one error line, no
    traceback (only the interpreter's own start-up, before this function runs, is Python's).
    """
    try:
        from .cli import console_main, exit_interrupted
    except KeyboardInterrupt:
        try:
            sys.stderr.write("symfall: error: interrupted\n")
            sys.stderr.flush()
        finally:
            os._exit(130)
    try:
        console_main()
    except KeyboardInterrupt:  # before its handler was in place, or after the command
        exit_interrupted()


if __name__ == "__main__":
    run()
