r"""The main job: the whole method on one series, as figures, tables and model files.

:func:`run_report` (``symfall report``) does, in order:

1. read the series (default: the shipped synthetic benchmark, :mod:`symfall.benchmark_data`) and
   fit the paper's four-term ADE (model-equation) by least squares (``--terms paper --alpha 0``,
   β9 = 1), with moving-block bootstrap 95 % intervals of the coefficients and of ω², c, d;
2. the derived parameters v̄, σ², λ, ω², c, d, k² and the two parts (Otsu's split);
3. the six superpositions: Example 1 (rule of thumb: for the benchmark the paper's supports
   [1, 4] and [7, 9] with triangular modes 2.5 and 8, for any other series supports read off its
   two parts or given, :mod:`symfall.report.superpositions`) and Example 2 (moment matched to the
   two parts, with the named fallback when a triangular match is infeasible), each for the
   Wigner, uniform and triangular families; for each, v̄ and σ_η² from the superposition, k², every root of the ε
   equation (epsilonequation) and the selected one (:func:`symfall.matching.mixture_for_model`);
4. the simulations (newmain, generated-C backend) and Figures 1–13 (:mod:`symfall.figures`);
5. the pattern statistics (:mod:`symfall.patterns`) of the data and of every simulation, the
   latter over ``stats_runs`` runs of ``stats_steps`` steps from random initial values, and
   the section "Persistent bursts (beyond the paper)" with Figure 13: the regime-switching
   model beside the iid one and the data, scored against issue 13's targets
   (:mod:`symfall.report.bursts`);
6. ``report.md`` (Markdown tables), ``report.json`` (every number), the figures, and the model
   files (the fit, and one per superposition with its mixture) with their exported C
   (:func:`symfall.codegen.export_c`).

Everything is written into a staging folder beside the output and moved into place at the end
(:class:`symfall.io.OutputFolder`), so an error leaves no half-written report; the folders carry a
manifest, and a folder holding anything the manifest does not list is refused, never replaced.  Every random thing derives from ``seed``: bootstrap
resampling uses PCG64(SeedSequence(seed, spawn_key=(0,))), Figure F's runs use
SeedSequence(seed, spawn_key=(F, j)), the pattern statistics of superposition i use
SeedSequence(seed, spawn_key=(12, i)), its regime-switching twin (section "Persistent bursts")
SeedSequence(seed, spawn_key=(14, i)).  Units: time in steps (one step = one sample) unless it
says seconds; velocities in the data's unit.

The pieces: the progress lines (:mod:`symfall.report.progress`), the fixed settings
(:mod:`symfall.report.settings`), ``report.json``'s content (:mod:`symfall.report.results`),
``report.md`` (:mod:`symfall.report.markdown`, its findings :mod:`symfall.report.findings`).
"""

from __future__ import annotations

import contextlib
import json
import numbers
import os
import sys
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InadmissibleError, SymfallError
from ..folders import OutputFolder
from ..learning.bootstrap import block_bootstrap, block_length, coefficient_intervals  # noqa: F401
from .markdown import report_markdown
from .progress import Progress
from .results import ReportRun, fill_data_matching, jsonable, matching_rows, report_result
from .settings import BOOTSTRAP_REPLICATES, DEFAULT_SEED, SUPERPOSITIONS, series_keywords

__all__ = [
    "DEFAULT_SEED",
    "BOOTSTRAP_REPLICATES",
    "SUPERPOSITIONS",
    "block_bootstrap",
    "block_length",
    "draw_figures",
    "pattern_comparison",
    "run_report",
]

#: The least count of each of run_report's counts (an integer at least this).
_LEAST = {"seed": 0, "replicates": 99, "stats_steps": 1000, "stats_runs": 2}


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------
def _read(data, columns: Mapping[str, str | None]) -> tuple[Any, bool, str]:
    """The series (default the shipped benchmark), whether it is the benchmark, and its label."""
    from ..series.synthetic import benchmark_path
    from ..series.reading import read_series

    from ..io import file_sha256

    path = Path(data) if data is not None else benchmark_path()
    series = read_series(path, **columns)  # its sha256 is the file's, hashed as it was read
    shipped = benchmark_path()
    synthetic = shipped.is_file() and series.sha256 == file_sha256(shipped)
    label = "the shipped synthetic benchmark series" if synthetic else str(path)
    return series, synthetic, label


