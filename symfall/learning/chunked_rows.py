r"""The library rows of a series read in chunks, and what the fit sums over them.

A :class:`~symfall.series.streaming.SeriesStream` holds one trajectory of n samples; its n − 2
library rows (v, v', v'' at the interior samples, :mod:`symfall.series.differences`'s formulas)
are made a chunk at a time from the samples with one sample on either side, so that every row is
the one-shot fit's row, bit for bit.  Over them:

* :func:`row_sums`: the :class:`~symfall.learning.moments.LibraryMoments` (Σ θθᵀ over the fitted
  terms, Σ of the nine terms) and the :class:`~symfall.learning.estimator.RowSummary` (v''
  mean, standard deviation, mean square, any nonzero; RMS of v');
* :func:`block_length_of`: the bootstrap's block length, from the velocity's autocorrelation to
  lag 5000 (:func:`symfall.learning.intervals.block_length`), here as sums of lagged products
  per chunk (FFTs of each chunk with the next 5000 samples) rather than one FFT of the whole;
* :func:`block_sums_of`: the sums of each block of rows that a bootstrap replicate adds up
  (:func:`symfall.learning.moments.block_sums`), chunk boundaries on block boundaries.

Sums over chunks equal the one-shot sums to rounding (relative 1e-15 or so), not bit for bit.
"""

from __future__ import annotations

import math
from typing import Iterator, Sequence

import numpy as np

from ..errors import SymfallError
from ..series.differences import Derivatives
from ..symbolic.expressions import TERM_NAMES
from .estimator import RowSummary
from .library import library_matrix
from .moments import LibraryMoments

__all__ = ["ACF_LAGS", "row_chunks", "row_sums", "block_length_of", "block_sums_of"]

#: Lags of the autocorrelation the block length reads (as the one-shot's).
ACF_LAGS = 5000
_I = {name: i for i, name in enumerate(TERM_NAMES)}


def row_chunks(stream, size: int) -> Iterator[tuple[int, Derivatives]]:
    """(first row, the rows first … first + size − 1) of the stream's n − 2 library rows."""
    rows = stream.n - 2
    for r0 in range(0, max(rows, 0), size):
        r1 = min(rows, r0 + size)
        y = stream.read(r0, r1 + 2)  # samples r0 … r1 + 1: rows r0 … r1 − 1
        d = Derivatives(v=y[1:-1], dv=0.5 * (y[2:] - y[:-2]), ddv=y[2:] - 2.0 * y[1:-1] + y[:-2],
                        group_index=np.zeros(r1 - r0, dtype=np.int64), dt=stream.dt)
        yield r0, d


