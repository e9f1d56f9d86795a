"""What each stage of :func:`symfall.report.run_report` hands to the next: one frozen record per
stage, made whole by the stage and never filled in afterwards.

1. :class:`FittedSeries` (:func:`symfall.report.fitting.read_and_fit`): the series, the fit with
   its intervals, the uncorrected fit beside it;
2. :class:`Superpositions` (the six superpositions with their ε);
3. :class:`Drawn` (the figures, the pattern statistics, section 8's numbers and the
   self-consistency refit, from one pool of jobs);
4. :class:`ReportSettings`: the run's settings as ``report.json`` records them.

:func:`symfall.report.results.report_result` turns the four into ``report.json``'s content.
Velocities in the data's unit, time in steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

if TYPE_CHECKING:  # the annotations only: the records import nothing heavy
    from ..learning.estimator import FitResult
    from ..model import Model
    from ..series.arrays import Series

__all__ = ["FittedSeries", "Superpositions", "Drawn", "ReportSettings"]


@dataclass(frozen=True)
class FittedSeries:
    """Stage 1: the series read, its fit (``symfall fit``'s method) and what the report shows
    beside it.

    ``synthetic``: the series is the shipped benchmark; ``data_label`` how the report names it;
    ``fit_result`` the fit's differences, Θ and Gram matrix (Figure 2 reuses them);
    ``comparison`` the same fit without the tracking-noise correction; ``read_options`` the
    reader's keywords as given; ``intervals`` the 95 % intervals as the tables read them
    (:func:`symfall.report.fitting.interval_rows`, the paper's estimator's); ``note`` why the
    model is not the estimator asked for (its fit was inadmissible), or None."""

    series: Series
    model: Model
    synthetic: bool
    data_label: str
    fit_result: FitResult
    comparison: Model | None
    read_options: Mapping
    intervals: Mapping
    note: str | None = None


@dataclass(frozen=True)
class Superpositions:
    """Stage 2: the six superpositions (:data:`symfall.report.settings.SUPERPOSITIONS`).

    ``models``: name → the fit's model with that mixture and its ε; ``failed``: name → why it
    could not be built; ``notes``: name → the fallback it was built with, and why;
    ``rule_of_thumb``: Example 1's supports, where they came from and the rule
    (:func:`symfall.report.superpositions.rule_of_thumb_choice`)."""

    models: Mapping[str, Model]
    failed: Mapping[str, str]
    notes: Mapping[str, str]
    rule_of_thumb: Mapping


@dataclass(frozen=True)
class Drawn:
    """Stage 3, the figures' pool (:func:`symfall.report.pipeline.draw_figures`).

    ``files``: figure number → ``figures/NAME.png``; ``skipped``: figure number → why it is not
    there; ``data_stats`` and ``sims``: the pattern statistics of the data and of each
    superposition (empty without Figure 12); ``bursts``: the section "Persistent bursts" with
    section 8's out-of-sample validation under ``validation`` (None without Figure 13);
    ``refit``: the self-consistency check (None when it was not run); ``figure_data``: figure
    number → the digest of what it plots (:mod:`symfall.report.figure_data`)."""

    files: Mapping[str, str]
    skipped: Mapping[str, str]
    data_stats: Mapping
    sims: Mapping[str, Mapping]
    bursts: Mapping | None = None
    refit: Mapping | None = None
    figure_data: Mapping[str, Mapping] = field(default_factory=dict)


@dataclass(frozen=True)
class ReportSettings:
    """The run's settings as ``report.json`` records them: the seed, the pattern statistics'
    steps and runs per superposition, the models folder as given (None: ``DIR/models``) and
    whether the simulator's C was exported (``--codegen``)."""

    seed: int
    stats_steps: int
    stats_runs: int
    models_target: Path | str | None = None
    exported_c: bool = False