def run_report(data: str | os.PathLike | None = None, out_dir: str | os.PathLike = "symfall-report",
               models_dir: str | os.PathLike | None = None, seed: int = DEFAULT_SEED,
               replicates: int = BOOTSTRAP_REPLICATES, stats_steps: int = 100_000,
               stats_runs: int = 8, progress: bool = True, time_col: str | None = None,
               velocity_col: str | None = None, group_col: str | None = None,
               max_gap: float | None = None, constraint: str = "soft-lasso",
               smooth: str | tuple[int, int] | None = "auto", supports=None,
               read_options: Mapping[str, Any] | None = None,
               figures: set[int] | None = None) -> dict:
    """Run the whole method on a series and write the report (module docstring).

    Parameters
    ----------
    data : path, optional
        The series (``symfall fit``'s reader, with ``time_col``, ``velocity_col``,
        ``group_col``, ``max_gap`` and ``read_options``, its further keywords, as
        :func:`symfall.report.settings.series_keywords` gathers them); default the benchmark.
    out_dir, models_dir : path
        Report folder (``report.md``, ``report.json``, ``figures/``) and model files with their
        C (default ``out_dir/models``): each new, empty or a previous output unchanged (its
        manifest), else refused.
    seed, replicates, stats_steps, stats_runs : int; progress : bool
        The seed every random thing derives from (module docstring); bootstrap replicates;
        steps and runs of each superposition's pattern statistics; a line a stage on stderr.
    constraint : {"soft-lasso", "none"}; smooth : "auto", None or (window, order)
        The fit's constraint (default the soft Lasso's E ζ = 0, docs/paper.md §2; the
        unconstrained fit on raw differences is shown beside it) and derivatives ("auto":
        chosen from the series' tracking-noise estimate).
    supports : ((a1, b1), (a2, b2)), optional
        Example 1's supports in the data's velocity unit (``--supports``); default the paper's
        [1, 4] and [7, 9] for the shipped benchmark, else read off the data's two parts.
    figures : set of int, optional
        The figures to draw (default all thirteen; the pattern statistics come with Figure 12,
        the section "Persistent bursts" with Figure 13).

    Returns the ``report.json`` content.  Raises :class:`SymfallError` for bad input and
    :class:`InadmissibleError` when the four-term fit is not admissible.
    """
    _check_counts(seed=seed, replicates=replicates, stats_steps=stats_steps, stats_runs=stats_runs)
    out_folder, models_folder = _output_folders(out_dir, models_dir)
    t_start, step = time.perf_counter(), Progress(total=6, enabled=progress)
    run = _read_and_fit(step, data, {"constraint": constraint, "smooth": smooth},
                        series_keywords(time_col=time_col, velocity_col=velocity_col,
                                        group_col=group_col, max_gap=max_gap,
                                        extra=read_options))
    intervals = _bootstrap_intervals(step, run, seed, replicates)
    _superpose(step, run, supports)
    with contextlib.ExitStack() as stack:  # on success: models folder swapped in, then the report
        staging, models_staging, figdir = _staging_folders(stack, out_folder, models_folder)
        _write_models(step, run, models_staging)
        drawn = _figures_and_statistics(step, run, figdir, seed, stats_steps, stats_runs,
                                        _wanted(figures))
        result = _write_report(step, run, staging, intervals, drawn, t_start, seed=seed,
                               replicates=replicates, stats_steps=stats_steps,
                               stats_runs=stats_runs, out_dir=out_folder.target,
                               models_target=models_dir)
    if progress:
        print(f"symfall: read {run.series.describe()}\nreport written to "  # columns, units, trim
              f"{Path(str(out_dir)) / 'report.md'} ({result['seconds']:.1f} s)", file=sys.stderr)
    return result


