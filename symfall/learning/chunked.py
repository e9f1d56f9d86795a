r"""The fit of a large file in chunks: :func:`estimate_file`, beside the one-shot :func:`estimate`.

The one-shot fit holds the series, its derivatives and the library matrix Θ (9 numbers a row)
in memory: about 240 MB for 10⁶ samples.  This one reads the file once into a temporary file
(:func:`symfall.series.streaming.open_stream`) and then makes each quantity of the fit from
chunks of ``chunk`` rows, so that a 10⁸-sample file fits in less than 2 GB:

* the tracking noise: the same periodograms, their sums and sums of outer products over chunks
  of segments (:mod:`symfall.series.noise_stream`);
* the library's Gram matrix, column sums and the rows' summary, summed over chunks
  (:mod:`symfall.learning.chunked_rows`);
* the bootstrap's block length (the autocorrelation from lagged products per chunk) and the sums
  of each block (chunk boundaries on block boundaries); each replicate's sums by the counts of
  its blocks (:func:`symfall.learning.intervals.intervals_from_blocks`, ``gather=False``; a
  nine-term fit's refitted coefficients by
  :func:`symfall.learning.intervals.coefficient_intervals_from_blocks`);
* the two parts: the split needs the whole sample's order statistics, so the rows'
  velocities are read into one array and sorted in place (8 bytes a row: the fit's one array of
  the file's size, freed before the rest), scanned by chunks (:mod:`symfall.learning.chunked_parts`);
* the regimes' chain: the one-shot's joint model, on the first samples it takes
  (:data:`symfall.learning.regimes.MAX_INNOVATIONS` innovations at most), read back;
* stationarity: a trajectory of up to 2²³ samples tested whole, a longer one from sums over
  chunks (:mod:`symfall.learning.chunked_stationarity`).

Then the fit itself is the one-shot's (:func:`symfall.learning.estimator.fit_statistics`) on
those statistics.  The numbers equal the one-shot fit's to rounding (a test checks 1e-10 on a
file CI can afford): sums over chunks are added in another order than one sum over the whole;
the split, the chain's data and the bootstrap's draws are the same bit for bit.
What it reads: :mod:`symfall.series.streaming` (one trajectory of velocities, uniformly
sampled); the fit's options are :class:`~symfall.learning.options.FitOptions`' (the default
method; no smoothing).
"""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np

from ..errors import SymfallError
from ..series.noise_stream import stream_noise_model
from ..series.streaming import open_stream
from .chunked_parts import mean_var, part_moments, sorted_rows, stream_parts
from .chunked_rows import block_length_of, block_sums_of, row_sums
from .chunked_stationarity import MEMORY_SAMPLES, stream_stationarity
from .dwell_laws import dwell_record
from .estimator import FitResult, chain_record, correct_parts, fit_statistics
from .estimators import combine, likelihood_stage
from .intervals import coefficient_intervals_from_blocks, intervals_from_blocks
from .library import TERM_SETS, minimum_samples
from .options import NOT_ESTIMATED, FitOptions
from .chain_estimate import estimate_chain_of, innovation_lengths

__all__ = ["DEFAULT_CHUNK", "estimate_file", "estimate_stream"]

#: Rows per chunk by default (about 100 MB of working memory).
DEFAULT_CHUNK = 1 << 20


def _checked(options: FitOptions | None, keywords: dict) -> FitOptions:
    if options is not None and keywords:
        raise SymfallError("give the fit's options either as FitOptions or as keywords, not both")
    options = (options or FitOptions(**keywords)).checked()
    if options.smooth is not None:
        raise SymfallError("the chunked fit does not smooth (it removes the tracking noise from "
                           "the moments instead); drop smooth, or fit without --chunk")
    return options


