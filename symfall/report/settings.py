"""The report's fixed settings (the default seed, the bootstrap replicates, the six
superpositions) and the keywords it reads the series with."""

from __future__ import annotations

from typing import Any, Mapping

from .. import vocabulary
from ..errors import SymfallError

__all__ = ["DEFAULT_SEED", "BOOTSTRAP_REPLICATES", "SUPERPOSITIONS", "series_keywords"]

#: Default seed of the report (every random thing derives from it) and bootstrap replicates of
#: the fit's intervals: the fit's own defaults (symfall.vocabulary), so that the report's fit is
#: ``symfall fit``'s.
DEFAULT_SEED: int = vocabulary.DEFAULT_SEED
BOOTSTRAP_REPLICATES: int = vocabulary.DEFAULT_REPLICATES

#: The six superpositions: (name, family, source, figure number).
SUPERPOSITIONS: tuple[tuple[str, str, str, int], ...] = tuple(
    (f"{'rot' if source == 'rule-of-thumb' else 'mm'}-{family}", family, source, fig)
    for fig, family, source in (
        (4, "wigner", "rule-of-thumb"), (5, "uniform", "rule-of-thumb"),
        (6, "triangular", "rule-of-thumb"), (7, "wigner", "moment-matched"),
        (8, "uniform", "moment-matched"), (9, "triangular", "moment-matched"))
)


def series_keywords(time_col: str | None = None, velocity_col: str | None = None,
                    group_col: str | None = None, max_gap: float | None = None,
                    extra: Mapping[str, Any] | None = None) -> dict:
    """The keywords :func:`symfall.series.reading.read_series` reads the report's series with.

    The column options of ``symfall fit`` (``--time-col``, ``--velocity-col``, ``--group``,
    ``--max-gap``) and ``extra``, the reader's further input options (positions, frames, scale,
    trimming: whatever :mod:`symfall.commands.arguments` turns the command line into).  A keyword
    given twice with two values is refused.
    """
    out: dict[str, Any] = {"time_col": time_col, "velocity_col": velocity_col,
                           "group_col": group_col, "max_gap": max_gap}
    for key, value in dict(extra or {}).items():
        if out.get(key) is not None and value is not None and out[key] != value:
            raise SymfallError(f"the series option {key} is given twice ({out[key]!r} and "
                               f"{value!r})")
        if value is not None or key not in out:
            out[key] = value
    return out