def _wanted(figures) -> set[int]:
    """The figure numbers to draw (all thirteen by default); refused outside 1–13."""
    if figures is None:
        return set(range(1, 14))
    want = {int(k) for k in figures}
    if not want or not want <= set(range(1, 14)):
        raise SymfallError(f"figures must be numbers from 1 to 13, got {sorted(figures)}")
    return want


def _check_counts(**counts: Any) -> None:
    """Refuse a count that is not an integer at least its :data:`_LEAST` (one-line error)."""
    for name, value in counts.items():
        least = _LEAST[name]
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
            raise SymfallError(f"{name} must be an integer >= {least}, got {value!r}")


def _output_folders(out_dir, models_dir) -> tuple[OutputFolder, OutputFolder | None]:
    """The report's and the models' output folders (checked); refused when one holds the other."""
    out_folder = OutputFolder(out_dir, "-o", kind="report")
    models_folder = (OutputFolder(models_dir, "--models", kind="models") if models_dir is not None
                     else None)
    target = out_folder.target
    models_target = models_folder.target if models_folder is not None else None
    if models_target is not None and (models_target == target or target in models_target.parents
                                      or models_target in target.parents):
        raise SymfallError(f"--models {models_dir} and -o {out_dir} must not be one inside the "
                           "other (leave --models out for DIR/models)")
    return out_folder, models_folder


def _read_and_fit(step: Progress, data, fit_options: Mapping[str, Any],
                  columns: Mapping[str, Any]) -> ReportRun:
    """Stage 1: read the series and fit the four-term ADE (model-equation), β9 = 1, α = 0, with
    the report's constraint and smoothing; the unconstrained fit on raw differences beside it."""
    from ..learning.estimator import estimate

    with step("reading the series and fitting the four-term ADE (least squares, β9 = 1)"):
        series, synthetic, label = _read(data, columns)
        fitted = estimate(series, alpha=0.0, terms="paper", **fit_options)
        plain = estimate(series, alpha=0.0, terms="paper")  # shown beside it
        model = fitted.model
        if not model.admissible:
            raise InadmissibleError(f"the four-term fit is not admissible: {model.reason}")
        if data is None:
            model = _portable_data_path(model)
    return ReportRun(series=series, model=model, synthetic=synthetic, data_label=label,
                     fit_result=fitted, comparison=plain.model,
                     read_options={k: v for k, v in columns.items() if v is not None})


def _bootstrap_intervals(step: Progress, run: ReportRun, seed: int, replicates: int) -> dict:
    """Stage 2: moving-block bootstrap 95 % intervals of the β's and of ω², c, d (stream (0,)),
    on the fit's own library matrix."""
    with step(f"block-bootstrap 95 % intervals ({replicates} replicates)"):
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(0,))))
        intervals = coefficient_intervals(run.series, run.model, replicates, rng,
                                          fit_result=run.fit_result)
    return intervals


def _superpose(step: Progress, run: ReportRun, supports=None) -> None:
    """Stage 3: the six superpositions (Examples 1 and 2) with their ε, into ``run.models``;
    Example 1's supports the paper's for the benchmark, else the data's or ``supports``
    (:mod:`symfall.report.superpositions`, with its fallbacks)."""
    from .superpositions import build_superpositions, rule_of_thumb_choice

    with step("six superpositions: Example 1 (rule of thumb) and Example 2 (moment matched), ε"):
        run.rule_of_thumb = rule_of_thumb_choice(run.series, run.model.parts, run.synthetic,
                                                 supports)
        run.models, run.failed, run.notes = build_superpositions(run.model, run.rule_of_thumb)


def _staging_folders(stack: contextlib.ExitStack, out_folder: OutputFolder,
                     models_folder: OutputFolder | None) -> tuple[Path, Path, Path]:
    """Enter the staging folders (the report's, then the models'); make figures/ and models/."""
    staging = stack.enter_context(out_folder)
    models_staging = (stack.enter_context(models_folder) if models_folder is not None
                      else staging / "models")
    figdir = staging / "figures"
    figdir.mkdir()
    models_staging.mkdir(exist_ok=True)
    return staging, models_staging, figdir