def _parts(stream, options: FitOptions, noise, size: int) -> dict:
    """The parts with the regimes' chain, corrected for the noise (the one-shot's ``_parts``)."""
    n = stream.n - 2  # the rows: samples 1 … n − 2

    def rows(lo: int, hi: int):
        return stream.read(lo + 1, hi + 1)

    _, var_v = mean_var(rows, n, lambda v: np.ones(v.size, dtype=bool), size)
    x = sorted_rows(stream)
    parts = stream_parts(x, options.split, size, var_v)
    del x  # the rest reads the rows back in order, chunk by chunk
    parts = correct_parts(part_moments(parts, rows, n, size), noise)
    if options.chain == "none":
        return {**parts, "chain_error": NOT_ESTIMATED}
    first = innovation_lengths([stream.n])[0]
    parts.update(chain_record(lambda: estimate_chain_of([stream.read(0, first)], stream.dt,
                                                        noise, parts["weight"])))
    if options.chain == "semi-markov":  # the sojourns of the whole trajectory, chunk by chunk
        chunks = (stream.read(lo, min(stream.n, lo + size)) for lo in range(0, stream.n, size))
        parts.update(dwell_record([chunks], parts["threshold"]))
    return parts


def estimate_stream(stream, options: FitOptions | None = None, chunk: int = DEFAULT_CHUNK,
                    memory_samples: int = MEMORY_SAMPLES, *, with_likelihood: bool = True,
                    **keywords) -> FitResult:
    """The fit (:func:`symfall.learning.estimator.estimate`'s) of a
    :class:`~symfall.series.streaming.SeriesStream`, in chunks of ``chunk`` rows; its
    ``derivatives`` and ``theta`` are None (they are never in memory).  The recursion's
    likelihood reads the stream block by block (:data:`symfall.learning.spectral.BLOCK`)."""
    from ..checks import integer

    options = _checked(options, keywords)
    size = integer(chunk, "chunk", 1 << 12)
    names = TERM_SETS[options.terms]
    need = minimum_samples(names, 1)
    if stream.n < max(need, 4):
        raise SymfallError(f"too few samples for the fit ({stream.path}): {stream.n} samples; "
                           f"the fit needs at least {max(need, 4)}")
    stage = likelihood_stage(stream, options) if with_likelihood else None
    noise = (stage.noise if stage is not None and stage.measurement == "position"  # differenced
             else stream_noise_model(stream, options.tracking_noise))
    moments, rows = row_sums(stream, names, noise.shape, size)

    def intervals(params: dict):
        paper = TERM_SETS["paper"]
        m4 = moments if moments.names == paper else row_sums(stream, paper, noise.shape, size)[0]
        block = block_length_of(stream, m4.n, size)
        sums = block_sums_of(stream, paper, block, size)
        return intervals_from_blocks(m4, block, sums, params, noise,
                                     replicates=options.replicates, seed=options.seed,
                                     constrained=options.constraint == "soft-lasso",
                                     discretisation=options.discretisation, gather=False)

    def refit_intervals(b: np.ndarray) -> dict:
        block = block_length_of(stream, moments.n, size)
        return coefficient_intervals_from_blocks(
            moments, block, block_sums_of(stream, names, block, size), b, noise,
            replicates=options.replicates, seed=options.seed,
            constrained=options.constraint == "soft-lasso", gather=False)

    result = fit_statistics(
        stream, options, noise, moments, rows,
        stationary=lambda: stream_stationarity(stream, size, memory_samples),
        parts=lambda: _parts(stream, options, noise, size), intervals=intervals,
        refit_intervals=refit_intervals)
    if stage is None:
        return replace(result, paper_model=result.model)
    return replace(result, model=combine(result.model, stage, options.estimator, stream.dt),
                   paper_model=result.model, likelihood=stage)


def estimate_file(path: str | os.PathLike, options: FitOptions | None = None, *,
                  chunk: int = DEFAULT_CHUNK, read: dict | None = None, **keywords) -> FitResult:
    """Read ``path`` in chunks (:func:`symfall.series.streaming.open_stream` with ``read``,
    the reading options) and fit it (:func:`estimate_stream`); the temporary files are removed
    when it returns.  The result's ``model`` is what ``symfall fit --chunk`` writes."""
    with open_stream(path, **dict(read or {})) as stream:
        return estimate_stream(stream, options, chunk=chunk, **keywords)
