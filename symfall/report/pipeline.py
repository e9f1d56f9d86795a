r"""``symfall report``: the whole method on one series, as figures, tables and model files.

:func:`run_report` runs five stages (read the series and fit it as ``symfall fit`` does, with
its 95 % intervals, the uncorrected fit beside it: :mod:`symfall.report.fitting`; the six
superpositions with their ε; the model files; Figures 1–14 with the pattern statistics, the
out-of-sample validation of section 8 and the self-consistency refit, as jobs of one pool;
``report.md``, ``report.html`` and ``report.json``) and writes everything
through a staging folder, so an error leaves no half-written report.  Every random draw comes
from the seed, by the streams of :data:`symfall.report.settings.STREAMS`.  What each stage does:
docs/internals.md, "The report".
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import numbers
import os
import sys
import time
from pathlib import Path
from typing import Any, Mapping


from ..errors import SymfallError
from ..folders import OutputFolder
from .fitting import fit_options as fit_options_of, read_and_fit, refit_job
from .markdown import report_markdown
from .progress import Progress
from .results import fill_data_matching, jsonable, matching_rows, report_result
from .settings import BOOTSTRAP_REPLICATES, DEFAULT_SEED, SUPERPOSITIONS, series_keywords, stream
from .stages import Drawn, FittedSeries, ReportSettings, Superpositions

__all__ = [
    "draw_figures",
    "pattern_comparison",
    "run_report",
]

#: The least count of each of run_report's counts (an integer at least this).
_LEAST = {"seed": 0, "replicates": 20, "stats_steps": 1000, "stats_runs": 2}


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------
def run_report(data: str | os.PathLike | None = None, out_dir: str | os.PathLike = "symfall-report",
               models_dir: str | os.PathLike | None = None, seed: int = DEFAULT_SEED,
               replicates: int = BOOTSTRAP_REPLICATES, stats_steps: int = 100_000,
               stats_runs: int = 8, progress: bool = True, time_col: str | None = None,
               velocity_col: str | None = None, group_col: str | None = None,
               max_gap: float | None = None, fit_options=None, supports=None,
               read_options: Mapping[str, Any] | None = None,
               figures: set[int] | None = None, codegen: bool = False) -> dict:
    """Run the whole method on a series and write the report (docs/internals.md, "The report").

    Parameters
    ----------
    data : path, optional
        The series (``symfall fit``'s reader, with ``time_col``, ``velocity_col``,
        ``group_col``, ``max_gap`` and ``read_options``, its further keywords, as
        :func:`symfall.report.settings.series_keywords` gathers them); default the benchmark.
    out_dir, models_dir : path
        Report folder (``report.md``, ``report.json``, ``figures/``) and model files (default
        ``out_dir/models``): each new, empty or a previous output unchanged (its manifest), else
        refused.
    seed, replicates, stats_steps, stats_runs : int; progress : bool
        The seed every random thing derives from (``settings.STREAMS``); bootstrap replicates;
        steps and runs of each superposition's pattern statistics; a line a stage on stderr.
    fit_options : FitOptions or mapping, optional
        The fit's options (:class:`~symfall.learning.options.FitOptions`; default the paper's
        method, as ``symfall fit``); its ``seed`` and ``replicates`` are ``seed`` and
        ``replicates`` here.
    supports : ((a1, b1), (a2, b2)), optional
        Example 1's supports in the data's velocity unit (``--supports``); default the paper's
        [1, 4] and [7, 9] for the shipped benchmark, else read off the data's two parts.
    figures : set of int, optional; codegen : bool
        The figures to draw (default all fourteen; the pattern statistics come with Figure 12,
        the section "Persistent bursts" with Figure 13 or 14); ``codegen``: the superpositions
        simulator as C in ``models_dir/c/`` (one kernel, :func:`symfall.simulation.export.export_models`).

    Returns the ``report.json`` content.  Raises :class:`SymfallError` for bad input and
    :class:`InadmissibleError` when the four-term fit is not admissible.
    """
    _check_counts(seed=seed, replicates=replicates, stats_steps=stats_steps, stats_runs=stats_runs)
    out_folder, models_folder = _output_folders(out_dir, models_dir)
    t_start, step = time.perf_counter(), Progress(total=5, enabled=progress)
    fitted = read_and_fit(step, data, fit_options_of(fit_options, seed, replicates),
                          series_keywords(time_col=time_col, velocity_col=velocity_col,
                                          group_col=group_col, max_gap=max_gap,
                                          extra=read_options))
    built = _superpose(step, fitted, supports)
    settings = ReportSettings(seed=seed, stats_steps=stats_steps, stats_runs=stats_runs,
                              models_target=models_dir, exported_c=codegen)
    with contextlib.ExitStack() as stack:  # on success: models folder swapped in, then the report
        staging, models_staging, figdir = _staging_folders(stack, out_folder, models_folder)
        _write_models(step, fitted.model, built, models_staging, codegen)
        drawn = _figures_and_statistics(step, fitted, built, figdir, settings, _wanted(figures))
        result = _write_report(step, fitted, built, drawn, settings, staging, t_start)
    if progress:
        _say_done(fitted, out_dir, result)
    return result


def _say_done(fitted: FittedSeries, out_dir, result: Mapping) -> None:
    """The last lines on stderr: how the series was read (columns, units, trim) and where."""
    print(f"symfall: read {fitted.series.describe()}\nreport written to "
          f"{Path(str(out_dir)) / 'report.md'} ({result['seconds']:.1f} s)", file=sys.stderr)


def _wanted(figures) -> set[int]:
    """The figure numbers to draw (all by default); refused outside 1 …
    :data:`~symfall.vocabulary.REPORT_FIGURES`."""
    from ..vocabulary import REPORT_FIGURES

    if figures is None:
        return set(range(1, REPORT_FIGURES + 1))
    want = {int(k) for k in figures}
    if not want or not want <= set(range(1, REPORT_FIGURES + 1)):
        raise SymfallError(f"figures must be numbers from 1 to {REPORT_FIGURES}, "
                           f"got {sorted(figures)}")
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
    models_folder = (OutputFolder(models_dir, "--models", kind="models", parent=False)
                     if models_dir is not None else None)
    target = out_folder.target
    models_target = models_folder.target if models_folder is not None else None
    if models_target is not None and (models_target == target or target in models_target.parents
                                      or models_target in target.parents):
        raise SymfallError(f"--models {models_dir} and -o {out_dir} must not be one inside the "
                           "other (leave --models out for DIR/models)")
    if models_folder is not None:  # (after: "rep/m" beside a new "rep" is the error above)
        models_folder.check_parent()
    return out_folder, models_folder


def _superpose(step: Progress, fitted: FittedSeries, supports=None) -> Superpositions:
    """Stage 3: the six superpositions (Examples 1 and 2) with their ε; Example 1's supports
    the paper's for the benchmark, else the data's or ``supports``
    (:mod:`symfall.report.superpositions`, with its fallbacks)."""
    from .superpositions import build_superpositions, rule_of_thumb_choice

    with step("six superpositions: Example 1 (rule of thumb) and Example 2 (moment matched), ε"):
        rule = rule_of_thumb_choice(fitted.series, fitted.model.parts, fitted.synthetic,
                                    supports)
        models, failed, notes = build_superpositions(fitted.model, rule)
    return Superpositions(models=models, failed=failed, notes=notes, rule_of_thumb=rule)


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


def _write_models(step: Progress, fit_model, built: Superpositions, models_staging: Path,
                  codegen: bool) -> None:
    """Stage 4: the fit's model file and each superposition's; with ``codegen`` their simulator
    as C over one kernel in ``c/`` (:func:`symfall.simulation.export.export_models`)."""
    from ..model import save_model
    from ..simulation.export import export_models, write_files

    with step("model files" + (" and their C" if codegen else "")):
        save_model(fit_model, models_staging / "fit.json")
        for name, m in built.models.items():
            save_model(m, models_staging / f"{name}.json")
        if codegen:
            write_files(models_staging / "c", export_models(dict(built.models), source="models"))


def _figures_and_statistics(step: Progress, fitted: FittedSeries, built: Superpositions,
                            figdir: Path, settings: ReportSettings, want: set[int]) -> Drawn:
    """Stage 5: the figures ``want``, the pattern statistics, the section "Persistent bursts"
    and the self-consistency refit, as :func:`draw_figures` returns them, the figures not wanted
    listed as not requested (in worker processes, :mod:`symfall.report.rendering`; on a
    terminal "figure k of n")."""
    from ..vocabulary import REPORT_FIGURES

    which = (f"Figures 1–{REPORT_FIGURES}" if len(want) == REPORT_FIGURES
             else "Figures " + ", ".join(map(str, sorted(want))))
    with step(f"{which}, the pattern statistics ({settings.stats_runs} runs × "
              f"{settings.stats_steps} steps per superposition) and the self-consistency "
              "refit") as stage:
        drawn = draw_figures(
            fitted.series, fitted.model, built.models, figdir, seed=settings.seed, which=want,
            stats_steps=settings.stats_steps, stats_runs=settings.stats_runs,
            failed=built.failed, derivatives=fitted.fit_result.derivatives,
            refit=refit_job(built.models, fitted.series.n, settings.seed),
            on_figure=lambda k, n: stage.note(f"figure {k} of {n}"))
    skipped = {**drawn.skipped, **{str(k): "not requested with --figures"
                                   for k in sorted(_wanted(None) - want)}}
    return dataclasses.replace(drawn, skipped=skipped)


def _write_report(step: Progress, fitted: FittedSeries, built: Superpositions, drawn: Drawn,
                  settings: ReportSettings, staging: Path, t_start: float) -> dict:
    """Stage 6: ``report.json`` (every number), ``report.md`` and ``report.html`` (the same, one
    self-contained page, :mod:`symfall.report.html`); returns the former's content."""
    from .html import report_html

    with step("report.md, report.html and report.json"):
        matching = matching_rows()
        fill_data_matching(matching, built.models)
        result = report_result(fitted, built, drawn, settings, matching)
        result["seconds"] = round(time.perf_counter() - t_start, 2)
        (staging / "report.json").write_text(json.dumps(jsonable(result), indent=2) + "\n")
        markdown = report_markdown(result)
        (staging / "report.md").write_text(markdown)
        (staging / "report.html").write_text(report_html(result, markdown, staging))
    return result