def _write_models(step: Progress, run: ReportRun, models_staging: Path) -> None:
    """Stage 4: the fit's model file, and each superposition's with its exported C."""
    from ..model import save_model
    from ..simulation.export import export_c

    with step("model files and their exported C"):
        save_model(run.model, models_staging / "fit.json")
        (models_staging / "c").mkdir()
        for name, m in run.models.items():
            save_model(m, models_staging / f"{name}.json")
            export_c(m, models_staging / "c" / name, source=f"models/{name}.json")


def _figures_and_statistics(step: Progress, run: ReportRun, figdir: Path, seed: int,
                            stats_steps: int, stats_runs: int, want: set[int]) -> tuple:
    """Stage 5: the figures ``want`` and the pattern statistics, as :func:`draw_figures` returns
    them, the figures not wanted listed as not requested (in worker processes,
    :mod:`symfall.report.rendering`; on a terminal "figure k of n"), and the section
    "Persistent bursts"'s numbers (None without Figure 13)."""
    which = "Figures 1–13" if len(want) == 13 else "Figures " + ", ".join(map(str, sorted(want)))
    with step(f"{which} and the pattern statistics "
              f"({stats_runs} runs × {stats_steps} steps per superposition)") as stage:
        bursts: dict = {}
        files, skipped, data_stats, sims = draw_figures(
            run.series, run.model, run.models, figdir, seed=seed, which=want,
            stats_steps=stats_steps, stats_runs=stats_runs, failed=run.failed,
            derivatives=run.fit_result.derivatives, bursts=bursts,
            on_figure=lambda k, n: stage.note(f"figure {k} of {n}"))
    for k in sorted(set(range(1, 14)) - want):
        skipped[str(k)] = "not requested with --figures"
    return files, skipped, data_stats, sims, bursts.get("bursts")


def _write_report(step: Progress, run: ReportRun, staging: Path, intervals: dict, drawn: tuple,
                  t_start: float, **settings: Any) -> dict:
    """Stage 6: ``report.json`` (every number) and ``report.md``; returns the former's content."""
    figure_files, skipped, data_stats, sims, bursts = drawn
    with step("report.md and report.json"):
        matching = matching_rows()
        fill_data_matching(matching, run.models)
        result = report_result(run, intervals, matching, data_stats, sims, figure_files,
                               skipped, bursts=bursts, **settings)
        result["seconds"] = round(time.perf_counter() - t_start, 2)
        (staging / "report.json").write_text(json.dumps(jsonable(result), indent=2) + "\n")
        (staging / "report.md").write_text(report_markdown(result))
    return result


def pattern_comparison(series, fit_model, models: Mapping, seed: int = DEFAULT_SEED,
                       stats_steps: int = 100_000, stats_runs: int = 8) -> tuple[dict, dict]:
    """Pattern statistics of the data and of each superposition's simulation (Figure 12).

    Threshold: the data's split (``parts.threshold``).  Superposition i of
    :data:`SUPERPOSITIONS` is simulated for ``stats_runs`` runs of ``stats_steps`` steps from
    random initial values (1000 burn-in steps dropped) with SeedSequence(seed, spawn_key=(12, i));
    its W1 target is the data's sample.  Returns (data statistics, {name: statistics}) as
    :meth:`symfall.patterns.PatternStatistics.to_dict` dictionaries, with the memory numbers
    added (:mod:`symfall.report.memory`): ``correlation_time`` (the data's: Sokal's estimate of
    τ; a simulation's: the estimate and the exact τ of its recursion) and, for a simulation,
    ``initial_values`` (the initial-value test, streams SeedSequence(seed, spawn_key=(13, i, j))).
    """
    thr = float(fit_model.parts["threshold"])
    sims = {name: _superposition_patterns(models[name], i, series.v, thr, seed, stats_steps,
                                          stats_runs)
            for i, name in enumerate(s[0] for s in SUPERPOSITIONS) if name in models}
    return _data_patterns(series.v, thr), sims