def _differences(stream, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    """(v', v'') of rows lo … hi − 1."""
    y = stream.read(lo, hi + 2)
    return 0.5 * (y[2:] - y[:-2]), y[2:] - 2.0 * y[1:-1] + y[:-2]


def _summary(stream, n: int, any_ddv: bool) -> RowSummary:
    """The rows' summary, each number as numpy gives it on the whole rows (its pairwise sums
    emulated over chunks: :func:`symfall.learning.chunked_parts.pairwise_sum`)."""
    from .chunked_parts import pairwise_sum

    def sums(lo: int, hi: int) -> np.ndarray:
        dv, ddv = _differences(stream, lo, hi)
        return np.array([ddv.sum(), (ddv**2).sum(), (dv**2).sum()])

    total = pairwise_sum(n, sums)
    mean = np.float64(total[0]) / n

    def centred(lo: int, hi: int) -> float:
        x = _differences(stream, lo, hi)[1] - mean
        return float(np.multiply(x, x).sum())

    return RowSummary(n=n, any_ddv=any_ddv, mean_ddv=float(mean),
                      sd_ddv=float(np.sqrt(np.float64(pairwise_sum(n, centred)) / n)),
                      mean_ddv2=float(np.float64(total[1]) / n) if n else 0.0,
                      rms_dv=float(np.sqrt(np.float64(total[2]) / n)))


def row_sums(stream, names: Sequence[str], shape: np.ndarray,
             size: int) -> tuple[LibraryMoments, RowSummary]:
    """The library's moments over the fitted ``names`` and the rows' summary, by chunks."""
    idx = [_I[t] for t in names]
    gg, t9 = np.zeros((len(idx), len(idx))), np.zeros(len(TERM_NAMES))
    n, any_ddv = 0, False
    with np.errstate(over="ignore", invalid="ignore"):
        for _, d in row_chunks(stream, size):
            theta9 = library_matrix(d, TERM_NAMES)
            th = theta9[idx]
            gg += th @ th.T
            t9 += theta9.sum(axis=1)
            n, any_ddv = n + d.n, any_ddv or bool(np.any(d.ddv))
    if not (np.all(np.isfinite(gg)) and np.all(np.isfinite(t9))):
        raise SymfallError("the library's products overflow (velocities or derivatives too large "
                           "for double precision): rescale the series (another velocity unit)")
    moments = LibraryMoments(names=tuple(names), n=n, gg=0.5 * (gg + gg.T), t9=t9,
                             shape=np.asarray(shape, dtype=float))
    return moments, _summary(stream, n, any_ddv)


def _mean(stream, size: int) -> float:
    return float(sum(float(y.sum()) for _, y in stream.chunks(size)) / stream.n)


def block_length_of(stream, n_rows: int, size: int, cutoff: float = 0.05) -> int:
    """:func:`symfall.learning.intervals.block_length` of the stream's velocity: the larger of
    n_rows^(1/3) and twice the first lag at which the autocorrelation falls below ``cutoff``,
    at most n_rows/10 (the autocorrelation from chunked sums of lagged products)."""
    n = stream.n
    lags = min(n, ACF_LAGS)
    mean = _mean(stream, size)
    acf = np.zeros(lags)
    for start, y in stream.chunks(size, 0):
        tail = stream.read(start + y.size, start + y.size + lags - 1)
        x = np.concatenate([y, tail]) - mean
        m = y.size
        nfft = 1 << int(math.ceil(math.log2(max(m + x.size, 2))))
        head = np.fft.rfft(x[:m], nfft)
        whole = np.fft.rfft(x, nfft)
        acf += np.fft.irfft(np.conj(head) * whole, nfft)[:lags]  # Σ_i x_i x_{i+k}, i in chunk
    acf = acf / acf[0] if acf[0] > 0 else acf
    below = np.nonzero(np.abs(acf) < cutoff)[0]
    memory = int(below[0]) if below.size else acf.size
    return int(max(math.ceil(n_rows ** (1 / 3)), min(2 * memory, n_rows // 10), 2))


def block_sums_of(stream, names: Sequence[str], length: int, size: int) -> tuple:
    """(Σ θθᵀ, Σ θ₉, rows) of each block of ``length`` consecutive rows (the last may be
    shorter), as :func:`symfall.learning.moments.block_sums` gives them."""
    idx = [_I[t] for t in names]
    rows = stream.n - 2
    blocks = max(1, math.ceil(rows / length))
    per_chunk = max(1, size // length) * length  # whole blocks in a chunk
    gg = np.empty((blocks, len(idx), len(idx)))
    t9 = np.empty((blocks, len(TERM_NAMES)))
    b = 0
    for r0, d in row_chunks(stream, per_chunk):
        theta9 = library_matrix(d, TERM_NAMES)
        th = theta9[idx]
        for lo in range(0, d.n, length):
            part = th[:, lo:lo + length]
            gg[b] = part @ part.T
            t9[b] = theta9[:, lo:lo + length].sum(axis=1)
            b += 1
    edges = np.minimum(np.arange(blocks + 1) * length, rows)
    return gg, t9, np.diff(edges).astype(float)