def pattern_comparison(series, fit_model, models: Mapping, seed: int = DEFAULT_SEED,
                       stats_steps: int = 100_000, stats_runs: int = 8) -> tuple[dict, dict]:
    """Pattern statistics of the data and of each superposition's simulation (Figure 12).

    Threshold: the data's split (``parts.threshold``).  Superposition i of
    :data:`SUPERPOSITIONS` is simulated for ``stats_runs`` runs of ``stats_steps`` steps from
    random initial values (1000 burn-in steps dropped) from the stream ``patterns`` (i);
    its W1 target is the data's sample.  Returns (data statistics, {name: statistics}) as
    :meth:`symfall.patterns.PatternStatistics.to_dict` dictionaries, with the memory numbers
    added (:mod:`symfall.report.memory_section`): ``correlation_time`` (the data's: Sokal's estimate of
    τ; a simulation's: the estimate and the exact τ of its recursion) and, for a simulation,
    ``initial_values`` (the initial-value test, the streams ``initial_values`` (i)).
    """
    from ..patterns.bursts import reading_noise

    thr = float(fit_model.parts["threshold"])
    noise = reading_noise(fit_model, float(series.dt))
    sims = {name: _superposition_patterns(models[name], i, series.v, thr, seed, stats_steps,
                                          stats_runs, noise)
            for i, name in enumerate(s[0] for s in SUPERPOSITIONS) if name in models}
    return _data_patterns(series.v, thr, noise), sims


