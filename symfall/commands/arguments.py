"""The argument helpers every sub-command shares (one place, as dask's ``distributed/cli``).

:class:`Parser` turns argparse's usage errors into one line ``symfall: error: …`` with exit
status 2; the option helpers add the options that several commands take with one definition.
"""

from __future__ import annotations

import argparse

from ..errors import SymfallError

__all__ = ["Parser", "max_gap_type", "add_max_gap_argument"]


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line ``symfall: error: …``, exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        raise SymfallError(message)


def max_gap_type(text: str) -> float:
    """``--max-gap STEPS``: a number of time steps > 0 (``inf`` allowed)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a number of time steps > 0, got {text!r}")
    return value


def add_max_gap_argument(group) -> None:
    """The ``--max-gap STEPS`` option of the series reader (``fit``, ``report``)."""
    from ..series.reading import MAX_GAP_STEPS

    group.add_argument("--max-gap", metavar="STEPS", type=max_gap_type, default=None,
                       help="longest gap between two samples, in median time steps, that "
                            f"resampling fills (default {MAX_GAP_STEPS:g}); a longer one is refused")