def _data_patterns(v, threshold: float) -> dict:
    """The data's pattern statistics and its correlation time (:func:`pattern_comparison`)."""
    from ..patterns.memory import sokal_integrated_time
    from ..patterns.statistics import pattern_statistics

    stats = pattern_statistics(v, threshold=threshold, threshold_rule="model").to_dict()
    stats["correlation_time"] = {"estimate": sokal_integrated_time(v)}
    return stats


def _superposition_patterns(model, i: int, v, threshold: float, seed: int, stats_steps: int,
                            stats_runs: int) -> dict:
    """Superposition i's pattern statistics (:func:`pattern_comparison`; one job of
    :func:`draw_figures`): streams SeedSequence(seed, spawn_key=(12, i)) and (13, i, j)."""
    from ..patterns.statistics import pattern_statistics
    from ..simulation.setup import simulate
    from .memory import correlation_time, initial_value_comparison

    traj = simulate(model, steps=stats_steps, trajectories=stats_runs,
                    seed=np.random.SeedSequence(seed, spawn_key=(12, i)),
                    random_init=True, burn_in=1000)
    stats = pattern_statistics(traj, threshold=threshold, target=v,
                               threshold_rule="model").to_dict()
    stats["correlation_time"] = correlation_time(traj, model)
    stats["initial_values"] = initial_value_comparison(model, seed, (13, i))
    return stats


def draw_figures(series, fit_model, models: Mapping, figdir: str | os.PathLike,
                 seed: int = DEFAULT_SEED, which: set[int] | None = None,
                 stats_steps: int = 100_000, stats_runs: int = 8,
                 failed: Mapping[str, str] | None = None, derivatives=None,
                 workers: int | None = None, on_figure=None, bursts: dict | None = None):
    """Draw Figures 1–13 (:mod:`symfall.figures`) into ``figdir`` as PNG files.

    ``fit_model`` is the fit (no mixture needed), ``models`` maps the :data:`SUPERPOSITIONS`
    names (``rot-wigner`` … ``mm-triangular``) to models with their mixture; ``which`` limits
    the figures drawn; ``derivatives``, the fit's own differences (its
    :class:`~symfall.learning.estimator.FitResult`), are reused by Figure 2 instead of computed
    again.  The figures and the statistics are jobs run by ``workers`` processes (default
    :func:`symfall.report.rendering.report_workers`; 1: serially here), the same bytes either
    way; ``on_figure(k, n)`` is called when the k-th of the n figures is saved; with Figure 13
    the section "Persistent bursts"'s numbers (:func:`symfall.report.bursts.burst_numbers`)
    are put into ``bursts`` (a dict) under the key ``"bursts"``.
    Used by ``symfall report`` and by ``reports/make_figures.py``.
    Returns (figure files by number, skipped figures with the reason, data statistics,
    simulation statistics) — the statistics are empty unless Figure 12 is drawn.
    """
    from .rendering import report_workers, run_jobs

    jobs: list = []
    skipped: dict[str, str] = {}
    from .bursts import burst_jobs

    want = set(range(1, 14)) if which is None else set(which)
    figure = _figure_jobs(jobs, Path(figdir))
    stats_keys = []
    if 12 in want:  # the longest jobs first (Figure 12's skip, if any, recorded last)
        stats_keys = _statistics_jobs(jobs, figure, series, fit_model, models, seed,
                                      stats_steps, stats_runs)
    if 13 in want:
        burst_jobs(jobs, figure, series, fit_model, models, seed, stats_steps, stats_runs, skipped)
    _data_figures(figure, want, skipped, series, fit_model, models, seed, derivatives)
    _simulation_figures(figure, want, skipped, models, seed, dict(failed or {}))
    if 12 in want and len(stats_keys) < 2:
        skipped["12"] = "no superposition"
    n_figures = sum(key.isdigit() for key, *_ in jobs)
    saved = []

    def done(key: str) -> None:
        if key.isdigit():
            saved.append(key)
            if on_figure is not None:
                on_figure(len(saved), n_figures)

    results = run_jobs(jobs, report_workers() if workers is None else workers, done)
    if bursts is not None and "bursts" in results:
        bursts["bursts"] = results["bursts"]
    files = {key: f"figures/{results[key]}" for key in sorted((k for k in results
                                                                if k.isdigit()), key=int)}
    if not stats_keys:
        return files, skipped, {}, {}
    return files, skipped, results["data"], {key: results[key] for key in stats_keys[1:]}