def _band(noise) -> float:
    """The robust bursts' hysteresis band of the reading ``noise`` (0 without one)."""
    from ..patterns.bursts import robust_band

    return robust_band((noise or {}).get("velocity_sd") or 0.0)


def _data_patterns(v, threshold: float, noise=None) -> dict:
    """The data's pattern statistics and its correlation time (:func:`pattern_comparison`);
    the bursts robust to tracking noise with the band of the fit's ``noise``
    (:func:`symfall.patterns.bursts.reading_noise`)."""
    from ..patterns.memory import sokal_integrated_time
    from ..patterns.statistics import pattern_statistics

    stats = pattern_statistics(v, threshold=threshold, threshold_rule="model",
                               burst_band=_band(noise)).to_dict()
    stats["correlation_time"] = {"estimate": sokal_integrated_time(v)}
    return stats


def _superposition_patterns(model, i: int, v, threshold: float, seed: int, stats_steps: int,
                            stats_runs: int, noise=None) -> dict:
    """Superposition i's pattern statistics (:func:`pattern_comparison`; one job of
    :func:`draw_figures`): the streams ``patterns`` and ``initial_values`` of i
    (:data:`symfall.report.settings.STREAMS`).  The bursts robust to tracking noise are the
    simulation's read as the data were: the fit's ``noise`` added (stream ``observation``
    (3, i), :func:`symfall.patterns.bursts.observe`)."""
    from ..patterns.bursts import observe
    from ..patterns.statistics import pattern_statistics
    from ..patterns.fused import simulate
    from .memory_section import correlation_time, initial_value_comparison

    traj = simulate(model, steps=stats_steps, trajectories=stats_runs,
                    seed=stream(seed, "patterns", i),
                    random_init=True, burn_in=1000)
    observed = None if noise is None else observe(traj, noise, stream(seed, "observation", 3, i))
    stats = pattern_statistics(traj, threshold=threshold, target=v, threshold_rule="model",
                               burst_band=_band(noise), observed=observed).to_dict()
    stats["correlation_time"] = correlation_time(traj, model)
    stats["initial_values"] = initial_value_comparison(model, seed, (i,))
    return stats


