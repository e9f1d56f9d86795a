"""The words every stage shares: the mixture families, the discretisations and the paper's
tables (Examples 1 and 2 of the paper, docs/paper.md §5), defined once.

The numbers are the paper's as printed; velocities are in the paper's unit (cm/s).
"""

from __future__ import annotations

__all__ = ["MAX_GAP_STEPS", "DEFAULT_SEED", "DEFAULT_REPLICATES", "FAMILIES", "DRIVES", "DEFAULT_ALPHA_RATIO", "PATH_POINTS", "PATH_RATIO", "DISCRETISATIONS", "PAPER_WEIGHT", "EXAMPLE1_SUPPORTS", "EXAMPLE1_MODES",
           "EXAMPLE2_PARTS", "EXAMPLE2_TABLE", "EXAMPLE2_MIDPOINTS"]

#: Longest gap between two samples (in median time steps) that the series reader's resampler fills
#: by default; a longer one is refused (``max_gap`` / ``--max-gap STEPS`` allows it).  Here, not in
#: :mod:`symfall.series.resampling`, so that the command line's help needs no numpy.
MAX_GAP_STEPS: float = 100
#: The default seed of every random thing (the fit's intervals, the report's simulations).
DEFAULT_SEED: int = 2026
#: The default bootstrap replicates of the fit's 95 % intervals.
DEFAULT_REPLICATES: int = 200

#: The nine-term fit's default L1 weight α as a fraction of α_max (the smallest α that zeroes
#: every free coefficient; ``symfall fit --alpha``), and ``--alpha path``'s grid: PATH_POINTS
#: values log-spaced from α_max down to PATH_RATIO·α_max.  Here, not in
#: :mod:`symfall.learning.lasso`, so that the command line's help needs no numpy.
DEFAULT_ALPHA_RATIO: float = 1e-3
PATH_POINTS: int = 31
PATH_RATIO: float = 1e-6

#: The distribution families of a part of the velocity (Section 3.1 of the paper).
FAMILIES: tuple[str, ...] = ("uniform", "wigner", "triangular")

#: The drive's time structures (``symfall match --drive``, a model file's ``mixture.noise``): the
#: paper's iid draw of the part, the two-state (regime-switching) chain over the parts, the
#: explicit-duration (semi-Markov) chain; the last two are beyond the paper (docs/paper.md §7).
DRIVES: tuple[str, ...] = ("iid", "markov", "semi-markov")

#: The drives a model can be matched with (``symfall match --drive``, ``SoftLasso.matched``):
#: the simulator's :data:`DRIVES` and "memory", the two-state chain whose persistence κ and
#: persistent share r are the likelihood's drive memory, written as a "markov" mixture
#: (:mod:`symfall.mixtures.memory_drive`, docs/paper.md §10).
MATCH_DRIVES: tuple[str, ...] = DRIVES + ("memory",)

#: The report's figures are numbered 1 … REPORT_FIGURES (docs/report.md; Figure 14, the
#: out-of-sample comparison of §8, is the last).
REPORT_FIGURES: int = 14

#: The soft-Lasso discretisations: as printed (2ω² in the soft-Lasso term), or consistent with
#: the plain second difference (ω²); docs/paper.md §3.
DISCRETISATIONS: tuple[str, ...] = ("paper", "consistent")

#: The paper's weight w of the low-velocity part (the share of time spent there).
PAPER_WEIGHT: float = 0.9683

#: Example 1's rule-of-thumb supports (velocity) and triangular modes.
EXAMPLE1_SUPPORTS: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 4.0), (7.0, 9.0))
EXAMPLE1_MODES: tuple[float, float] = (2.5, 8.0)

#: Example 2's part moments (m1, σ1²) and (m2, σ2²), and the weight w.
EXAMPLE2_PARTS: dict[str, float] = {
    "weight": PAPER_WEIGHT, "m1": 2.0431, "var1": 0.7461, "m2": 7.0094, "var2": 0.7991,
}

#: Example 2's printed table: family → ((a1, b1), (a2, b2)); triangular rows are (a, c, b).
EXAMPLE2_TABLE: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "wigner": ((0.3155, 3.7706), (5.2216, 8.7973)),
    "uniform": ((0.5470, 3.5392), (5.4610, 8.5577)),
    "triangular": ((0.6740, 0.9752, 4.4800), (5.1118, 6.5112, 9.4053)),
}

#: The supports' midpoints (a + b)/2 that Example 2's triangular rows keep ("geometrical center").
EXAMPLE2_MIDPOINTS: tuple[float, float] = (2.5770, 7.25855)
