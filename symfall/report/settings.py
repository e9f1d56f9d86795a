"""The report's fixed settings (the default seed, the random streams it derives from it, the
bootstrap replicates, the six superpositions) and the keywords it reads the series with."""

from __future__ import annotations

from typing import Any, Mapping

from .. import vocabulary
from ..errors import SymfallError

__all__ = ["DEFAULT_SEED", "STREAMS", "stream_key", "stream", "BOOTSTRAP_REPLICATES",
           "SUPERPOSITIONS", "BURST_FAMILIES", "series_keywords"]

#: Default seed of the report (every random thing derives from it) and bootstrap replicates of
#: the fit's intervals: the fit's own defaults (symfall.vocabulary), so that the report's fit is
#: ``symfall fit``'s.
DEFAULT_SEED: int = vocabulary.DEFAULT_SEED

#: The report's random streams, the one table of them.  Every random draw of ``symfall report
#: --seed S`` reads numpy's PCG64(SeedSequence(S, spawn_key=K)); K is the entry's prefix, then
#: the indices it names (i: the superposition's place in :data:`SUPERPOSITIONS`, j: a run).  A
#: simulation of M runs from one key K gives run j the key (*K, j) (symfall.simulate's seed rule).
#: The numbers are fixed: changing one changes the report's numbers.
STREAMS: dict[str, tuple[tuple[int, ...], str]] = {
    "scatter": ((), "Figure 2's subsample of the (v, v'') points: K = ()"),
    "bootstrap": ((0,), "the fit's intervals (symfall.learning.intervals): K = (0,), as "
                        "symfall fit --seed S draws them"),
    "figure": ((), "Figures 4–9, figure F: (F,), run j (F, j); Figure 10's nine starts (10,), "
                   "start j's run (10, j); Figure 11's run (11, 0)"),
    "patterns": ((12,), "superposition i's pattern statistics (section 6; section 8's iid runs "
                        "are these): (12, i), run j (12, i, j)"),
    "initial_values": ((13,), "superposition i's initial-value test: start j's runs (13, i, j, r), "
                              "the stationary runs (13, i, 9, r) after the nine starts"),
    "bursts": ((14,), "superposition i's regime-switching runs (section 8): (14, i), run j "
                      "(14, i, j)"),
    "refit": ((15,), "the self-consistency refit (section 1): its simulation (15,), its "
                     "refit's intervals the integer that stream draws first"),
    "validation": ((16,), "section 8's out-of-sample predictions: model k (0 iid, 1 the regime "
                          "chain, 2 the semi-Markov chain, 3 the drive's regimes), "
                          "simulated series i: (16, k, i), run "
                          "j (16, k, i, j)"),
    "observation": ((17,), "the tracking noise added to a simulation before its burst "
                           "statistics (observation space, symfall.patterns.bursts.observe): "
                           "section 8's iid runs (17, 0, i), its regime-switching runs (17, 1, "
                           "i), the validation's model k, series i (17, 2, k, i), section 6's "
                           "superposition i (17, 3, i)"),
}


#: The families whose moment-matched superposition section 8 uses (the first one built) for its
#: iid and regime-switching models.
BURST_FAMILIES: tuple[str, ...] = ("uniform", "triangular", "wigner")

def stream_key(name: str, *index: int) -> tuple[int, ...]:
    """The spawn key of the report's stream ``name`` (:data:`STREAMS`) and its indices."""
    return (*STREAMS[name][0], *(int(k) for k in index))


def stream(seed: int, name: str, *index: int):
    """numpy's SeedSequence(seed, spawn_key=:func:`stream_key` (name, *index))."""
    import numpy as np  # here: the command line reads this module's defaults at start-up

    return np.random.SeedSequence(int(seed), spawn_key=stream_key(name, *index))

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