def draw_figures(series, fit_model, models: Mapping, figdir: str | os.PathLike,
                 seed: int = DEFAULT_SEED, which: set[int] | None = None,
                 stats_steps: int = 100_000, stats_runs: int = 8,
                 failed: Mapping[str, str] | None = None, derivatives=None,
                 workers: int | None = None, on_figure=None, refit=None) -> Drawn:
    """Draw Figures 1–14 (:mod:`symfall.report.figures`) into ``figdir`` as PNG files.

    ``fit_model`` is the fit (no mixture needed), ``models`` maps the :data:`SUPERPOSITIONS`
    names (``rot-wigner`` … ``mm-triangular``) to models with their mixture; ``which`` limits
    the figures drawn; ``derivatives``, the fit's own differences (its
    :class:`~symfall.learning.estimator.FitResult`), are reused by Figure 2 instead of computed
    again.  The figures and the statistics are jobs run by ``workers`` processes (default
    :func:`symfall.report.rendering.report_workers`; 1: serially here), the same bytes either
    way; ``on_figure(k, n)`` is called when the k-th of the n figures is saved; ``refit``, the
    self-consistency check's job (:func:`symfall.report.fitting.refit_job`), runs in the same
    pool, first.  Used by ``symfall report`` and by ``reports/make_figures.py``.

    Returns a :class:`~symfall.report.stages.Drawn`: the figure files by number, the skipped
    figures with the reason, the data's and the superpositions' statistics (empty unless
    Figure 12 is drawn), with Figure 13 or 14 the section "Persistent bursts"'s numbers
    (:func:`symfall.report.bursts.burst_numbers`) and section 8's validation, and the refit's
    result.
    """
    from .bursts import burst_jobs
    from .rendering import report_workers, run_jobs

    skipped: dict[str, str] = {}
    jobs: list = [] if refit is None else [refit]  # another job of the pool, first

    want = _wanted(None) if which is None else set(which)
    figure = _figure_jobs(jobs, Path(figdir))
    stats_keys = []
    if 12 in want:  # the longest jobs first (Figure 12's skip, if any, recorded last)
        stats_keys = _statistics_jobs(jobs, figure, series, fit_model, models, seed,
                                      stats_steps, stats_runs)
    burst_jobs(jobs, figure, series, fit_model, models, seed, stats_steps, stats_runs, skipped,
               want)  # Figures 13 and 14, when wanted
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
    numbers = sorted((k for k in results if k.isdigit()), key=int)
    files = {key: f"figures/{results[key]['file']}" for key in numbers}
    bursts = ({**results["bursts"], "validation": results.get("validation")}
              if "bursts" in results else None)
    return Drawn(files=files, skipped=skipped,
                 figure_data={key: results[key]["data"] for key in numbers},
                 data_stats=results["data"] if stats_keys else {},
                 sims={key: results[key] for key in stats_keys[1:]},
                 bursts=bursts, refit=results.get("refit"))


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

    from ..patterns.bursts import reading_noise

    thr = float(fit_model.parts["threshold"])
    noise = reading_noise(fit_model, float(series.dt))
    keys = ["data"]
    jobs.append(Job("data", _data_patterns, (series.v, thr, noise)))
    for i, (name, _family, _source, _fig) in enumerate(SUPERPOSITIONS):
        if name in models:
            jobs.append(Job(name, _superposition_patterns,
                            (models[name], i, series.v, thr, seed, stats_steps, stats_runs,
                             noise)))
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
