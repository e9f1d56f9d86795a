r"""The main job: the whole method on one series, as figures, tables and model files.

:func:`run_report` (``symfall report``) does, in order:

1. read the series (default: the shipped synthetic benchmark, :mod:`symfall.benchmark_data`) and
   fit the paper's four-term ADE (model-equation) by least squares (``--terms paper --alpha 0``,
   β9 = 1), with moving-block bootstrap 95 % intervals of the coefficients and of ω², c, d;
2. the derived parameters v̄, σ², λ, ω², c, d, k² and the two parts (Otsu's split);
3. the six superpositions: Example 1 (rule of thumb: supports [1, 4] and [7, 9], triangular modes
   2.5 and 8) and Example 2 (moment matched to the two parts), each for the Wigner, uniform and
   triangular families; for each, v̄ and σ_η² from the superposition, k², every root of the ε
   equation (epsilonequation) and the selected one (:func:`symfall.matching.mixture_for_model`);
4. the simulations (newmain, generated-C backend) and Figures 1–12 (:mod:`symfall.figures`);
5. the pattern statistics (:mod:`symfall.patterns`) of the data and of every simulation, the
   latter over ``stats_runs`` runs of ``stats_steps`` steps from random initial values;
6. ``report.md`` (Markdown tables), ``report.json`` (every number), the figures, and the model
   files (the fit, and one per superposition with its mixture) with their exported C
   (:func:`symfall.codegen.export_c`).

Everything is written into a staging folder beside the output and moved into place at the end
(:class:`symfall.io.OutputFolder`), so an error leaves no half-written report; the folders carry a
manifest, and a folder holding anything the manifest does not list is refused, never replaced.  Every random thing derives from ``seed``: bootstrap
resampling uses PCG64(SeedSequence(seed, spawn_key=(0,))), Figure F's runs use
SeedSequence(seed, spawn_key=(F, j)), the pattern statistics of superposition i use
SeedSequence(seed, spawn_key=(12, i)).  Units: time in steps (one step = one sample) unless it
says seconds; velocities in the data's unit.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InadmissibleError, SymfallError
from ..io import OutputFolder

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

_PAPER_BETAS = ("beta9", "beta6", "beta3", "beta1")


# --------------------------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------------------------
class _Progress:
    """One line per stage on stderr: ``[ 3/6] stage … done (1.2 s)``.

    On a terminal the line starts when the stage does and is finished when it ends; a stage that
    fails clears its line, so the error is the only line left.  Elsewhere (a pipe, a log) the
    line is written once the stage is done.
    """

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total, self.k, self.stream, self.enabled = total, 0, stream or sys.stderr, enabled
        isatty = getattr(self.stream, "isatty", None)
        self.live = bool(isatty and isatty())

    def __call__(self, text: str) -> "_Stage":
        self.k += 1
        return _Stage(self, text)


class _Stage:
    def __init__(self, progress: _Progress, text: str):
        self.p, self.text = progress, text

    @property
    def head(self) -> str:
        return f"[{self.p.k:2d}/{self.p.total}] {self.text} …"

    def __enter__(self):
        self.start = time.perf_counter()
        if self.p.enabled and self.p.live:
            print(self.head, end="", file=self.p.stream, flush=True)
        return self

    def __exit__(self, exc_type, exc, tb):
        if not self.p.enabled:
            return False
        took = time.perf_counter() - self.start
        if exc_type is not None:
            if self.p.live:
                print("\r\033[K", end="", file=self.p.stream, flush=True)
            return False
        done = f" done ({took:.1f} s)"
        print(done if self.p.live else self.head + done, file=self.p.stream, flush=True)
        return False


# --------------------------------------------------------------------------------------------
# Moving-block bootstrap of the least-squares fit (β9 = 1)
# --------------------------------------------------------------------------------------------
def block_length(v: np.ndarray, n_rows: int, cutoff: float = 0.05) -> int:
    """Block length of the moving-block bootstrap (samples).

    The larger of n^(1/3) (the usual rate) and twice the first lag at which the velocity's
    autocorrelation falls below ``cutoff`` (so a block spans the series' memory), at most n/10.
    """
    x = np.asarray(v, dtype=float) - np.mean(v)
    n = x.size
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfft(x, nfft)
    acf = np.fft.irfft(f * np.conj(f), nfft)[: min(n, 5000)]
    acf = acf / acf[0]
    below = np.nonzero(np.abs(acf) < cutoff)[0]
    memory = int(below[0]) if below.size else acf.size
    return int(max(math.ceil(n_rows ** (1 / 3)), min(2 * memory, n_rows // 10), 2))


def block_bootstrap(theta: np.ndarray, fixed: int, replicates: int, block: int,
                    rng: np.random.Generator) -> np.ndarray:
    """Moving-block bootstrap replicates of the least-squares fit with coefficient ``fixed`` = 1.

    ``theta`` is Θᵀ (terms × rows).  Each replicate joins ⌈n/L⌉ blocks of L consecutive rows
    with uniformly drawn starts; its Gram matrix is a sum of block Gram matrices (prefix sums of
    the rows' outer products), and its coefficients solve G_ff b_f = −G_f,fixed (the normal
    equations of min ‖Θ b‖² with b_fixed = 1).  Returns an array (replicates, terms).
    """
    k, n = theta.shape
    if n < 2 * block:
        raise SymfallError(f"the bootstrap needs at least {2 * block} rows, got {n}")
    outer = (theta[:, None, :] * theta[None, :, :]).reshape(k * k, n)
    prefix = np.zeros((n + 1, k * k))
    np.cumsum(outer.T, axis=0, out=prefix[1:])
    blocks = int(math.ceil(n / block))
    starts = rng.integers(0, n - block + 1, size=(replicates, blocks))
    grams = (prefix[starts + block] - prefix[starts]).sum(axis=1).reshape(replicates, k, k)
    free = [i for i in range(k) if i != fixed]
    gff = grams[:, free][:, :, free]
    gf9 = grams[:, free, fixed]
    bf = -np.linalg.solve(gff, gf9[..., None])[..., 0]
    out = np.ones((replicates, k))
    out[:, free] = bf
    return out


def _coefficient_intervals(series, model, replicates: int, rng) -> dict:
    from ..series.differences import derivatives
    from ..learning.estimator import library_matrix
    from ..symbolic.expressions import PAPER_TERM_SIGNS, PAPER_TERMS, paper_betas, reformulation

    terms = list(model.fit["terms"])
    d = derivatives(series, None)
    theta = library_matrix(d, terms)
    L = block_length(series.v, d.n)
    reps = block_bootstrap(theta, terms.index("ddv^2"), replicates, L, rng)
    coef = {t: reps[:, i] for i, t in enumerate(terms)}
    betas = {b: PAPER_TERM_SIGNS[b] * coef[PAPER_TERMS[b]] for b in _PAPER_BETAS}
    derived = dict(zip(("omega2", "c", "d"), reformulation(*(betas[b] for b in _PAPER_BETAS))))
    point = paper_betas(model.fit["coefficients"])
    point_derived = {k: model.params[k] for k in derived}
    rows = {}
    for name, sample in (*betas.items(), *derived.items()):
        lo, hi = np.quantile(sample, [0.025, 0.975])
        est = point.get(name, point_derived.get(name))
        rows[name] = {"estimate": float(est), "lo": float(lo), "hi": float(hi),
                      "se": float(np.std(sample, ddof=1))}
    return {"block_length": L, "replicates": replicates, "rows": rows, "method":
            "moving-block bootstrap, percentile 95 % intervals, least squares with beta9 = 1"}


# --------------------------------------------------------------------------------------------
# Markdown helpers
# --------------------------------------------------------------------------------------------
def _g(x: Any, digits: int = 4) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if not math.isfinite(x):
        return "—"
    return f"{x:.{digits}g}"


def _table(header: list[str], rows: list[list[Any]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(c if isinstance(c, str) else _g(c) for c in r) + " |")
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------
@dataclass
class _Run:
    series: Any
    model: Any
    synthetic: bool
    data_label: str
    models: dict = field(default_factory=dict)  # name -> Model with mixture
    failed: dict = field(default_factory=dict)  # name -> reason


def _part_rows(parts: Mapping) -> list[dict]:
    from ..series.synthetic import calibration_targets

    rows = []
    for key, (paper, tol, kind) in calibration_targets().items():
        ours = float(parts[key])
        dev = abs(ours - paper) if kind == "abs" else abs(ours - paper) / abs(paper)
        rows.append({"quantity": key, "data": ours, "paper": paper, "deviation": dev,
                     "kind": kind, "tolerance": tol, "within": bool(dev <= tol)})
    return rows


def _matching_rows() -> list[dict]:
    from ..mixtures.matching import EXAMPLE2_MIDPOINTS, EXAMPLE2_PARTS, EXAMPLE2_TABLE, match_moments

    rows = []
    for family, printed in EXAMPLE2_TABLE.items():
        for i in (1, 2):
            mid = EXAMPLE2_MIDPOINTS[i - 1] if family == "triangular" else None
            ours = match_moments(family, EXAMPLE2_PARTS[f"m{i}"], EXAMPLE2_PARTS[f"var{i}"], mid)
            od = ours.to_dict()
            keys = ("a", "mode", "b") if family == "triangular" else ("a", "b")
            from_paper = tuple(float(od[k]) for k in keys)
            diff = max(abs(x - y) for x, y in zip(from_paper, printed[i - 1]))
            row = {"family": family, "part": i, "paper": list(printed[i - 1]),
                   "from_paper_moments": list(from_paper), "max_abs_difference": diff,
                   "within_1e-4": bool(diff <= 1e-4 + 1e-12)}
            row["from_data_parts"] = None
            rows.append(row)
    return rows


def _fill_data_matching(rows: list[dict], models: Mapping) -> None:
    for row in rows:
        m = models.get(f"mm-{row['family']}")
        if m is None:
            continue
        comp = m.mixture["components"][row["part"] - 1]
        keys = ("a", "mode", "b") if row["family"] == "triangular" else ("a", "b")
        row["from_data_parts"] = [float(comp[k]) for k in keys]


def _read(data, columns: Mapping[str, str | None]) -> tuple[Any, bool, str]:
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
               max_gap: float | None = None) -> dict:
    """Run the whole method on a series and write the report (module docstring).

    Parameters
    ----------
    data : path, optional
        The velocity series (``symfall fit``'s reader: columns ``t`` [s] and ``v``); default the
        shipped synthetic benchmark.
    out_dir : path
        Report folder (``report.md``, ``report.json``, ``figures/``); replaced as a whole when
        it is new, empty or a previous output unchanged (its manifest), else refused.
    models_dir : path, optional
        Where the model files and their exported C go (replaced as a whole); default
        ``out_dir/models``; the same rule as ``out_dir``.
    seed : int
        The seed every random thing derives from (module docstring).
    replicates : int
        Bootstrap replicates of the coefficient intervals.
    stats_steps, stats_runs : int
        Length (steps) and number of runs (random initial values) of each superposition's
        pattern statistics.
    progress : bool
        Print one line per stage on stderr.
    time_col, velocity_col, group_col : str, optional
        Columns of ``data`` (as ``symfall fit``'s ``--time-col``, ``--velocity-col``, ``--group``).
    max_gap : float, optional
        Longest gap (median time steps) the reader's resampling fills (``--max-gap``; default
        :data:`symfall.series.MAX_GAP_STEPS`).

    Returns the ``report.json`` content.  Raises :class:`SymfallError` for bad input and
    :class:`InadmissibleError` when the four-term fit is not admissible.
    """
    import numbers

    from ..simulation.export import export_c
    from ..learning.estimator import fit_series
    from ..mixtures.matching import EXAMPLE1_MODES, EXAMPLE1_SUPPORTS, mixture_for_model
    from ..model import save_model
    for name, value, least in (("seed", seed, 0), ("replicates", replicates, 99),
                               ("stats_steps", stats_steps, 1000), ("stats_runs", stats_runs, 2)):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
            raise SymfallError(f"{name} must be an integer >= {least}, got {value!r}")
    out_label = str(out_dir)
    out_folder = OutputFolder(out_dir, "-o")
    models_folder = OutputFolder(models_dir, "--models") if models_dir is not None else None
    out_dir = out_folder.target
    models_target = models_folder.target if models_folder is not None else None
    if models_target is not None and (models_target == out_dir or out_dir in models_target.parents
                                      or models_target in out_dir.parents):
        raise SymfallError(f"--models {models_dir} and -o {out_label} must not be one inside the "
                           "other (leave --models out for DIR/models)")
    t_start = time.perf_counter()
    step = _Progress(total=6, enabled=progress)

    with step("reading the series and fitting the four-term ADE (least squares, β9 = 1)"):
        series, synthetic, label = _read(data, {"time_col": time_col,
                                                "velocity_col": velocity_col,
                                                "group_col": group_col,
                                                "max_gap": max_gap})
        model = fit_series(series, alpha=0.0, terms="paper")
        if not model.admissible:
            raise InadmissibleError(f"the four-term fit is not admissible: {model.reason}")
        if data is None:
            model = _portable_data_path(model)
    run = _Run(series=series, model=model, synthetic=synthetic, data_label=label)

    with step(f"block-bootstrap 95 % intervals ({replicates} replicates)"):
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(0,))))
        intervals = _coefficient_intervals(series, model, replicates, rng)

    with step("six superpositions: Example 1 (rule of thumb) and Example 2 (moment matched), ε"):
        for name, family, source, _fig in SUPERPOSITIONS:
            try:
                if source == "rule-of-thumb":
                    m = mixture_for_model(model, family, supports=EXAMPLE1_SUPPORTS,
                                          modes=EXAMPLE1_MODES if family == "triangular" else None)
                else:
                    m = mixture_for_model(model, family)
            except SymfallError as exc:  # InadmissibleError included: recorded, report goes on
                run.failed[name] = str(exc)
                continue
            run.models[name] = m
    if not run.models:
        raise InadmissibleError("no superposition has an admissible ε: "
                                + "; ".join(f"{k}: {v}" for k, v in run.failed.items()))

    with contextlib.ExitStack() as stack:  # on success: models folder swapped in, then the report
        staging = stack.enter_context(out_folder)
        models_staging = (stack.enter_context(models_folder) if models_folder is not None
                          else staging / "models")
        figdir = staging / "figures"
        figdir.mkdir()
        models_staging.mkdir(exist_ok=True)
        with step("model files and their exported C"):
            save_model(model, models_staging / "fit.json")
            (models_staging / "c").mkdir()
            for name, m in run.models.items():
                save_model(m, models_staging / f"{name}.json")
                export_c(m, models_staging / "c" / name, source=f"models/{name}.json")

        with step("Figures 1–12 and the pattern statistics "
                  f"({stats_runs} runs × {stats_steps} steps per superposition)"):
            figure_files, skipped, data_stats, sims = draw_figures(
                series, model, run.models, figdir, seed=seed, stats_steps=stats_steps,
                stats_runs=stats_runs, failed=run.failed)

        with step("report.md and report.json"):
            matching = _matching_rows()
            _fill_data_matching(matching, run.models)
            result = _result(run, intervals, matching, data_stats, sims, figure_files, skipped,
                             seed, replicates, stats_steps, stats_runs, out_dir, models_dir)
            result["seconds"] = round(time.perf_counter() - t_start, 2)
            (staging / "report.json").write_text(json.dumps(_jsonable(result), indent=2) + "\n")
            (staging / "report.md").write_text(_markdown(result))
    if progress:
        print(f"report written to {Path(out_label) / 'report.md'} ({result['seconds']:.1f} s)", file=sys.stderr)
    return result


def pattern_comparison(series, fit_model, models: Mapping, seed: int = DEFAULT_SEED,
                       stats_steps: int = 100_000, stats_runs: int = 8) -> tuple[dict, dict]:
    """Pattern statistics of the data and of each superposition's simulation (Figure 12).

    Threshold: the data's split (``parts.threshold``).  Superposition i of
    :data:`SUPERPOSITIONS` is simulated for ``stats_runs`` runs of ``stats_steps`` steps from
    random initial values (1000 burn-in steps dropped) with SeedSequence(seed, spawn_key=(12, i));
    its W1 target is the data's sample.  Returns (data statistics, {name: statistics}) as
    :meth:`symfall.patterns.PatternStatistics.to_dict` dictionaries.
    """
    from ..patterns.statistics import pattern_statistics
    from ..simulation.setup import simulate

    thr = float(fit_model.parts["threshold"])
    data_stats = pattern_statistics(series.v, threshold=thr, threshold_rule="model").to_dict()
    sims = {}
    for i, (name, _family, _source, _fig) in enumerate(SUPERPOSITIONS):
        if name not in models:
            continue
        traj = simulate(models[name], steps=stats_steps, trajectories=stats_runs,
                        seed=np.random.SeedSequence(seed, spawn_key=(12, i)),
                        random_init=True, burn_in=1000)
        sims[name] = pattern_statistics(traj, threshold=thr, target=series.v,
                                        threshold_rule="model").to_dict()
    return data_stats, sims


def draw_figures(series, fit_model, models: Mapping, figdir: str | os.PathLike,
                 seed: int = DEFAULT_SEED, which: set[int] | None = None,
                 stats_steps: int = 100_000, stats_runs: int = 8,
                 failed: Mapping[str, str] | None = None):
    """Draw Figures 1–12 (:mod:`symfall.figures`) into ``figdir`` as PNG files.

    ``fit_model`` is the fit (no mixture needed), ``models`` maps the :data:`SUPERPOSITIONS`
    names (``rot-wigner`` … ``mm-triangular``) to models with their mixture; ``which`` limits
    the figures drawn.  Used by ``symfall report`` and by ``reports/make_figures.py``.
    Returns (figure files by number, skipped figures with the reason, data statistics,
    simulation statistics) — the statistics are empty unless Figure 12 is drawn.
    """
    from . import figures as F

    figdir = Path(figdir)
    failed = dict(failed or {})
    files: dict[str, str] = {}
    skipped: dict[str, str] = {}
    want = set(range(1, 13)) if which is None else set(which)

    def save(fig, name: str, number: int) -> None:
        fig.savefig(figdir / name)
        files[str(number)] = f"figures/{name}"

    if 1 in want:
        save(F.figure_series(series, fit_model), "fig01-series.png", 1)
    if 2 in want:
        save(F.figure_scatter(series, fit_model, seed=seed), "fig02-scatter.png", 2)
    if 3 in want:
        if models:
            save(F.figure_histogram(series, list(models.values())), "fig03-histogram.png", 3)
        else:
            skipped["3"] = "no superposition"
    for name, family, source, number in SUPERPOSITIONS:
        if number not in want:
            continue
        if name not in models:
            skipped[str(number)] = failed.get(name, f"no model {name}")
            continue
        save(F.figure_simulations(models[name], number, seed),
             f"fig{number:02d}-{source}-{family}.png", number)
    tri = models.get("mm-triangular")
    for number, draw, fname in ((10, F.figure_initial_values, "fig10-initial-values.png"),
                                (11, F.figure_long_time, "fig11-long-time.png")):
        if number not in want:
            continue
        if tri is None:
            skipped[str(number)] = failed.get("mm-triangular", "no model mm-triangular")
        else:
            save(draw(tri, seed), fname, number)
    data_stats, sims = {}, {}
    if 12 in want:
        data_stats, sims = pattern_comparison(series, fit_model, models, seed, stats_steps,
                                              stats_runs)
        if sims:
            save(F.figure_patterns(data_stats, sims, F.velocity_unit(fit_model)),
                 "fig12-patterns.png", 12)
        else:
            skipped["12"] = "no superposition"
    return files, skipped, data_stats, sims


def _portable_data_path(model):
    """The shipped benchmark's path recorded relative to the package (model files are moved
    between machines; :func:`symfall.figures.series_for_model` finds it by its SHA-256)."""
    from dataclasses import replace

    data = dict(model.data)
    data["path"] = "symfall/data/benchmark.csv"
    return replace(model, data=data)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _compact_stats(d: Mapping) -> dict:
    keep = ("runs", "steps", "threshold", "mean", "variance", "acf", "share_above",
            "excursion_rate_per_1000_steps", "excursion_mean_duration_steps", "excursions", "w1",
            "w1_bin_width", "windows", "window_spread", "run_spread")
    return {k: d.get(k) for k in keep}


def _result(run: _Run, intervals, matching, data_stats, sims, figure_files, skipped, seed,
            replicates, stats_steps, stats_runs, out_dir, models_target) -> dict:
    from .. import __version__
    from .figures import mixture_label
    from ..symbolic.expressions import paper_betas

    model = run.model
    supers = []
    for name, family, source, fig in SUPERPOSITIONS:
        m = run.models.get(name)
        if m is None:
            supers.append({"name": name, "family": family, "source": source, "figure": fig,
                           "failed": run.failed[name]})
            continue
        mix = m.mixture
        supers.append({"name": name, "family": family, "source": source, "figure": fig,
                       "label": mixture_label(mix), "weight": mix["weight"],
                       "components": mix["components"], "mean": mix["mean"],
                       "variance": mix["variance"], "k2": mix["k2"], "epsilon": mix["epsilon"],
                       "model_file": f"{name}.json"})
    return {
        "symfall_version": __version__,
        "data": {"label": run.data_label, "synthetic": run.synthetic, **model.data},
        "seed": seed,
        "fit": {"terms": model.fit["terms"], "alpha": model.fit["alpha"],
                "coefficients": model.fit["coefficients"],
                "paper_betas": paper_betas(model.fit["coefficients"]),
                "residual": model.fit["residual"]},
        "intervals": intervals,
        "params": model.params,
        "parts": model.parts,
        "parts_vs_paper": _part_rows(model.parts),
        "stationary": model.diagnostics.get("stationary"),
        "superpositions": supers,
        "matching": matching,
        "patterns": {"data": _compact_stats(data_stats),
                     "simulations": {k: _compact_stats(v) for k, v in sims.items()},
                     "stats_steps": stats_steps, "stats_runs": stats_runs},
        "figures": figure_files,
        "skipped_figures": skipped,
        "models_dir": str(models_target) if models_target is not None else "models",  # as given
    }


_FIGURE_TITLES = {
    "1": "The velocity series (fig:vt)",
    "2": "The (v, v'') data and the fitted ADE",
    "3": "The histogram of the velocity and the superpositions (v-histogram)",
    "4": "Simulated velocity, F_W2 by rule of thumb (twosc1)",
    "5": "Simulated velocity, F_u2 by rule of thumb (twoun1)",
    "6": "Simulated velocity, F_t2 by rule of thumb (twotr1)",
    "7": "Simulated velocity, F_W2 moment matched (twosc2)",
    "8": "Simulated velocity, F_u2 moment matched (twoun2)",
    "9": "Simulated velocity, F_t2 moment matched (twotr2)",
    "10": "Nine random initial values (initialtwotr2)",
    "11": "6500 iterations in nine windows (longtimetwotr2)",
    "12": "Pattern statistics of every simulation beside the data's (not in the paper)",
}


def _findings(r: Mapping) -> list[str]:
    """Statements read off the numbers (each computed, none fixed in advance)."""
    out = []
    p, pat = r["params"], r["patterns"]
    data = pat["data"]
    sims = pat["simulations"]
    by_name = {s["name"]: s for s in r["superpositions"] if "failed" not in s}
    mm = [n for n in sims if n.startswith("mm-")]
    rot = [n for n in sims if n.startswith("rot-")]
    runs = pat["stats_runs"]
    for group, names in (("moment-matched", mm), ("rule-of-thumb", rot)):
        if not names:
            continue
        errs = []
        for n in names:
            d = sims[n]
            se = (d.get("run_spread") or {}).get("mean", 0.0) / math.sqrt(runs)
            errs.append((n, d["mean"], by_name[n]["mean"], se, d["variance"],
                         by_name[n]["variance"]))
        worst_z = max(abs(m - target) / se if se > 0 else float("inf")
                      for _, m, target, se, _, _ in errs)
        worst_var = max(abs(v - tv) / tv for *_, v, tv in errs)
        out.append(
            f"{group.capitalize()} simulations: the simulated mean is within {worst_z:.1f} "
            f"standard errors of the superposition's v̄ and the variance within "
            f"{100 * worst_var:.1f} % of σ_η² (the ε equation makes the simulated variance equal "
            f"the distribution's). Against the data: mean "
            + ", ".join(f"{d[1]:.3g}" for d in errs) + f" vs {data['mean']:.3g}; variance "
            + ", ".join(f"{d[4]:.3g}" for d in errs) + f" vs {data['variance']:.3g}.")
    for n in mm[:1] + rot[:1]:
        eps = by_name[n]["epsilon"]["selected"]
        a = 1 - p["omega2"] - eps * p["lam"]
        out.append(f"Lag-1 autocorrelation of `{n}`: {sims[n]['acf'][1]:.4f}, the recursion's "
                   f"a = 1 − ω² − ελ = {a:.4f} (relation0and1); the data's is "
                   f"{data['acf'][1]:.4f}.")
    if sims:
        dur = [sims[n]["excursion_mean_duration_steps"] for n in sims]
        rate = [sims[n]["excursion_rate_per_1000_steps"] for n in sims]
        dd, dr = data["excursion_mean_duration_steps"], data["excursion_rate_per_1000_steps"]
        if dd is not None and dr is not None and all(x is not None for x in dur + rate):
            out.append(
                f"Sudden accelerations (above {data['threshold']:.3g}): the simulations have "
                f"{min(rate):.3g}–{max(rate):.3g} excursions per 1000 steps lasting "
                f"{min(dur):.3g}–{max(dur):.3g} steps on average; the data has {dr:.3g} per 1000 "
                f"steps lasting {dd:.3g} steps. "
                + ("The soft-Lasso recursion reproduces the data's bursts in rate and duration."
                   if max(abs(x - dd) / dd for x in dur) < 0.5
                   and max(abs(x - dr) / dr for x in rate) < 0.5 else
                   "The recursion makes sudden accelerations and continual random oscillations, "
                   "but its bursts are shorter and more frequent than the data's: one noise draw "
                   "from the high part lifts the velocity for a few steps, whereas the data's "
                   "fast phases persist."))
    if sims and runs >= 2:
        from scipy.stats import chi2

        lo_q, hi_q = (math.sqrt(chi2.ppf(q, runs - 1) / (runs - 1)) for q in (0.005, 0.995))
        ratios = {}
        for n, d in sims.items():
            s = (d.get("run_spread") or {}).get("mean")
            tau = 1 + 2 * sum(d["acf"][1:])  # integrated autocorrelation, lags 1-10
            expected = math.sqrt(max(d["variance"] * tau, 0.0) / d["steps"])
            if s is not None and expected > 0:
                ratios[n] = s / expected
        if ratios:
            inside = [n for n, q in ratios.items() if lo_q <= q <= hi_q]
            out.append(
                f"Initial values: the spread of the run means across {runs} runs from random "
                f"initial values, divided by the spread expected of independent runs "
                f"sqrt(γ(0)(1 + 2 Σ ρ_k)/N) (lags 1–10), is "
                + ", ".join(f"{q:.2f}" for q in ratios.values())
                + f"; the 99 % range of that ratio for {runs} independent runs is "
                f"[{lo_q:.2f}, {hi_q:.2f}], and {len(inside)} of {len(ratios)} lie inside it"
                + (": the statistics do not depend on the initial values (Figure 10)."
                   if len(inside) == len(ratios) else
                   ": some runs keep a memory of their start beyond the burn-in."))
    return out


def _markdown(r: Mapping) -> str:
    p, parts, unit = r["params"], r["parts"], (r["data"].get("units") or {}).get("velocity")
    unit = unit if unit and unit != "unknown" else "velocity units"
    L = []
    add = L.append
    add("# symfall report: the soft-Lasso model on " + r["data"]["label"])
    add("")
    if r["data"]["synthetic"]:
        add("> **The data is synthetic.** The paper's measured series is not published (NOTES.md "
            "§6); this report runs the method on symfall's benchmark series, generated by a "
            "documented stochastic model of a sphere settling in a wormlike micellar fluid "
            "(`symfall.benchmark_data`), not by the soft-Lasso recursion. Its numbers are not "
            "the paper's measurements.")
    else:
        add(f"Data: `{r['data']['path']}` (sha256 `{r['data']['sha256'][:16]}…`).")
    add("")
    add(f"symfall {r['symfall_version']}, seed {r['seed']}, {r['data']['n']} samples at "
        f"dt = {r['data']['dt']:.4g} s; velocities in {unit}, time in steps (one step = one "
        f"sample) unless it says seconds. Made in {r.get('seconds', float('nan')):.1f} s by "
        "`symfall report`.")
    add("")
    add("## 1. The fitted ADE (model-equation)")
    add("")
    b = r["fit"]["paper_betas"]
    add(f"Four-term least squares (α = 0, β9 = 1): β9 v''² + β6 v''v − β3 v'' − β1 v = 0 with "
        f"β9 = {b['beta9']:.6g}, β6 = {b['beta6']:.6g}, β3 = {b['beta3']:.6g}, "
        f"β1 = {b['beta1']:.6g} (the paper's labels, NOTES.md §1). Residual "
        f"(1/2n)‖Θβ‖² = {r['fit']['residual']:.4g}.")
    add("")
    iv = r["intervals"]
    add(f"95 % intervals: {iv['method']}, {iv['replicates']} replicates, blocks of "
        f"{iv['block_length']} samples.")
    add("")
    names = {"beta9": "β9 (v''²)", "beta6": "β6 (v v'')", "beta3": "β3 (v'')", "beta1": "β1 (v)",
             "omega2": "ω² = β6/(2β9) [1/step²]", "c": f"c = β3/β6 [{unit}]",
             "d": "d, 1 − d = 2β1β9/(β3β6)"}
    add(_table(["quantity", "estimate", "95 % interval", "bootstrap s.e."],
               [[names[k], v["estimate"], f"[{_g(v['lo'])}, {_g(v['hi'])}]", v["se"]]
                for k, v in iv["rows"].items()]))
    add("")
    add("## 2. Derived parameters")
    add("")
    dt = r["data"]["dt"]
    add(_table(["parameter", "value", "unit", "per second"], [
        ["v̄ (mean velocity)", p["vbar"], unit, "—"],
        ["σ² (variance)", p["sigma2"], f"{unit}²", "—"],
        ["λ = sqrt(E v'² / E (v − v̄)²)", p["lam"], "1/step", _g(p["lam"] / dt) + " 1/s"],
        ["ω²", p["omega2"], "1/step²", _g(p["omega2"] / dt**2) + " 1/s²"],
        ["c", p["c"], unit, "—"],
        ["d", p["d"], "1", "—"],
        ["k² = (σ² + 2v̄c(1−d))/σ² (data moments)", p["k2"], "1", "—"],
    ]))
    add("")
    add(f"Stationarity diagnostic: {'stationary' if r['stationary'] else '**NOT stationary**'} "
        "(drift test between halves and an augmented Dickey–Fuller test; `symfall show`)."
        + ("" if r["stationary"] else " The soft-Lasso model assumes a stationary regime: read "
           "what follows as the model of a series it does not describe."))
    add("")
    add("## 3. The two parts of the velocity distribution, beside the paper's")
    add("")
    add(f"Otsu's threshold {parts['threshold']:.4g} {unit}: low part n1 = {parts.get('n1')}, "
        f"high part n2 = {parts.get('n2')}.")
    add("")
    add(_table(["quantity", "data", "paper", "deviation", "tolerance", "within"],
               [[row["quantity"], row["data"], row["paper"],
                 _g(row["deviation"], 3) + (" (abs)" if row["kind"] == "abs" else " (rel)"),
                 _g(row["tolerance"]), row["within"]] for row in r["parts_vs_paper"]]))
    add("")
    add("## 4. The six superpositions and ε (epsilonequation)")
    add("")
    add("v̄ and σ_η² are the superposition's mean and variance, k² = (σ_η² + 2v̄c(1−d))/σ_η² with "
        "the fit's c and d (NOTES.md §3); every root of the ε equation is listed with its "
        "admissibility (ε > 0, 0 < ω² + ελ < 2) and the spectral radius ρ of the AR(2) "
        "recursion; the admissible root with the smallest ρ is selected. The model files (with "
        f"their exported C in `c/`) are in `{r['models_dir']}/`.")
    add("")
    rows = []
    for s in r["superpositions"]:
        if "failed" in s:
            rows.append([f"Fig. {s['figure']}", s["source"], s["family"], "failed: " + s["failed"],
                         "—", "—", "—", "—", "—"])
            continue
        eps = s["epsilon"]
        roots = "; ".join(
            f"{_g(x, 5)}{' ✓' if ok else ''} (ρ {_g(rho, 4)})"
            for x, ok, rho in zip(eps["roots"], eps["admissible"], eps["spectral_radius"]))
        rows.append([f"Fig. {s['figure']}", s["source"], s["label"], s["mean"], s["variance"],
                     s["k2"], roots, _g(eps["selected"], 6), f"`{s['model_file']}`"])
    add(_table(["figure", "source", "superposition", "v̄", "σ_η²", "k²", "ε roots (✓ admissible)",
                "selected ε", "model file"], rows))
    add("")
    add("## 5. Moment matching beside the paper's Example 2")
    add("")
    add("‘from the paper's moments’ matches the paper's printed (m, σ²) of each part (NOTES.md §5; "
        "triangular: midpoints 2.5770 and 7.25855 kept); ‘from the data’ matches this data's parts "
        "(triangular: the midpoints of the parts' observed ranges).")
    add("")
    rows = []
    for m in r["matching"]:
        fmt = lambda xs: "—" if xs is None else "(" + ", ".join(f"{x:.4f}" for x in xs) + ")"
        rows.append([m["family"], str(m["part"]), fmt(m["paper"]), fmt(m["from_paper_moments"]),
                     _g(m["max_abs_difference"], 2), fmt(m["from_data_parts"])])
    add(_table(["family", "part", "paper (printed)", "symfall, from the paper's moments",
                "max |difference|", "symfall, from the data"], rows))
    add("")
    add("## 6. Pattern statistics")
    add("")
    pat = r["patterns"]
    add(f"Threshold {parts['threshold']:.4g} {unit} (the data's split) for the sudden accelerations. "
        f"Each simulation: {pat['stats_runs']} runs of {pat['stats_steps']} steps from random "
        "initial values (1000 burn-in steps dropped); ± is the spread (std) across the runs. W1: "
        "Wasserstein-1 distance of the simulated velocity's distribution to the data's.")
    add("")

    def pm(d, key, spread_key=None):
        v = d.get(key)
        s = (d.get("run_spread") or {}).get(spread_key or key)
        return _g(v) + (f" ± {_g(s, 2)}" if s is not None else "")

    rows = [["data", pm(pat["data"], "mean"), pm(pat["data"], "variance"),
             _g(pat["data"]["acf"][1]), pm(pat["data"], "share_above"),
             pat["data"]["excursion_rate_per_1000_steps"],
             pat["data"]["excursion_mean_duration_steps"], "—",
             _g((pat["data"]["window_spread"] or {}).get("mean"))]]
    for name, d in pat["simulations"].items():
        rows.append([name, pm(d, "mean"), pm(d, "variance"),
                     _g(d["acf"][1]) + f" ± {_g((d.get('run_spread') or {}).get('lag1'), 2)}",
                     pm(d, "share_above"), d["excursion_rate_per_1000_steps"],
                     d["excursion_mean_duration_steps"], d["w1"],
                     _g((d["window_spread"] or {}).get("mean"))])
    add(_table(["series", "mean", "variance", "lag-1 acf", "share above", "excursions /1000 steps",
                "mean duration [steps]", "W1 to data", "window std of mean"], rows))
    add("")
    add("Superposition names: `rot-` rule of thumb (Example 1), `mm-` moment matched (Example 2).")
    add("")
    add("## 7. What the numbers say")
    add("")
    for line in _findings(r):
        add(f"- {line}")
    add("")
    add("## 8. Figures")
    add("")
    for key, title in _FIGURE_TITLES.items():
        if key in r["figures"]:
            add(f"**Figure {key}.** {title}")
            add("")
            add(f"![Figure {key}]({r['figures'][key]})")
            add("")
        elif key in r["skipped_figures"]:
            add(f"**Figure {key}.** {title}: not drawn ({r['skipped_figures'][key]}).")
            add("")
    add("## Reproduce")
    add("")
    add("```sh")
    add("symfall report" + ("" if r["data"]["synthetic"] else f" --data {r['data']['path']}")
        + f" --seed {r['seed']} -o DIR")
    add("```")
    add("")
    return "\n".join(L)