def _figure_jobs(jobs: list, figdir: Path):
    """The function that adds a figure's job to ``jobs``: ``figure(number, fname, draw, *args,
    needs=(), **kwargs)`` (with ``needs``, ``args[0]`` builds the arguments from the results)."""
    from .rendering import Job, save_figure

    def figure(number: int, fname: str, draw, *args, needs: tuple = (), **kwargs) -> None:
        if needs:
            build = args[0]
            jobs.append(Job(str(number), save_figure,
                            lambda r: (str(figdir), fname, draw, build(r), kwargs), needs))
        else:
            jobs.append(Job(str(number), save_figure, (str(figdir), fname, draw, args, kwargs)))
    return figure


def _statistics_jobs(jobs: list, figure, series, fit_model, models: Mapping, seed: int,
                     stats_steps: int, stats_runs: int) -> list[str]:
    """The pattern statistics' jobs (:func:`pattern_comparison`'s, one per superposition) and
    Figure 12's after them; returns their keys (the data's first)."""
    from . import figures as F
    from .rendering import Job

    thr = float(fit_model.parts["threshold"])
    keys = ["data"]
    jobs.append(Job("data", _data_patterns, (series.v, thr)))
    for i, (name, _family, _source, _fig) in enumerate(SUPERPOSITIONS):
        if name in models:
            jobs.append(Job(name, _superposition_patterns,
                            (models[name], i, series.v, thr, seed, stats_steps, stats_runs)))
            keys.append(name)
    if len(keys) > 1:
        figure(12, "fig12-patterns.png", F.figure_patterns,
               lambda r: (r["data"], {k: r[k] for k in keys[1:]}, F.velocity_unit(fit_model)),
               needs=tuple(keys))
    return keys


def _data_figures(figure, want: set[int], skipped: dict, series, fit_model, models: Mapping,
                  seed: int, derivatives) -> None:
    """Figures 1–3: the series, the (v, v'') scatter and the histogram with the superpositions."""
    from . import figures as F

    if 1 in want:
        figure(1, "fig01-series.png", F.figure_series, series, fit_model)
    if 2 in want:
        figure(2, "fig02-scatter.png", F.figure_scatter, series, fit_model, seed=seed,
               derivatives=derivatives)
    if 3 in want:
        if models:
            figure(3, "fig03-histogram.png", F.figure_histogram, series, list(models.values()))
        else:
            skipped["3"] = "no superposition"


def _simulation_figures(figure, want: set[int], skipped: dict, models: Mapping, seed: int,
                        failed: Mapping[str, str]) -> None:
    """Figures 4–11: one simulation per superposition, the initial values and the long run
    (of the moment-matched triangular superposition, else the fallback
    :func:`symfall.report.superpositions.long_run_name` names)."""
    from . import figures as F
    from .superpositions import long_run_name

    for name, family, source, number in SUPERPOSITIONS:
        if number not in want:
            continue
        if name not in models:
            skipped[str(number)] = failed.get(name, f"no model {name}")
            continue
        figure(number, f"fig{number:02d}-{source}-{family}.png", F.figure_simulations,
               models[name], number, seed)
    long_run = long_run_name(models)  # mm-triangular, else the first fallback built
    for number, draw, fname in ((10, F.figure_initial_values, "fig10-initial-values.png"),
                                (11, F.figure_long_time, "fig11-long-time.png")):
        if number not in want:
            continue
        if long_run is None:
            skipped[str(number)] = failed.get("mm-triangular", "no superposition")
        else:
            figure(number, fname, draw, models[long_run], seed)


def _portable_data_path(model):
    """The shipped benchmark's path recorded relative to the package (model files are moved
    between machines; :func:`symfall.figures.series_for_model` finds it by its SHA-256)."""
    from dataclasses import replace

    data = dict(model.data)
    data["path"] = "symfall/data/benchmark.csv"
    return replace(model, data=data)

