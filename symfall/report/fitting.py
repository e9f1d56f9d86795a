"""The report's first stage: read the series and fit it as ``symfall fit`` does, the same fit
without the tracking-noise correction beside it, the intervals as the tables read them, and the
self-consistency refit of the first moment-matched model (:mod:`symfall.report.refit`), a job of
the figures' pool."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from ..errors import InadmissibleError
from .progress import Progress
from .stages import FittedSeries
from .settings import stream

__all__ = ["read_and_fit", "interval_rows", "refit_job", "fit_options"]


def _read(data, columns: Mapping[str, str | None]) -> tuple[Any, bool, str]:
    """The series (default the shipped benchmark), whether it is the benchmark, and its label."""
    from ..series.synthetic import benchmark_path
    from ..series.reading import read_series

    from ..inputs import file_sha256

    path = Path(data) if data is not None else benchmark_path()
    series = read_series(path, **columns)  # its sha256 is the file's, hashed as it was read
    shipped = benchmark_path()
    synthetic = shipped.is_file() and series.sha256 == file_sha256(shipped)
    label = "the shipped synthetic benchmark series" if synthetic else str(path)
    return series, synthetic, label


def fit_options(options, seed: int, replicates: int):
    """The report's fit options: ``options`` (FitOptions or a mapping) with its seed and
    replicates."""
    import dataclasses

    from ..learning.options import FitOptions

    if options is None:
        options = FitOptions()
    elif isinstance(options, Mapping):
        options = FitOptions(**options)
    return dataclasses.replace(options, seed=seed, replicates=replicates).checked()


def read_and_fit(step: Progress, data, options, columns: Mapping[str, Any]) -> FittedSeries:
    """Stage 1: read the series and fit it (the options of ``symfall fit``, the default the
    paper's method), with its intervals; the same fit without the tracking-noise correction
    beside it."""
    import dataclasses

    from ..learning.estimator import estimate
    from ..series.noise import NoiseSpec

    with step("reading the series and fitting the model, with its 95 % intervals"):
        series, synthetic, label = _read(data, columns)
        fitted = estimate(series, options)
        plain = estimate(series, dataclasses.replace(options, tracking_noise=NoiseSpec("none"),
                                                     replicates=0, estimator="paper"),
                         with_likelihood=False)  # the paper's, uncorrected, shown beside it
        model, note = _admissible(fitted)
        if data is None:
            model = _portable_data_path(model)
    return FittedSeries(series=series, model=model, synthetic=synthetic, data_label=label,
                        fit_result=fitted, comparison=plain.model,
                        read_options={k: v for k, v in columns.items() if v is not None},
                        intervals=interval_rows(fitted.paper_model or model), note=note)


def _admissible(fitted):
    """(the model the report goes on with, why it is not the one asked for): the paper's
    estimator's model when asked and admissible, else the likelihood's; InadmissibleError
    when neither estimator gives an admissible model."""
    from ..learning.estimators import likelihood_model_of

    model = fitted.model
    if model.admissible:
        return model, None
    other = likelihood_model_of(fitted)
    if other is None:
        lik = (model.extra.get("estimators") or {}).get("likelihood") or {}
        raise InadmissibleError(f"the fit is not admissible: {model.reason}; the recursion's "
                                f"likelihood gave no model either ({lik.get('error')})")
    return other, (f"The paper's estimator was asked for (`--estimator paper`) but is not "
                   f"admissible ({model.reason}); the report goes on with the recursion's "
                   "likelihood, the default model.")


def interval_rows(model) -> dict:
    """The fit's intervals as the report's tables read them (``rows`` of β and parameters)."""
    from ..learning.intervals import rows

    iv = model.extra.get("intervals") or {}
    return {"method": iv.get("method"), "replicates": iv.get("replicates"),
            "block_length": iv.get("block_length"), "seed": iv.get("seed"),
            "failed_share": iv.get("failed_share"), "undetermined": iv.get("undetermined", []),
            "rows": rows(iv, model.params)}


def refit_job(models: Mapping, samples: int, seed: int):
    """The self-consistency check (:mod:`symfall.report.refit`) on the first moment-matched
    model of ``models`` (the superpositions by name), as a job of the figures' pool (:class:`symfall.report.rendering.Job`, key
    ``"refit"``; None without a moment-matched model): the data's length ``samples`` of
    simulated steps (10 000 to 20 000) refitted by the paper's estimator and by the recursion's likelihood
    (the report's stream ``refit``)."""
    from .rendering import Job

    name = next((n for n in ("mm-uniform", "mm-wigner", "mm-triangular") if n in models), None)
    if name is None:
        return None
    return Job("refit", _refit, (name, models[name], min(max(int(samples), 10_000), 20_000),
                                 stream(seed, "refit")))


def _refit(name: str, model, steps: int, seed) -> dict:
    from .refit import refit_check

    return {"model": name, **refit_check(model, steps=steps, seed=seed)}


def _portable_data_path(model):
    """The shipped benchmark's path recorded relative to the package (model files are moved
    between machines; :func:`symfall.report.figures.series_for_model` finds it by its SHA-256)."""
    from dataclasses import replace

    data = dict(model.data)
    data["path"] = "symfall/data/benchmark.csv"
    return replace(model, data=data)
