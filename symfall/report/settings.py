"""The report's fixed settings: the default seed, the bootstrap replicates, the six superpositions."""

from __future__ import annotations

__all__ = ["DEFAULT_SEED", "BOOTSTRAP_REPLICATES", "SUPERPOSITIONS"]

#: Default seed of the report (every random thing derives from it).
DEFAULT_SEED: int = 2026

#: Bootstrap replicates of the coefficient intervals.
BOOTSTRAP_REPLICATES: int = 999

#: The six superpositions: (name, family, source, figure number).
SUPERPOSITIONS: tuple[tuple[str, str, str, int], ...] = tuple(
    (f"{'rot' if source == 'rule-of-thumb' else 'mm'}-{family}", family, source, fig)
    for fig, family, source in (
        (4, "wigner", "rule-of-thumb"), (5, "uniform", "rule-of-thumb"),
        (6, "triangular", "rule-of-thumb"), (7, "wigner", "moment-matched"),
        (8, "uniform", "moment-matched"), (9, "triangular", "moment-matched"))
)
